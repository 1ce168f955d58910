#include "bulgekit/merge.h"

#include <algorithm>
#include <cctype>
#include <iterator>
#include <set>
#include <utility>

#include <fmt/format.h>

#include "bulgekit/editing.h"
#include "bulgekit/journal.h"
#include "bulgekit/scene.h"
#include "posix_file.h"
#include "status.h"

namespace bulgekit {

namespace fs = std::filesystem;

namespace {

// The target's definition that `incoming` duplicates: same name and shape,
// preferring one under the same code so that merging a catalogue into itself
// matches every definition with itself.
const Definition* findSame(const Catalogue& catalogue, const Definition& incoming) {
  const Definition* match = nullptr;
  for (const Definition& definition : catalogue.definitions) {
    if (definition.name != incoming.name || definition.sections != incoming.sections) continue;
    if (definition.code == incoming.code) return &definition;
    if (!match) match = &definition;
  }
  return match;
}

MergeResult mergeDefinitions(const Catalogue& target, const std::vector<const Definition*>& chosen,
                             const Catalogue& incoming) {
  MergeResult result;
  result.catalogue = target;
  std::vector<std::int32_t> incoming_codes;
  for (const Definition& definition : incoming.definitions)
    incoming_codes.push_back(definition.code);
  for (const Definition* definition : chosen) {
    MergeEntry entry;
    entry.name = definition->name;
    entry.incoming_code = definition->code;
    if (const Definition* same = findSame(result.catalogue, *definition)) {
      entry.code = same->code;
      entry.action = same->code == definition->code ? MergeAction::kKept : MergeAction::kMatched;
    } else {
      Definition added = *definition;
      const Definition* holder = findDefinition(result.catalogue, definition->code);
      // A skipped definition's code is reserved: taking it would clash once it is fixed.
      const SkippedText* skipped =
          holder ? nullptr : findSkipped(result.catalogue, definition->code);
      if (holder || skipped) {
        const std::optional<std::int32_t> code = nextFreeCode(result.catalogue, incoming_codes);
        if (!code) {
          result.diagnostics.push_back(errorDiagnostic(
              fmt::format("cannot give \"{}\" (code {}) a new code: every code is in use",
                          definition->name, definition->code)));
          return result;
        }
        entry.action = MergeAction::kRecoded;
        entry.clash_with = holder                  ? holder->name
                           : skipped->reason.bulge ? *skipped->reason.bulge
                                                   : "a definition that could not be read";
        added.code = *code;
      } else {
        entry.action = MergeAction::kAdded;
      }
      entry.code = added.code;
      EditReport report =
          insertDefinition(result.catalogue, result.catalogue.definitions.size(), std::move(added));
      if (!report.ok()) {
        result.diagnostics.push_back(errorDiagnostic(
            fmt::format("cannot merge \"{}\" (code {}): {}", definition->name, definition->code,
                        firstError(report.diagnostics)->message)));
        return result;
      }
    }
    if (entry.code != entry.incoming_code) {
      result.remap.push_back(CodeRemap{entry.incoming_code, entry.code, entry.name});
    }
    result.entries.push_back(std::move(entry));
  }
  return result;
}

bool isSceneFile(const fs::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension == ".gltf" || extension == ".glb";
}

std::vector<fs::path> sceneFiles(const fs::path& dir) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    std::error_code type_ec;
    if (it->is_regular_file(type_ec) && isSceneFile(it->path()) &&
        !isJournalTemporary(it->path().filename().string())) {
      files.push_back(it->path());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

// Never blocks on a FIFO, never reads a device (docs/security.md).
std::optional<std::string> readBytes(const fs::path& path) {
  return posix::readRegularFile(path, posix::kMaxFileBytes).contents;
}

// Every joint whose code the remap changes, each named once (a node may be a
// joint of several skins), with the attributes it holds now.
std::vector<std::pair<std::string, BulgeAttributes>> jointsToRemap(
    const SceneDocument& document, std::span<const CodeRemap> remap) {
  std::vector<std::pair<std::string, BulgeAttributes>> joints;
  std::set<std::string> seen;
  for (const SceneSkin& skin : sceneSkins(document)) {
    for (const RigJoint& joint : skin.skeleton.joints) {
      if (!joint.bulge || remapCode(remap, joint.bulge->code) == joint.bulge->code) continue;
      if (seen.insert(joint.name).second) joints.emplace_back(joint.name, *joint.bulge);
    }
  }
  return joints;
}

bool isBinary(const fs::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension == ".glb";
}

// What copying would write, so that a scene already copied by an earlier run
// of the same merge counts as identical and the merge can simply be run again.
std::optional<std::string> remappedBytes(
    SceneDocument document, const std::vector<std::pair<std::string, BulgeAttributes>>& joints,
    std::span<const CodeRemap> remap, bool binary) {
  for (auto [name, attributes] : joints) {
    attributes.code = remapCode(remap, attributes.code);
    if (!assignBulge(document, name, attributes).ok()) return std::nullopt;
  }
  SceneBytes bytes = encodeScene(document, binary);
  if (!bytes.ok()) return std::nullopt;
  return std::string(bytes.bytes.begin(), bytes.bytes.end());
}

struct PlannedScene {
  SceneCopyPlan::Item item;
  std::optional<SceneDocument> document;
  std::vector<std::pair<std::string, BulgeAttributes>> joints;
};

struct FullPlan {
  SceneCopyPlan plan;
  std::vector<PlannedScene> scenes;
};

FullPlan makePlan(const fs::path& from_dir, const fs::path& to_dir,
                  std::span<const CodeRemap> remap) {
  FullPlan full;
  std::error_code ec;
  if (!fs::is_directory(from_dir, ec)) {
    full.plan.diagnostics.push_back(
        errorDiagnostic(fmt::format("'{}' is not a folder of scenes", from_dir.string())));
    return full;
  }
  for (const fs::path& file : sceneFiles(from_dir)) {
    SceneLoadResult loaded = loadScene(file);
    if (!loaded.document) {
      for (const Diagnostic& d : loaded.diagnostics) {
        if (d.severity == Severity::kError) full.plan.diagnostics.push_back(d);
      }
      continue;
    }
    for (Diagnostic d : loaded.diagnostics) {
      d.severity = Severity::kWarning;
      full.plan.diagnostics.push_back(std::move(d));
    }
    PlannedScene scene;
    scene.item = {file, to_dir / file.filename()};
    scene.joints = jointsToRemap(*loaded.document, remap);
    if (fs::exists(scene.item.to, ec)) {
      const std::optional<std::string> existing = readBytes(scene.item.to);
      const std::optional<std::string> wanted =
          scene.joints.empty()
              ? readBytes(file)
              : remappedBytes(*loaded.document, scene.joints, remap, isBinary(scene.item.to));
      if (existing && wanted && *existing == *wanted) {
        full.plan.identical.push_back(scene.item.to);
        continue;
      }
      full.plan.diagnostics.push_back(errorDiagnostic(fmt::format(
          "'{}' already exists and differs from '{}'; it is never overwritten: rename one of them",
          scene.item.to.string(), file.string())));
      continue;
    }
    for (const auto& [name, attributes] : scene.joints) {
      full.plan.joints.push_back(
          {scene.item.to, name, attributes.code, remapCode(remap, attributes.code)});
    }
    full.plan.scenes.push_back(scene.item);
    scene.document = std::move(loaded.document);
    full.scenes.push_back(std::move(scene));
  }
  return full;
}

}  // namespace

bool MergeResult::changed() const {
  return std::any_of(entries.begin(), entries.end(), [](const MergeEntry& entry) {
    return entry.action == MergeAction::kAdded || entry.action == MergeAction::kRecoded;
  });
}

MergeResult mergeCatalogues(const Catalogue& target, const Catalogue& incoming) {
  std::vector<const Definition*> chosen;
  for (const Definition& definition : incoming.definitions) chosen.push_back(&definition);
  return mergeDefinitions(target, chosen, incoming);
}

MergeResult copyDefinitions(const Catalogue& target, const Catalogue& source,
                            std::span<const std::int32_t> codes) {
  std::vector<const Definition*> chosen;
  std::set<std::int32_t> seen;
  for (std::int32_t code : codes) {
    if (!seen.insert(code).second) continue;
    const Definition* definition = findDefinition(source, code);
    if (!definition) {
      MergeResult result;
      result.catalogue = target;
      result.diagnostics.push_back(
          errorDiagnostic(fmt::format("no bulge with code {} in the source catalogue", code)));
      return result;
    }
    chosen.push_back(definition);
  }
  return mergeDefinitions(target, chosen, source);
}

std::string formatRemap(std::span<const CodeRemap> remap) {
  std::string out;
  for (const CodeRemap& entry : remap) {
    out += fmt::format("{} -> {}  \"{}\"\n", entry.from, entry.to, entry.name);
  }
  return out;
}

std::int32_t remapCode(std::span<const CodeRemap> remap, std::int32_t code) {
  for (const CodeRemap& entry : remap) {
    if (entry.from == code) return entry.to;
  }
  return code;
}

SceneCopyPlan planSceneCopy(const fs::path& from_dir, const fs::path& to_dir,
                            std::span<const CodeRemap> remap) {
  return makePlan(from_dir, to_dir, remap).plan;
}

SceneCopyDocuments remapSceneCopy(const fs::path& from_dir, const fs::path& to_dir,
                                  std::span<const CodeRemap> remap) {
  SceneCopyDocuments out;
  FullPlan full = makePlan(from_dir, to_dir, remap);
  out.plan = std::move(full.plan);
  if (!out.plan.ok()) return out;
  for (PlannedScene& scene : full.scenes) {
    RemappedScene remapped{scene.item, std::move(*scene.document), {}};
    for (auto& [name, attributes] : scene.joints) {
      const std::int32_t from = attributes.code;
      attributes.code = remapCode(remap, from);
      if (Status error = assignBulge(remapped.document, name, attributes); !error.ok()) {
        out.plan.diagnostics.insert(out.plan.diagnostics.end(), error.diagnostics.begin(),
                                    error.diagnostics.end());
        out.scenes.clear();
        return out;
      }
      remapped.joints.push_back({scene.item.to, name, from, attributes.code});
    }
    out.scenes.push_back(std::move(remapped));
  }
  return out;
}

SceneCopyResult copyScenes(const fs::path& from_dir, const fs::path& to_dir,
                           std::span<const CodeRemap> remap) {
  SceneCopyResult result;
  FullPlan full = makePlan(from_dir, to_dir, remap);
  result.diagnostics = full.plan.diagnostics;
  if (!full.plan.ok()) return result;
  std::error_code ec;
  fs::create_directories(to_dir, ec);
  if (ec) {
    result.diagnostics.push_back(errorDiagnostic(
        fmt::format("cannot create the folder '{}': {}", to_dir.string(), ec.message())));
    return result;
  }
  for (PlannedScene& scene : full.scenes) {
    SceneDocument& document = *scene.document;
    std::vector<RemappedJoint> joints;
    bool failed = false;
    for (auto& [name, attributes] : scene.joints) {
      const std::int32_t from = attributes.code;
      attributes.code = remapCode(remap, from);
      if (Status error = assignBulge(document, name, attributes); !error.ok()) {
        result.diagnostics.insert(result.diagnostics.end(), error.diagnostics.begin(),
                                  error.diagnostics.end());
        failed = true;
        break;
      }
      joints.push_back({scene.item.to, name, from, attributes.code});
    }
    if (failed) continue;
    if (Status error = saveScene(document, scene.item.to); !error.ok()) {
      result.diagnostics.insert(result.diagnostics.end(), error.diagnostics.begin(),
                                error.diagnostics.end());
      continue;
    }
    result.written.push_back(scene.item.to);
    result.joints.insert(result.joints.end(), joints.begin(), joints.end());
  }
  return result;
}

}  // namespace bulgekit
