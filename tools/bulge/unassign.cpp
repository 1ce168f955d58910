// bulge unassign SCENE JOINT: takes a joint's bulge away.
#include <iostream>
#include <memory>

#include "command.h"
#include "scene_options.h"

namespace bulge {
namespace {

struct UnassignOptions {
  std::string scene;
  std::string joint;
};

int runUnassign(const UnassignOptions& options) {
  const int exit_code = editSceneFile(options.scene, [&](bulgekit::SceneDocument& document) {
    if (bulgekit::Status error = bulgekit::unassignBulge(document, options.joint); !error.ok()) {
      printError(error.message());
      return kExitFaulty;
    }
    return kExitOk;
  });
  if (exit_code != kExitOk) return exit_code;
  std::cout << options.scene << ": joint '" << options.joint << "' has no bulge now\n";
  return kExitOk;
}

void setupUnassign(CLI::App& app) {
  auto options = std::make_shared<UnassignOptions>();
  CLI::App* command = app.add_subcommand("unassign", "Remove a joint's bulge attributes");
  command->footer(
      "Removes the bulge_* keys from the joint's node extras; other extras stay.\n"
      "The previous file is kept as SCENE.bak.\n\n"
      "Example:\n  bulge unassign wire/arm.gltf upperarm_l");
  command->add_option("SCENE", options->scene, "The .gltf or .glb scene")->required();
  command->add_option("JOINT", options->joint, "The joint's node name")->required();
  command->callback([options] { exitCode() = runUnassign(*options); });
}

BULGE_COMMAND(210, setupUnassign);

}  // namespace
}  // namespace bulge
