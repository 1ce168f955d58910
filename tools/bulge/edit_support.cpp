#include "edit_support.h"

#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <iostream>
#include <map>
#include <system_error>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "bulgekit/file_io.h"
#include "bulgekit/format.h"
#include "command.h"

namespace bulge {

namespace fs = std::filesystem;

namespace {

fs::path absoluteNormal(const fs::path& path) {
  std::error_code ec;
  fs::path out = fs::absolute(path, ec);
  if (ec) out = path;
  return out.lexically_normal();
}

std::string lowerTrimmed(std::string text) {
  const auto first = text.find_first_not_of(" \t\r\n");
  const auto last = text.find_last_not_of(" \t\r\n");
  text = first == std::string::npos ? std::string() : text.substr(first, last - first + 1);
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

std::string plural(std::size_t n, std::string_view one, std::string_view many) {
  return fmt::format("{} {}", n, n == 1 ? one : many);
}

}  // namespace

std::optional<EditTarget> lookUpEditTarget(const ProjectOptions& options) {
  std::optional<bulgekit::CatalogueLookup> lookup = lookUpCatalogue(options);
  if (!lookup) return std::nullopt;
  EditTarget target;
  target.file = *lookup->file;
  if (!options.catalogue.empty()) {
    // A catalogue inside a project's misc_data/ is referenced by that project's
    // scenes; any other file is referenced by none, unless --project names them.
    const fs::path file = absoluteNormal(options.catalogue);
    if (file.parent_path().filename() == bulgekit::kMiscDataFolder) {
      target.root = file.parent_path().parent_path();
    } else if (!options.project.empty() && lookup->project) {
      target.root = lookup->project->root;
    }
  } else if (lookup->project) {
    target.root = lookup->project->root;
  }
  if (target.root) target.wire = *target.root / bulgekit::kWireFolder;
  return target;
}

std::string displayScene(const EditTarget& target, const fs::path& scene) {
  if (target.root) {
    const fs::path relative = absoluteNormal(scene).lexically_relative(*target.root);
    if (!relative.empty() && *relative.begin() != "..") return relative.generic_string();
  }
  return scene.string();
}

std::optional<std::int64_t> parseInteger(const std::string& text, std::string_view what) {
  std::int64_t value = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || ptr != text.data() + text.size() || text.empty()) {
    printError(fmt::format("{} '{}' is not an integer", what, text));
    return std::nullopt;
  }
  return value;
}

CodeArgument parseCode(const std::string& text, std::string_view what) {
  CodeArgument argument;
  const std::optional<std::int64_t> value = parseInteger(text, what);
  if (!value) {
    argument.exit_code = kExitUsage;
    return argument;
  }
  if (const bulgekit::Status why = bulgekit::checkCode(*value); !why.ok()) {
    printError(fmt::format("{}: {}", what, why.message()));
    argument.exit_code = kExitFaulty;
    return argument;
  }
  argument.code = static_cast<std::int32_t>(*value);
  return argument;
}

bulgekit::ReferenceScan scanTargetReferences(const EditTarget& target) {
  if (!target.wire) return {};
  bulgekit::ReferenceScan scan = bulgekit::scanReferences(*target.wire);
  for (const bulgekit::Diagnostic& diagnostic : scan.diagnostics) {
    printError("warning: cannot look for references in a scene: " + diagnostic.message);
  }
  return scan;
}

std::optional<bulgekit::ReadResult> peekCatalogue(const EditTarget& target) {
  std::error_code ec;
  if (!fs::exists(target.file.path, ec) && target.file.install_default) {
    return bulgekit::readCatalogue(bulgekit::defaultCatalogueText());
  }
  bulgekit::FileRead file = bulgekit::readFile(target.file.path.string());
  if (!file.ok()) {
    printError(bulgekit::firstError(file.diagnostics)->message);
    return std::nullopt;
  }
  return bulgekit::readCatalogue(std::make_shared<const std::string>(std::move(file.contents)));
}

std::string describe(const bulgekit::Definition& definition) {
  return fmt::format("bulge \"{}\" (code {})", definition.name, definition.code);
}

bool confirmChange(const EditTarget& target,
                   const std::vector<bulgekit::SceneReference>& references, std::string_view change,
                   bool yes) {
  if (references.empty()) return true;
  std::vector<std::string> scenes;
  std::map<std::string, std::string> joints;
  for (const bulgekit::SceneReference& reference : references) {
    const std::string scene = displayScene(target, reference.scene);
    if (!joints.count(scene)) scenes.push_back(scene);
    std::string& list = joints[scene];
    list +=
        fmt::format("{}{} (code {})", list.empty() ? "" : ", ", reference.joint, reference.code);
  }
  std::cerr << fmt::format("bulge: {} changes {} {} it, in {}:\n", change,
                           plural(references.size(), "joint", "joints"),
                           references.size() == 1 ? "that references" : "that reference",
                           plural(scenes.size(), "scene", "scenes"));
  for (const std::string& scene : scenes)
    std::cerr << fmt::format("  {}: {}\n", scene, joints[scene]);
  if (yes) {
    std::cerr << "bulge: going ahead (--yes)\n";
    return true;
  }
  if (::isatty(0) && ::isatty(2)) {
    std::cerr << "Go ahead? [y/N] " << std::flush;
    std::string answer;
    if (!std::getline(std::cin, answer)) answer.clear();
    answer = lowerTrimmed(answer);
    if (answer == "y" || answer == "yes") return true;
    printError("not confirmed; nothing was changed");
    return false;
  }
  printError(
      "refused: the scenes above would change, and there is no terminal to ask on; pass --yes to "
      "go ahead; nothing was changed");
  return false;
}

void reportLoad(const bulgekit::CatalogueFile& file, const bulgekit::LoadResult& load) {
  if (load.installed_default) {
    printError("installed the default catalogue at " + file.path.string());
  }
  for (const fs::path& removed : load.removed_temporaries) {
    printError(
        fmt::format("note: removed {}, left over from an interrupted save", removed.string()));
  }
  printDiagnostics(file.path.string(), load.read.diagnostics);
  // The load succeeded, so its own diagnostics are warnings (the errlog could not be appended to).
  for (const bulgekit::Diagnostic& warning : load.diagnostics) {
    printError("warning: " + warning.message);
  }
}

void reportPreserved(const bulgekit::CatalogueFile& file, std::size_t preserved) {
  if (preserved == 0) return;
  printError(fmt::format(
      "note: {} that could not be read {} written back verbatim, where {} stood; nothing of "
      "yours was dropped (fix {} with `bulge check {}`)",
      plural(preserved, "skipped definition", "skipped definitions"),
      preserved == 1 ? "was" : "were", preserved == 1 ? "it" : "they",
      preserved == 1 ? "it" : "them", file.path.string()));
}

namespace {

// Whether an edit that did not go through was refused (or invalid), the refusal then
// printed: such an edit exits kExitFaulty, a failed one kExitUsage.
bool reportRefusal(bulgekit::EditStatus status, const std::string& message) {
  if (status != bulgekit::EditStatus::kRefused && status != bulgekit::EditStatus::kInvalid) {
    return false;
  }
  printError(fmt::format("refused: {}; nothing was changed", message));
  return true;
}

// Prints what a journalled edit read and did; kExitOk when it succeeded.
int reportProjectEdit(const EditTarget& target, const bulgekit::ProjectEditResult& result) {
  reportRecovery(result.recovery);
  reportLoad(target.file, result.load);
  for (const bulgekit::Diagnostic& diagnostic : result.scene_diagnostics) {
    printError(
        fmt::format("{}: {}", bulgekit::severityName(diagnostic.severity), diagnostic.message));
  }
  if (result.status == bulgekit::EditStatus::kSaved ||
      result.status == bulgekit::EditStatus::kUnchanged) {
    return kExitOk;
  }
  const std::string message = bulgekit::firstErrorMessage(result.diagnostics);
  if (reportRefusal(result.status, message)) return kExitFaulty;
  for (const std::string& note : result.notes) printError(note);
  printError("error: " + message);
  return kExitUsage;
}

}  // namespace

int runCatalogueEdit(const EditTarget& target, const EditSpec& spec, bool yes) {
  std::vector<bulgekit::SceneReference> references;
  if (!spec.touched_codes.empty() && target.wire) {
    const bulgekit::ReferenceScan scan = scanTargetReferences(target);
    for (const bulgekit::SceneReference& reference : scan.references) {
      if (std::find(spec.touched_codes.begin(), spec.touched_codes.end(), reference.code) !=
          spec.touched_codes.end()) {
        references.push_back(reference);
      }
    }
  }

  // What the user confirmed, so that the transaction can tell whether someone
  // changed it between the question and the lock.
  std::optional<std::vector<std::optional<bulgekit::Definition>>> confirmed;
  auto snapshot = [&](const bulgekit::Catalogue& catalogue) {
    std::vector<std::optional<bulgekit::Definition>> out;
    for (std::int32_t code : spec.touched_codes) {
      const bulgekit::Definition* definition = bulgekit::findDefinition(catalogue, code);
      out.push_back(definition ? std::optional(*definition) : std::nullopt);
    }
    return out;
  };
  if (!references.empty()) {
    // Asking first and refusing afterwards would waste the user's yes.
    std::optional<bulgekit::ReadResult> now = peekCatalogue(target);
    if (!now) return kExitUsage;
    bulgekit::Catalogue trial = now->catalogue;
    const bulgekit::EditReport tried = spec.apply(trial);
    if (!tried.ok()) {
      printError(fmt::format("refused: {}; nothing was changed",
                             bulgekit::firstError(tried.diagnostics)->message));
      return kExitFaulty;
    }
    std::string change = spec.change;
    for (std::int32_t code : spec.touched_codes) {
      if (const bulgekit::Definition* definition = bulgekit::findDefinition(now->catalogue, code)) {
        change += fmt::format(" (\"{}\")", definition->name);
        break;
      }
    }
    if (!confirmChange(target, references, change, yes)) return kExitFaulty;
    confirmed = snapshot(now->catalogue);
  }

  bulgekit::EditReport report;
  auto edit = [&](bulgekit::Catalogue& catalogue) {
    if (confirmed && snapshot(catalogue) != *confirmed) {
      return bulgekit::EditOutcome::refuse(
          fmt::format("{} changed on disk after the change was confirmed; run the command again",
                      target.file.display_name));
    }
    report = spec.apply(catalogue);
    if (!report.ok())
      return bulgekit::EditOutcome::refuse(bulgekit::firstError(report.diagnostics)->message);
    return bulgekit::EditOutcome::save();
  };
  if (spec.plan_scenes && target.wire) {
    const bulgekit::ProjectEditResult result = bulgekit::editProject(
        target.file, bulgekit::Project{*target.root}, {spec.description, edit, spec.plan_scenes});
    const int exit_code = reportProjectEdit(target, result);
    if (exit_code != kExitOk) return exit_code;
    for (const std::string& warning : bulgekit::warningMessages(report.diagnostics)) {
      printError("warning: " + warning);
    }
    reportPreserved(target.file, result.preserved_skipped);
    return spec.done_scenes(report, result);
  }
  bulgekit::EditResult result = bulgekit::editCatalogue(target.file, edit);
  reportLoad(target.file, result.load);
  if (result.status == bulgekit::EditStatus::kSaved ||
      result.status == bulgekit::EditStatus::kUnchanged) {
    for (const std::string& warning : bulgekit::warningMessages(report.diagnostics)) {
      printError("warning: " + warning);
    }
    for (const std::string& warning : bulgekit::warningMessages(result.diagnostics)) {
      printError("warning: " + warning);
    }
    reportPreserved(target.file, result.preserved_skipped);
    return spec.done(report, result);
  }
  const std::string message = bulgekit::firstErrorMessage(result.diagnostics);
  if (reportRefusal(result.status, message)) return kExitFaulty;
  printError(message);
  return kExitUsage;
}

int runDefinitionEdit(const std::string& code, const ProjectOptions& project, bool yes,
                      const DescribeDefinitionEdit& describe) {
  const CodeArgument argument = parseCode(code, "CODE");
  if (!argument.code) return argument.exit_code;
  const std::optional<EditTarget> target = lookUpEditTarget(project);
  if (!target) return kExitUsage;
  EditSpec spec;
  spec.touched_codes = {*argument.code};
  describe(*argument.code, *target, spec);
  return runCatalogueEdit(*target, spec, yes);
}

std::string definitionName(const bulgekit::Catalogue& catalogue, std::int32_t code) {
  const bulgekit::Definition* definition = bulgekit::findDefinition(catalogue, code);
  return definition ? definition->name : std::string();
}

namespace {

std::string_view actionName(bulgekit::MergeAction action) {
  switch (action) {
    case bulgekit::MergeAction::kAdded:
      return "added";
    case bulgekit::MergeAction::kRecoded:
      return "recoded";
    case bulgekit::MergeAction::kKept:
      return "kept";
    case bulgekit::MergeAction::kMatched:
      return "matched";
  }
  return "?";
}

struct MergeOutput {
  bulgekit::MergeResult merged;
  bulgekit::SceneCopyPlan plan;
  std::vector<fs::path> written;
};

void printMergeText(const EditTarget& target, const MergeSpec& spec, const MergeOutput& out) {
  for (const bulgekit::MergeEntry& entry : out.merged.entries) {
    switch (entry.action) {
      case bulgekit::MergeAction::kAdded:
        std::cout << fmt::format("added    \"{}\" as code {}\n", entry.name, entry.code);
        break;
      case bulgekit::MergeAction::kRecoded:
        std::cout << fmt::format("recoded  \"{}\" {} -> {} (code {} is \"{}\" here)\n", entry.name,
                                 entry.incoming_code, entry.code, entry.incoming_code,
                                 entry.clash_with);
        break;
      case bulgekit::MergeAction::kMatched:
        std::cout << fmt::format("matched  \"{}\" {} -> {} (the same bulge is here as code {})\n",
                                 entry.name, entry.incoming_code, entry.code, entry.code);
        break;
      case bulgekit::MergeAction::kKept:
        std::cout << fmt::format("kept     \"{}\" code {} (already here)\n", entry.name,
                                 entry.code);
        break;
    }
  }
  if (out.merged.remap.empty()) {
    std::cout << "remap table: empty (every incoming code is kept)\n";
  } else {
    std::cout << fmt::format("remap table: {} (incoming code -> code here)\n",
                             plural(out.merged.remap.size(), "entry", "entries"))
              << bulgekit::formatRemap(out.merged.remap);
  }
  if (spec.scenes_from) {
    for (const auto& item : out.plan.scenes) {
      std::string changes;
      for (const bulgekit::RemappedJoint& joint : out.plan.joints) {
        if (joint.scene != item.to) continue;
        changes += fmt::format("{}{} {} -> {}", changes.empty() ? "" : ", ", joint.joint,
                               joint.from, joint.to);
      }
      std::cout << fmt::format("scene    {} -> {}: {}\n", item.from.string(),
                               displayScene(target, item.to),
                               changes.empty() ? "no code changed" : changes);
    }
    for (const fs::path& identical : out.plan.identical) {
      std::cout << fmt::format("scene    {}: already there, identical\n",
                               displayScene(target, identical));
    }
  }
  std::size_t counts[4] = {0, 0, 0, 0};
  for (const bulgekit::MergeEntry& entry : out.merged.entries) {
    ++counts[static_cast<int>(entry.action)];
  }
  std::cout << fmt::format(
      "{} {} into {}: {} added, {} recoded, {} matched, {} kept{}\n",
      spec.dry_run ? "dry run, nothing written: would merge" : "merged", spec.source_name,
      target.file.path.string(), counts[0], counts[1], counts[3], counts[2],
      spec.scenes_from ? fmt::format(", {} copied", plural(spec.dry_run ? out.plan.scenes.size()
                                                                        : out.written.size(),
                                                           "scene", "scenes"))
                       : std::string());
}

void printMergeJson(const EditTarget& target, const MergeSpec& spec, const MergeOutput& out) {
  nlohmann::ordered_json json;
  json["source"] = spec.source_name;
  json["target"] = target.file.path.string();
  json["dry_run"] = spec.dry_run;
  json["entries"] = nlohmann::ordered_json::array();
  for (const bulgekit::MergeEntry& entry : out.merged.entries) {
    nlohmann::ordered_json item;
    item["action"] = actionName(entry.action);
    item["name"] = entry.name;
    item["incoming_code"] = entry.incoming_code;
    item["code"] = entry.code;
    if (!entry.clash_with.empty()) item["clash_with"] = entry.clash_with;
    json["entries"].push_back(item);
  }
  json["remap"] = nlohmann::ordered_json::array();
  for (const bulgekit::CodeRemap& entry : out.merged.remap) {
    json["remap"].push_back({{"from", entry.from}, {"to", entry.to}, {"name", entry.name}});
  }
  json["scenes"] = nlohmann::ordered_json::array();
  for (const auto& item : out.plan.scenes) {
    json["scenes"].push_back({{"from", item.from.string()}, {"to", displayScene(target, item.to)}});
  }
  json["identical_scenes"] = nlohmann::ordered_json::array();
  for (const fs::path& identical : out.plan.identical) {
    json["identical_scenes"].push_back(displayScene(target, identical));
  }
  json["joints"] = nlohmann::ordered_json::array();
  for (const bulgekit::RemappedJoint& joint : out.plan.joints) {
    json["joints"].push_back({{"scene", displayScene(target, joint.scene)},
                              {"joint", joint.joint},
                              {"from", joint.from},
                              {"to", joint.to}});
  }
  std::cout << json.dump(2) << '\n';
}

bulgekit::MergeResult mergeInto(const bulgekit::Catalogue& catalogue, const MergeSpec& spec) {
  if (spec.codes) return bulgekit::copyDefinitions(catalogue, spec.incoming, *spec.codes);
  return bulgekit::mergeCatalogues(catalogue, spec.incoming);
}

void printPlanDiagnostics(const bulgekit::SceneCopyPlan& plan) {
  for (const bulgekit::Diagnostic& diagnostic : plan.diagnostics) {
    printError(
        fmt::format("{}: {}", bulgekit::severityName(diagnostic.severity), diagnostic.message));
  }
}

}  // namespace

int runMerge(const EditTarget& target, const MergeSpec& spec) {
  if (spec.scenes_from && !target.wire) {
    printError(
        fmt::format("--scenes: {} belongs to no project, so there is no wire/ folder to copy "
                    "the scenes into; use --project DIR",
                    target.file.path.string()));
    return kExitUsage;
  }
  MergeOutput out;
  auto plan = [&](const bulgekit::MergeResult& merged) {
    if (spec.scenes_from)
      out.plan = bulgekit::planSceneCopy(*spec.scenes_from, *target.wire, merged.remap);
  };

  if (spec.dry_run) {
    std::optional<bulgekit::ReadResult> now = peekCatalogue(target);
    if (!now) return kExitUsage;
    out.merged = mergeInto(now->catalogue, spec);
    if (!out.merged.ok()) {
      printError(fmt::format("refused: {}; nothing was changed",
                             bulgekit::firstError(out.merged.diagnostics)->message));
      return kExitFaulty;
    }
    plan(out.merged);
    printPlanDiagnostics(out.plan);
    if (spec.json) {
      printMergeJson(target, spec, out);
    } else {
      printMergeText(target, spec, out);
    }
    return out.plan.ok() ? kExitOk : kExitFaulty;
  }

  if (spec.scenes_from) {
    // The catalogue and the copied scenes change together: one journalled
    // transaction, so that a kill or a full disk leaves all or none of them.
    auto edit = [&](bulgekit::Catalogue& catalogue) {
      out.merged = mergeInto(catalogue, spec);
      if (!out.merged.ok())
        return bulgekit::EditOutcome::refuse(bulgekit::firstError(out.merged.diagnostics)->message);
      if (!out.merged.changed()) return bulgekit::EditOutcome::keep();
      catalogue = out.merged.catalogue;
      return bulgekit::EditOutcome::save();
    };
    // Planned under the lock, so that the remap the scenes get is the one saved.
    auto plan_scenes = [&](const bulgekit::Catalogue&) {
      bulgekit::SceneCopyDocuments documents =
          bulgekit::remapSceneCopy(*spec.scenes_from, *target.wire, out.merged.remap);
      out.plan = documents.plan;
      bulgekit::ScenePlan scenes;
      for (const bulgekit::Diagnostic& diagnostic : documents.plan.diagnostics) {
        if (diagnostic.severity == bulgekit::Severity::kError)
          scenes.diagnostics.push_back(diagnostic);
      }
      for (bulgekit::RemappedScene& scene : documents.scenes) {
        bulgekit::SceneToWrite planned{scene.item.to, true, {}, std::move(scene.document), {}};
        for (const bulgekit::RemappedJoint& joint : scene.joints) {
          planned.joints.push_back({joint.joint, joint.from, joint.to});
        }
        scenes.scenes.push_back(std::move(planned));
      }
      return scenes;
    };
    bulgekit::ProjectEditResult result = bulgekit::editProject(
        target.file, bulgekit::Project{*target.root},
        {fmt::format("merge {} with its scenes", spec.source_name), edit, plan_scenes});
    printPlanDiagnostics(out.plan);
    bulgekit::ProjectEditResult quiet = result;
    quiet.scene_diagnostics.clear();  // printed with the plan, above
    if (quiet.status == bulgekit::EditStatus::kRefused && !out.plan.ok()) {
      bulgekit::Diagnostic refused;
      refused.message = "some scenes cannot be copied (see above)";
      quiet.diagnostics = {refused};
    }
    const int exit_code = reportProjectEdit(target, quiet);
    if (exit_code != kExitOk) return exit_code;
    reportPreserved(target.file, result.preserved_skipped);
    for (const bulgekit::SceneToWrite& scene : result.written) out.written.push_back(scene.path);
    if (spec.json) {
      printMergeJson(target, spec, out);
    } else {
      printMergeText(target, spec, out);
    }
    return kExitOk;
  }

  bulgekit::EditResult result =
      bulgekit::editCatalogue(target.file, [&](bulgekit::Catalogue& catalogue) {
        out.merged = mergeInto(catalogue, spec);
        if (!out.merged.ok())
          return bulgekit::EditOutcome::refuse(
              bulgekit::firstError(out.merged.diagnostics)->message);
        if (!out.merged.changed()) return bulgekit::EditOutcome::keep();
        catalogue = out.merged.catalogue;
        return bulgekit::EditOutcome::save();
      });
  reportLoad(target.file, result.load);
  printPlanDiagnostics(out.plan);
  switch (result.status) {
    case bulgekit::EditStatus::kSaved:
    case bulgekit::EditStatus::kUnchanged:
      break;
    case bulgekit::EditStatus::kRefused:
    case bulgekit::EditStatus::kInvalid:
      printError(fmt::format("refused: {}; nothing was changed",
                             bulgekit::firstErrorMessage(result.diagnostics)));
      return kExitFaulty;
    case bulgekit::EditStatus::kFailed:
      printError(bulgekit::firstErrorMessage(result.diagnostics));
      return kExitUsage;
  }
  for (const std::string& warning : bulgekit::warningMessages(result.diagnostics)) {
    printError("warning: " + warning);
  }
  reportPreserved(target.file, result.preserved_skipped);
  if (spec.json) {
    printMergeJson(target, spec, out);
  } else {
    printMergeText(target, spec, out);
  }
  return kExitOk;
}

}  // namespace bulge
