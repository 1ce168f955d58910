// bulge assign SCENE JOINT CODE [...]: gives a joint a bulge, by code.
#include <fmt/format.h>

#include <iostream>
#include <memory>

#include "command.h"
#include "scene_options.h"

namespace bulge {
namespace {

struct AssignOptions {
  std::string scene;
  std::string joint;
  std::int32_t code = 0;
  std::optional<double> factor;
  std::optional<double> angle;
  bool mirror = false;
  std::optional<std::string> driver;
  ProjectOptions project;
};

// The joint's current attributes, so that re-assigning a code keeps the rest.
std::optional<bulgekit::BulgeAttributes> currentAttributes(const bulgekit::SceneDocument& document,
                                                           const std::string& joint) {
  for (const bulgekit::SceneSkin& skin : bulgekit::sceneSkins(document)) {
    for (const bulgekit::RigJoint& j : skin.skeleton.joints) {
      if (j.name == joint && j.bulge) return j.bulge;
    }
  }
  return std::nullopt;
}

int runAssign(const AssignOptions& options) {
  std::optional<ProjectCatalogue> catalogue;
  const bulgekit::Definition* definition = nullptr;
  bulgekit::BulgeAttributes attributes;
  const int exit_code = editSceneFile(options.scene, [&](bulgekit::SceneDocument& document) {
    catalogue = loadCatalogueForScene(options.project, options.scene);
    if (!catalogue) return kExitUsage;
    definition = bulgekit::findDefinition(catalogue->load.read.catalogue, options.code);
    if (!definition) {
      printError(
          fmt::format("joint '{}': bulge code {} is not in the catalogue {}; `bulge list` "
                      "shows the codes there are",
                      options.joint, options.code, catalogue->lookup.file->path.string()));
      return kExitFaulty;
    }
    attributes = currentAttributes(document, options.joint).value_or(bulgekit::BulgeAttributes{});
    attributes.code = options.code;
    if (options.factor) attributes.factor = *options.factor;
    if (options.angle) attributes.angle = *options.angle;
    if (options.mirror) attributes.mirror = true;
    if (options.driver) attributes.driver = *options.driver;
    if (bulgekit::Status error = bulgekit::assignBulge(document, options.joint, attributes);
        !error.ok()) {
      printError(error.message());
      return kExitFaulty;
    }
    return kExitOk;
  });
  if (exit_code != kExitOk) return exit_code;
  std::cout << fmt::format(
      "{}: joint '{}' now bulges with \"{}\" (code {}), factor {}, full at {} "
      "degrees{}{}\n",
      options.scene, options.joint, definition->name, definition->code, attributes.factor,
      attributes.angle, attributes.mirror ? ", mirrored" : "",
      attributes.driver.empty() ? "" : ", driven by '" + attributes.driver + "'");
  return kExitOk;
}

void setupAssign(CLI::App& app) {
  auto options = std::make_shared<AssignOptions>();
  CLI::App* command = app.add_subcommand("assign", "Give a joint of a scene a bulge definition");
  command->footer(
      "The joint stores only the code (and its factor, angle, mirror and driver) in its\n"
      "node extras; the shape stays in the catalogue. The scene is saved in place and\n"
      "the previous file kept as SCENE.bak.\n\n"
      "Example:\n  bulge assign wire/arm.gltf upperarm_l 2 --factor 1.2 --angle 100\n"
      "  bulge assign wire/arm.gltf upperarm_r 2 --mirror");
  command->add_option("SCENE", options->scene, "The .gltf or .glb scene")->required();
  command->add_option("JOINT", options->joint, "The joint's node name")->required();
  command->add_option("CODE", options->code, "The bulge definition's code")->required();
  command->add_option("--factor", options->factor, "Gain on the whole bulge (default 1)");
  command->add_option("--angle", options->angle,
                      "Bend in degrees at which the bulge is full (default 90; 0 = always full)");
  command->add_flag("--mirror", options->mirror,
                    "Read the sections at 360 - angle, for the opposite limb");
  command->add_option("--driver", options->driver,
                      "Joint whose bend drives the bulge (default: the first child)");
  addProjectOptions(command, options->project);
  command->callback([options] { exitCode() = runAssign(*options); });
}

BULGE_COMMAND(200, setupAssign);

}  // namespace
}  // namespace bulge
