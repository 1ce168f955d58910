#include "scene_options.h"

#include <filesystem>

#include "bulgekit/file_io.h"
#include "command.h"

namespace bulge {

std::optional<bulgekit::SceneDocument> loadSceneFile(const std::string& path, int& failure_exit,
                                                     bool allow_attribute_errors,
                                                     bulgekit::SceneContent* content) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    printError("cannot read '" + path +
               "': " + (std::filesystem::exists(path, ec) ? "it is not a file" : "no such file"));
    failure_exit = kExitUsage;
    return std::nullopt;
  }
  failure_exit = kExitFaulty;
  bulgekit::SceneForBake for_bake;
  if (content) for_bake = bulgekit::loadSceneForBake(path);
  bulgekit::SceneLoadResult loaded = content ? std::move(for_bake.load) : bulgekit::loadScene(path);
  if (content && for_bake.content) *content = *for_bake.content;
  printDiagnostics(path, loaded.diagnostics);
  if (!loaded.document) return std::nullopt;
  if (!allow_attribute_errors && bulgekit::hasErrors(loaded.diagnostics)) return std::nullopt;
  return std::move(loaded.document);
}

std::optional<ProjectCatalogue> loadCatalogueForScene(const ProjectOptions& options,
                                                      const std::string& scene_path) {
  return loadProjectCatalogue(options, std::filesystem::path(scene_path));
}

std::optional<bulgekit::LoadedState> sceneStateBeforeReading(const std::string& path) {
  const bulgekit::FileState current = bulgekit::fileState(path);
  if (!current.ok()) printError(bulgekit::firstErrorMessage(current.diagnostics));
  return current.state;
}

bool saveSceneKeepingBackup(const bulgekit::SceneDocument& document, const std::string& path,
                            const bulgekit::LoadedState& expected, int& failure_exit) {
  const bulgekit::SceneSaveResult saved =
      bulgekit::saveSceneChecked(document, path, expected, /*keep_backup=*/true);
  reportRecovery(saved.recovery);
  if (saved.ok()) return true;
  failure_exit = saved.status == bulgekit::SceneSaveStatus::kStale ? kExitFaulty : kExitUsage;
  printError((saved.status == bulgekit::SceneSaveStatus::kStale ? "refused: " : "") +
             bulgekit::firstErrorMessage(saved.diagnostics));
  return false;
}

int editSceneFile(const std::string& path,
                  const std::function<int(bulgekit::SceneDocument& document)>& edit) {
  // Taken before the scene is read, so that a save made meanwhile is seen at ours.
  const std::optional<bulgekit::LoadedState> expected = sceneStateBeforeReading(path);
  if (!expected) return kExitUsage;
  int failure_exit = kExitFaulty;
  std::optional<bulgekit::SceneDocument> document = loadSceneFile(path, failure_exit, true);
  if (!document) return failure_exit;
  if (const int exit_code = edit(*document); exit_code != kExitOk) return exit_code;
  if (!saveSceneKeepingBackup(*document, path, *expected, failure_exit)) return failure_exit;
  return kExitOk;
}

std::optional<int> chooseAnimation(const bulgekit::SceneDocument& document,
                                   const std::string& key) {
  if (key.empty()) return bulgekit::animations(document).empty() ? -1 : 0;
  std::optional<int> found = bulgekit::findAnimation(document, key);
  if (!found) {
    std::string names;
    for (const auto& info : bulgekit::animations(document)) names += " '" + info.name + "'";
    printError("no animation '" + key + "' in " + document.name() +
               (names.empty() ? " (it has none)" : "; it has" + names));
  }
  return found;
}

}  // namespace bulge
