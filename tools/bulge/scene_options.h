// Shared by the subcommands that read a scene: loading it with its
// diagnostics printed, and the catalogue its joints' codes refer to.
#pragma once

#include <functional>
#include <optional>
#include <string>

#include "bulgekit/rebake.h"
#include "bulgekit/scene.h"
#include "project_options.h"

namespace bulge {

// Loads SCENE and prints its diagnostics. nullopt (error printed) when it
// cannot be used, with `failure_exit` set: kExitUsage when the file cannot be
// read at all, kExitFaulty when its content is at fault.
// `allow_attribute_errors` keeps a document whose only faults are bad joint
// attributes, so that assign/unassign can repair them. With `content`, the
// hashes of the bytes read are stored there (a bake's provenance, docs/rebake.md).
std::optional<bulgekit::SceneDocument> loadSceneFile(const std::string& path, int& failure_exit,
                                                     bool allow_attribute_errors = false,
                                                     bulgekit::SceneContent* content = nullptr);

// The catalogue for a scene: --catalogue, else --project, else the project the
// scene lies in, else $BULGE_PROJECT or the nearest misc_data/ above.
std::optional<ProjectCatalogue> loadCatalogueForScene(const ProjectOptions& options,
                                                      const std::string& scene_path);

// The content state of SCENE before it is read, for saveSceneKeepingBackup's
// stale check; nullopt (error printed) when it cannot be read.
std::optional<bulgekit::LoadedState> sceneStateBeforeReading(const std::string& path);

// Saves a scene the user owns, under its project's lock: the previous file is
// kept as SCENE.bak first; refused when the scene is no longer `expected`
// (another command saved it since it was read). On failure the error has been
// printed and `failure_exit` says how to exit: kExitFaulty for a refused stale
// save, kExitUsage for a system error.
bool saveSceneKeepingBackup(const bulgekit::SceneDocument& document, const std::string& path,
                            const bulgekit::LoadedState& expected, int& failure_exit);

// An edit of a scene the user owns (assign, unassign): SCENE's state taken
// (sceneStateBeforeReading()), SCENE read keeping bad joint attributes so that they
// can be repaired (loadSceneFile()), changed by `edit`, and saved with
// saveSceneKeepingBackup(). `edit` returns kExitOk to save, or else the exit code,
// its error printed, to stop with nothing saved. Returns kExitOk once saved, else
// the exit code (the error printed).
int editSceneFile(const std::string& path,
                  const std::function<int(bulgekit::SceneDocument& document)>& edit);

// The animation named by NAME|INDEX, the first one when empty, -1 when the
// scene has none. Prints the error and returns nullopt for an unknown name.
std::optional<int> chooseAnimation(const bulgekit::SceneDocument& document, const std::string& key);

}  // namespace bulge
