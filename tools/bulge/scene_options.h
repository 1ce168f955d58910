// Shared by the subcommands that read a scene: loading it with its
// diagnostics printed, and the catalogue its joints' codes refer to.
#pragma once

#include <optional>
#include <string>

#include "bulgekit/scene.h"
#include "project_options.h"

namespace bulge {

// Loads SCENE and prints its diagnostics. nullopt (error printed) when it
// cannot be used, with `failure_exit` set: kExitUsage when the file cannot be
// read at all, kExitFaulty when its content is at fault.
// `allow_attribute_errors` keeps a document whose only faults are bad joint
// attributes, so that assign/unassign can repair them.
std::optional<bulgekit::SceneDocument> loadSceneFile(const std::string& path, int& failure_exit,
                                                     bool allow_attribute_errors = false);

// The catalogue for a scene: --catalogue, else --project, else the project the
// scene lies in, else $BULGE_PROJECT or the nearest misc_data/ above.
std::optional<ProjectCatalogue> loadCatalogueForScene(const ProjectOptions& options,
                                                      const std::string& scene_path);

// Saves a scene the user owns: the previous file is kept as SCENE.bak first.
bool saveSceneKeepingBackup(const bulgekit::SceneDocument& document, const std::string& path);

// The animation named by NAME|INDEX, the first one when empty, -1 when the
// scene has none. Prints the error and returns nullopt for an unknown name.
std::optional<int> chooseAnimation(const bulgekit::SceneDocument& document, const std::string& key);

}  // namespace bulge
