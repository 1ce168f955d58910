// bulge bake SCENE -o OUT.glb [--fps F]: bulges as morph targets for any viewer.
#include <fmt/format.h>

#include <iostream>
#include <memory>

#include "bulgekit/character.h"
#include "command.h"
#include "progress.h"
#include "scene_options.h"

namespace bulge {
namespace {

struct BakeCommandOptions {
  std::string scene;
  std::string output;
  double fps = 0;
  ProjectOptions project;
};

int runBake(const BakeCommandOptions& options) {
  if (options.fps < 0) {
    printError("--fps must not be negative");
    return kExitUsage;
  }
  int failure_exit = kExitFaulty;
  std::optional<bulgekit::SceneDocument> document = loadSceneFile(options.scene, failure_exit);
  if (!document) return failure_exit;
  std::optional<ProjectCatalogue> catalogue = loadCatalogueForScene(options.project, options.scene);
  if (!catalogue) return kExitUsage;
  ProgressBar progress("bake");
  bulgekit::BakeOptions bake_options;
  bake_options.fps = options.fps;
  bake_options.progress = [&progress](double fraction) { progress.update(fraction); };
  bulgekit::BakeResult result =
      bulgekit::bakeCharacter(*document, catalogue->load.read.catalogue, bake_options);
  progress.finish();
  printDiagnostics(options.scene, result.diagnostics);
  if (!result.ok()) return kExitFaulty;
  if (std::optional<bulgekit::Diagnostic> error = bulgekit::saveScene(*document, options.output)) {
    printError(error->message);
    return kExitUsage;
  }
  std::cout << fmt::format(
      "wrote {}: {} morph target{}, {} animation{} with bulge weights ({} samples)\n",
      options.output, result.targets.size(), result.targets.size() == 1 ? "" : "s",
      result.animations, result.animations == 1 ? "" : "s", result.samples);
  for (const bulgekit::BakedTarget& target : result.targets) {
    std::cout << fmt::format("  {} joint '{}' code {}: up to {:.4f} at full amount\n",
                             target.primitive, target.joint, target.code, target.max_delta);
  }
  return kExitOk;
}

void setupBake(CLI::App& app) {
  auto options = std::make_shared<BakeCommandOptions>();
  CLI::App* command =
      app.add_subcommand("bake", "Bake the bulges into morph targets any glTF viewer plays");
  command->footer(
      "Each bulged mesh gets one morph target per bulged joint (position and normal\n"
      "deltas) and each animation a weights channel sampled from the joints' bends, at\n"
      "its keyframe times or at --fps. Open the result in Blender or three.js.\n\n"
      "Example:\n  bulge bake wire/arm.gltf -o arm_bulged.glb\n  bulge bake wire/hero.glb -o "
      "hero_bulged.glb --fps 30");
  command->add_option("SCENE", options->scene, "The .gltf or .glb scene")->required();
  command->add_option("-o,--output", options->output, "OUT.glb (or .gltf)")->required();
  command->add_option("--fps", options->fps,
                      "Sample the bends at this rate (default: at keyframes)");
  addProjectOptions(command, options->project);
  command->callback([options] { exitCode() = runBake(*options); });
}

BULGE_COMMAND(230, setupBake);

}  // namespace
}  // namespace bulge
