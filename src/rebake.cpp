// Stale bakes and baking them again (bulgekit/rebake.h, docs/rebake.md, docs/farm.md).
#include "bulgekit/rebake.h"

#include <algorithm>
#include <atomic>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include <fmt/format.h>

#include "bulgekit/project.h"
#include "bulgekit/references.h"
#include "posix_file.h"
#include "provenance.h"
#include "quoting.h"
#include "scene_uri.h"
#include "status.h"

namespace bulgekit {

namespace {

// A number as the options of `bulge bake` spell it.
std::string optionText(double tolerance, double fps, bool quantize) {
  std::string text =
      fps > 0 ? fmt::format("--fps {}", fps) : fmt::format("--tolerance {}", tolerance);
  if (quantize) text += " --quantize";
  return text;
}

struct LoadedCatalogue {
  std::optional<Catalogue> catalogue;
  std::optional<Diagnostic> error;
};

LoadedCatalogue loadProjectCatalogue(const std::filesystem::path& root) {
  LoadedCatalogue out;
  const LoadResult load = loadCatalogue(projectCatalogue(Project{root}));
  if (!load.ok()) {
    out.error = *firstError(load.diagnostics);
    return out;
  }
  out.catalogue = load.read.catalogue;
  return out;
}

}  // namespace

std::string_view staleCauseName(StaleCause cause) {
  switch (cause) {
    case StaleCause::kMissingOutput:
      return "missing_output";
    case StaleCause::kNoProvenance:
      return "no_provenance";
    case StaleCause::kToolVersion:
      return "tool_version";
    case StaleCause::kOptions:
      return "options";
    case StaleCause::kSceneChanged:
      return "scene_changed";
    case StaleCause::kDefinitionChanged:
      return "definition_changed";
    case StaleCause::kDefinitionMissing:
      return "definition_missing";
  }
  return "unknown";
}

std::size_t StaleScan::staleCount() const {
  return static_cast<std::size_t>(
      std::count_if(targets.begin(), targets.end(), [](const BakeTarget& t) { return t.stale(); }));
}

bool RebakeResult::ok() const {
  return !hasErrors(diagnostics) &&
         std::all_of(bakes.begin(), bakes.end(), [](const TargetBake& b) { return b.ok; });
}

std::optional<std::filesystem::path> outputFor(const std::filesystem::path& project,
                                               const std::filesystem::path& scene,
                                               std::string_view pattern, std::string* error_out) {
  std::string out;
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '{') {
      out += pattern[i];
      continue;
    }
    const std::size_t close = pattern.find('}', i);
    const std::string_view name =
        close == std::string_view::npos ? pattern.substr(i) : pattern.substr(i + 1, close - i - 1);
    if (close != std::string_view::npos && name == "project") {
      out += project.string();
    } else if (close != std::string_view::npos && name == "name") {
      out += scene.stem().string();
    } else {
      if (error_out) {
        *error_out = fmt::format(
            "the output pattern '{}' holds '{}', which is not {{project}} or {{name}} "
            "(docs/rebake.md)",
            pattern,
            close == std::string_view::npos ? pattern.substr(i) : pattern.substr(i, close - i + 1));
      }
      return std::nullopt;
    }
    i = close;
  }
  if (out.empty()) {
    if (error_out) *error_out = "the output pattern is empty";
    return std::nullopt;
  }
  std::filesystem::path path(out);
  if (path.is_relative()) path = project / path;
  return path.lexically_normal();
}

std::vector<StaleReason> staleReasons(const std::filesystem::path& scene,
                                      const std::filesystem::path& output,
                                      const Catalogue& catalogue, const RebakeSettings& settings) {
  std::vector<StaleReason> reasons;
  const ProvenanceRead read = readProvenance(output);
  if (read.missing) {
    reasons.push_back({StaleCause::kMissingOutput, "no bake at " + quotePath(output)});
    return reasons;
  }
  if (!read.provenance) {
    reasons.push_back({StaleCause::kNoProvenance, firstError(read.diagnostics)->message});
    return reasons;
  }
  const BakeProvenance& p = *read.provenance;
  if (p.tool_version != kToolVersion) {
    reasons.push_back({StaleCause::kToolVersion, fmt::format("baked by bulgekit {}, this is {}",
                                                             p.tool_version, kToolVersion)});
  }
  const bool same_options = p.fps == settings.fps && p.quantize == settings.quantize &&
                            (settings.fps > 0 || p.tolerance == settings.tolerance);
  if (!same_options) {
    reasons.push_back(
        {StaleCause::kOptions,
         fmt::format("baked with {}, asked for {}", optionText(p.tolerance, p.fps, p.quantize),
                     optionText(settings.tolerance, settings.fps, settings.quantize))});
  }
  const posix::RegularFileRead scene_bytes = posix::readRegularFile(scene, kMaxSceneBytes);
  if (!scene_bytes.contents) {
    reasons.push_back({StaleCause::kSceneChanged, scene_bytes.error});
  } else if (sha256Hex(*scene_bytes.contents) != p.content.sha256) {
    reasons.push_back({StaleCause::kSceneChanged,
                       quotePath(scene) + " changed since the bake (SHA-256 differs)"});
  } else {
    std::filesystem::path folder = scene.parent_path();
    if (folder.empty()) folder = ".";
    for (const ResourceHash& resource : p.content.resources) {
      if (resourceHash(folder, resource.uri) != resource.sha256) {
        reasons.push_back(
            {StaleCause::kSceneChanged, fmt::format("'{}', which {} names, changed since the bake",
                                                    resource.uri, quotePath(scene.filename()))});
      }
    }
  }
  for (const DefinitionHash& used : p.definitions) {
    const Definition* now = findDefinition(catalogue, used.code);
    if (!now) {
      reasons.push_back({StaleCause::kDefinitionMissing,
                         fmt::format("definition {} (\"{}\") is no longer in the catalogue",
                                     used.code, used.name),
                         used.code});
    } else if (definitionHash(*now) != used.sha256) {
      reasons.push_back({StaleCause::kDefinitionChanged,
                         fmt::format("definition {} (\"{}\") changed", used.code, now->name),
                         used.code});
    }
  }
  return reasons;
}

StaleScan findBakes(const std::vector<std::filesystem::path>& projects,
                    const RebakeSettings& settings) {
  StaleScan scan;
  std::set<std::filesystem::path> seen_projects;
  for (const std::filesystem::path& dir : projects) {
    const ProjectLookup lookup = findProject(ProjectQuery{.project_dir = dir});
    if (!lookup.project) {
      scan.diagnostics.insert(scan.diagnostics.end(), lookup.diagnostics.begin(),
                              lookup.diagnostics.end());
      continue;
    }
    const std::filesystem::path root = lookup.project->root;
    if (!seen_projects.insert(root).second) continue;
    LoadedCatalogue loaded = loadProjectCatalogue(root);
    if (!loaded.catalogue) {
      scan.diagnostics.push_back(*loaded.error);
      continue;
    }
    for (const std::filesystem::path& scene : sceneFilesIn(lookup.project->wire())) {
      std::string pattern_error;
      std::optional<std::filesystem::path> output =
          outputFor(root, scene, settings.output_pattern, &pattern_error);
      if (!output) {
        scan.diagnostics.push_back(errorDiagnostic(pattern_error));
        return scan;
      }
      BakeTarget target{root, scene, *output, {}};
      target.reasons = staleReasons(scene, *output, *loaded.catalogue, settings);
      scan.targets.push_back(std::move(target));
    }
  }
  std::map<std::filesystem::path, std::vector<std::size_t>> by_output;
  for (std::size_t i = 0; i < scan.targets.size(); ++i) {
    by_output[scan.targets[i].output].push_back(i);
  }
  std::vector<bool> clash(scan.targets.size(), false);
  for (const auto& [output, indices] : by_output) {
    if (indices.size() < 2) continue;
    std::string scenes;
    for (std::size_t i : indices) {
      scenes += (scenes.empty() ? "" : " and ") + quotePath(scan.targets[i].scene);
      clash[i] = true;
    }
    scan.diagnostics.push_back(errorDiagnostic(fmt::format(
        "{} would both be baked to {}; give an output pattern that tells them apart, e.g. "
        "--output-pattern '{{project}}/out/{{name}}_bulged.glb' with scenes of different names",
        scenes, quotePath(output))));
  }
  std::vector<BakeTarget> kept;
  for (std::size_t i = 0; i < scan.targets.size(); ++i) {
    if (!clash[i]) kept.push_back(std::move(scan.targets[i]));
  }
  scan.targets = std::move(kept);
  return scan;
}

TargetBake bakeTarget(const BakeTarget& target, const Catalogue& catalogue,
                      const RebakeSettings& settings) {
  TargetBake result;
  result.target = target;
  SceneForBake loaded = loadSceneForBake(target.scene);
  result.diagnostics = loaded.load.diagnostics;
  if (!loaded.load.document || hasErrors(loaded.load.diagnostics)) return result;
  SceneDocument& document = *loaded.load.document;
  BakeOptions options;
  options.tolerance = settings.tolerance;
  options.fps = settings.fps;
  options.quantize = settings.quantize;
  BakeResult baked = bakeCharacter(document, catalogue, options);
  result.diagnostics.insert(result.diagnostics.end(), baked.diagnostics.begin(),
                            baked.diagnostics.end());
  if (!baked.ok()) return result;
  if (Status stamp =
          stampProvenance(document, makeProvenance(document, *loaded.content, catalogue, options));
      !stamp.ok()) {
    result.diagnostics.insert(result.diagnostics.end(), stamp.diagnostics.begin(),
                              stamp.diagnostics.end());
    return result;
  }
  std::error_code ec;
  std::filesystem::create_directories(target.output.parent_path(), ec);
  if (ec) {
    result.diagnostics.push_back(errorDiagnostic(fmt::format(
        "cannot make the folder {}: {}", quotePath(target.output.parent_path()), ec.message())));
    return result;
  }
  if (Status saved = saveScene(document, target.output); !saved.ok()) {
    result.diagnostics.insert(result.diagnostics.end(), saved.diagnostics.begin(),
                              saved.diagnostics.end());
    return result;
  }
  result.ok = true;
  result.morph_targets = baked.targets.size();
  result.keys = baked.samples;
  return result;
}

RebakeResult rebake(
    const std::vector<BakeTarget>& targets, const RebakeSettings& settings,
    const std::function<void(std::size_t, std::size_t, const TargetBake&)>& on_done) {
  RebakeResult result;
  std::map<std::filesystem::path, std::optional<Catalogue>> catalogues;
  std::vector<const BakeTarget*> stale;
  for (const BakeTarget& target : targets) {
    if (!target.stale()) continue;
    auto [it, inserted] = catalogues.try_emplace(target.project);
    if (inserted) {
      LoadedCatalogue loaded = loadProjectCatalogue(target.project);
      if (loaded.error) result.diagnostics.push_back(*loaded.error);
      it->second = std::move(loaded.catalogue);
    }
    if (it->second) stale.push_back(&target);
  }
  result.bakes.resize(stale.size());
  unsigned jobs = settings.jobs != 0 ? settings.jobs : std::thread::hardware_concurrency();
  jobs = static_cast<unsigned>(
      std::clamp<std::size_t>(jobs, 1, std::max<std::size_t>(1, stale.size())));
  std::atomic<std::size_t> next{0};
  std::mutex done_mutex;
  std::size_t done = 0;
  const auto work = [&] {
    for (std::size_t i = next++; i < stale.size(); i = next++) {
      const BakeTarget& target = *stale[i];
      TargetBake bake = bakeTarget(target, *catalogues.at(target.project), settings);
      const std::lock_guard lock(done_mutex);
      result.bakes[i] = std::move(bake);
      ++done;
      if (on_done) on_done(done, stale.size(), result.bakes[i]);
    }
  };
  {
    std::vector<std::jthread> workers;
    for (unsigned w = 1; w < jobs; ++w) workers.emplace_back(work);
    work();
  }
  return result;
}

std::string writePlan(const std::vector<BakeTarget>& targets, const RebakeSettings& settings) {
  std::string plan;
  for (const BakeTarget& target : targets) {
    if (!target.stale()) continue;
    nlohmann::ordered_json line;
    line["project"] = target.project.string();
    line["scene"] = target.scene.string();
    line["output"] = target.output.string();
    line["tolerance"] = settings.tolerance;
    line["fps"] = settings.fps;
    line["quantize"] = settings.quantize;
    plan += line.dump() + '\n';
  }
  return plan;
}

PlanTaskRead readPlanTask(std::string_view text, std::string_view name, std::size_t number) {
  PlanTaskRead read;
  const auto fail = [&read](std::string message) {
    read.diagnostics.push_back(errorDiagnostic(std::move(message)));
    return read;
  };
  std::vector<std::string_view> lines;
  for (std::size_t start = 0; start < text.size();) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    lines.push_back(text.substr(start, end - start));
    start = end + 1;
  }
  read.task_count = lines.size();
  if (number < 1 || number > lines.size()) {
    return fail(fmt::format("{}: there is no task {}: the plan has {} (tasks are numbered from 1)",
                            name, number, lines.size()));
  }
  const std::string where = fmt::format("{}:{}", name, number);
  const nlohmann::json json =
      nlohmann::json::parse(lines[number - 1], nullptr, /*allow_exceptions=*/false);
  if (json.is_discarded() || !json.is_object()) {
    return fail(where + ": error: not a JSON object (a plan is written by bulge rebake --plan)");
  }
  PlanTask task;
  for (const char* key : {"project", "scene", "output"}) {
    if (!json.contains(key) || !json[key].is_string() ||
        std::filesystem::path(json[key].get<std::string>()).is_relative()) {
      return fail(fmt::format("{}: error: \"{}\" is missing or not an absolute path", where, key));
    }
  }
  for (const char* key : {"tolerance", "fps"}) {
    if (!json.contains(key) || !json[key].is_number()) {
      return fail(fmt::format("{}: error: \"{}\" is missing or not a number", where, key));
    }
  }
  if (!json.contains("quantize") || !json["quantize"].is_boolean()) {
    return fail(where + ": error: \"quantize\" is missing or not true/false");
  }
  task.target.project = json["project"].get<std::string>();
  task.target.scene = json["scene"].get<std::string>();
  task.target.output = json["output"].get<std::string>();
  task.settings.tolerance = json["tolerance"].get<double>();
  task.settings.fps = json["fps"].get<double>();
  task.settings.quantize = json["quantize"].get<bool>();
  if (!(task.settings.tolerance > 0) || task.settings.fps < 0) {
    return fail(where + ": error: \"tolerance\" must be > 0 and \"fps\" not negative");
  }
  read.task = std::move(task);
  return read;
}

TargetBake runPlanTask(const PlanTask& task) {
  LoadedCatalogue loaded = loadProjectCatalogue(task.target.project);
  if (!loaded.catalogue) {
    TargetBake result;
    result.target = task.target;
    result.diagnostics.push_back(*loaded.error);
    return result;
  }
  BakeTarget target = task.target;
  target.reasons = staleReasons(target.scene, target.output, *loaded.catalogue, task.settings);
  if (!target.stale()) {
    TargetBake result;
    result.target = target;
    result.ok = true;
    result.skipped = true;
    return result;
  }
  return bakeTarget(target, *loaded.catalogue, task.settings);
}

}  // namespace bulgekit
