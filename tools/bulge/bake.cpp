// bulge bake SCENE -o OUT.glb [--tolerance T | --fps F] [--quantize]: bulges as morph
// targets for any viewer.
#include <fmt/format.h>

#include <cmath>
#include <iostream>
#include <memory>
#include <string>

#include "bulgekit/character.h"
#include "bulgekit/rebake.h"
#include "command.h"
#include "progress.h"
#include "scene_options.h"

namespace bulge {
namespace {

struct BakeCommandOptions {
  std::string scene;
  std::string output;
  double fps = 0;
  double tolerance = 0.001;
  bool quantize = false;
  ProjectOptions project;
};

int runBake(const BakeCommandOptions& options) {
  if (!(options.fps >= 0) || !std::isfinite(options.fps)) {
    printError("--fps must not be negative");
    return kExitUsage;
  }
  if (!(options.tolerance > 0) || !std::isfinite(options.tolerance)) {
    printError("--tolerance must be greater than 0 (a fraction of each bulge's factor)");
    return kExitUsage;
  }
  int failure_exit = kExitFaulty;
  bulgekit::SceneContent content;
  std::optional<bulgekit::SceneDocument> document =
      loadSceneFile(options.scene, failure_exit, false, &content);
  if (!document) return failure_exit;
  std::optional<ProjectCatalogue> catalogue = loadCatalogueForScene(options.project, options.scene);
  if (!catalogue) return kExitUsage;
  ProgressBar progress("bake");
  bulgekit::BakeOptions bake_options;
  bake_options.fps = options.fps;
  bake_options.tolerance = options.tolerance;
  bake_options.quantize = options.quantize;
  bake_options.progress = [&progress](double fraction) { progress.update(fraction); };
  bulgekit::BakeResult result =
      bulgekit::bakeCharacter(*document, catalogue->load.read.catalogue, bake_options);
  progress.finish();
  printDiagnostics(options.scene, result.diagnostics);
  if (!result.ok()) return kExitFaulty;
  const bulgekit::BakeProvenance provenance =
      bulgekit::makeProvenance(*document, content, catalogue->load.read.catalogue, bake_options);
  if (bulgekit::Status error = bulgekit::stampProvenance(*document, provenance); !error.ok()) {
    printDiagnostics(options.scene, error.diagnostics);
    return kExitFaulty;
  }
  if (bulgekit::Status error = bulgekit::saveScene(*document, options.output); !error.ok()) {
    printError(error.message());
    return kExitUsage;
  }
  std::cout << fmt::format(
      "wrote {}: {} morph target{}, {} animation{} with bulge weights ({} keys)\n", options.output,
      result.targets.size(), result.targets.size() == 1 ? "" : "s", result.animations,
      result.animations == 1 ? "" : "s", result.samples);
  for (const bulgekit::BakedTarget& target : result.targets) {
    const bulgekit::MorphTargetEncoding& e = target.encoding;
    const char* index_type = e.index_component_type == 5121   ? "8"
                             : e.index_component_type == 5123 ? "16"
                                                              : "32";
    std::string encoding = e.quantized ? "int16" : "float";
    if (e.sparse_positions || e.sparse_normals) {
      encoding += fmt::format(
          ", sparse {}{} ({}-bit indices)", e.sparse_positions ? "positions" : "",
          e.sparse_normals ? (e.sparse_positions ? " and normals" : "normals") : "", index_type);
    } else {
      encoding += ", dense";
    }
    std::cout << fmt::format(
        "  {} joint '{}' code {}: up to {:.4f} at full amount, moves {} of {} vertices; {}\n",
        target.primitive, target.joint, target.code, target.max_delta, target.moved_vertices,
        target.vertex_count, encoding);
  }
  for (const bulgekit::BakedChannel& channel : result.channels) {
    std::cout << fmt::format(
        "  animation '{}' node '{}': {} key{}, largest error {:.3g} % of the factor (t = {:.4f} "
        "s)\n",
        channel.animation, channel.node, channel.keys, channel.keys == 1 ? "" : "s",
        channel.max_error * 100, channel.max_error_time);
  }
  return kExitOk;
}

void setupBake(CLI::App& app) {
  auto options = std::make_shared<BakeCommandOptions>();
  CLI::App* command =
      app.add_subcommand("bake", "Bake the bulges into morph targets any glTF viewer plays");
  command->footer(
      "Each bulged mesh gets one morph target per bulged joint (position and normal\n"
      "deltas, written sparse when most vertices do not move) and each animation a\n"
      "weights channel. Its keys sit where the interpolated weight would otherwise stray\n"
      "from the deformer's amount by more than --tolerance (a fraction of each bulge's\n"
      "factor): at the animation's keyframes where needed, where a bend crosses\n"
      "bulge_angle or leaves 0, and more where the amount curves; or every 1/F s with\n"
      "--fps F. Positions are in each mesh's own space, as glTF morph targets are.\n"
      "Open the result in Blender or three.js (docs/baking.md).\n\n"
      "Example:\n  bulge bake wire/arm.gltf -o arm_bulged.glb\n  bulge bake wire/hero.glb -o "
      "hero_bulged.glb --tolerance 0.0005 --quantize");
  command->add_option("SCENE", options->scene, "The .gltf or .glb scene")->required();
  command->add_option("-o,--output", options->output, "OUT.glb (or .gltf)")->required();
  auto* fps = command->add_option("--fps", options->fps,
                                  "A key every 1/F s instead of keys placed within the tolerance");
  command
      ->add_option("--tolerance", options->tolerance,
                   "Largest weight error, as a fraction of each bulge's factor (default 0.001)")
      ->excludes(fps);
  command->add_flag("--quantize", options->quantize,
                    "Write the targets as normalized int16 (KHR_mesh_quantization; three.js and "
                    "Blender read it)");
  addProjectOptions(command, options->project);
  command->callback([options] { exitCode() = runBake(*options); });
}

BULGE_COMMAND(230, setupBake);

}  // namespace
}  // namespace bulge
