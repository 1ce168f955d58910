// bulge deform SCENE [--time T | --frame N [--fps F]] [--animation A] -o OUT
#include <fmt/format.h>

#include <filesystem>
#include <iostream>
#include <memory>

#include "bulgekit/character.h"
#include "command.h"
#include "progress.h"
#include "scene_options.h"

namespace bulge {
namespace {

struct DeformOptions {
  std::string scene;
  std::string output;
  std::optional<double> time;
  std::optional<int> frame;
  double fps = 24;
  std::string animation;
  ProjectOptions project;
};

std::string lowerExtension(const std::string& path) {
  std::string extension = std::filesystem::path(path).extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return extension;
}

int runDeform(const DeformOptions& options) {
  const std::string extension = lowerExtension(options.output);
  if (extension != ".obj" && extension != ".glb" && extension != ".gltf") {
    printError("-o " + options.output + ": the output must end in .obj, .glb or .gltf");
    return kExitUsage;
  }
  if (options.fps <= 0) {
    printError("--fps must be greater than 0");
    return kExitUsage;
  }
  int failure_exit = kExitFaulty;
  std::optional<bulgekit::SceneDocument> document = loadSceneFile(options.scene, failure_exit);
  if (!document) return failure_exit;
  std::optional<ProjectCatalogue> catalogue = loadCatalogueForScene(options.project, options.scene);
  if (!catalogue) return kExitUsage;
  std::optional<int> animation = chooseAnimation(*document, options.animation);
  if (!animation) return kExitUsage;
  const double time = options.time    ? *options.time
                      : options.frame ? *options.frame / options.fps
                                      : 0.0;

  bulgekit::ThreadPool pool;
  ProgressBar progress("deform");
  progress.update(0);
  bulgekit::CharacterBind bind = bulgekit::bindCharacter(*document, catalogue->load.read.catalogue,
                                                         &pool, bulgekit::BindPurpose::kFrames);
  printDiagnostics(options.scene, bind.diagnostics);
  if (!bind.ok()) return kExitFaulty;
  progress.update(0.5);
  bulgekit::CharacterPose pose = bulgekit::deformCharacter(bind.character, *animation, time, pool);
  progress.finish();

  std::optional<bulgekit::Diagnostic> error;
  if (extension == ".obj") {
    error = bulgekit::writeObj(*document, pose.primitives, options.output);
  } else {
    error = bulgekit::replaceWithDeformedMeshes(*document, pose.primitives, *animation, time);
    if (!error) error = bulgekit::saveScene(*document, options.output);
  }
  if (error) {
    printError(error->message);
    return kExitUsage;
  }
  std::cout << fmt::format(
      "wrote {}: {} mesh{} at t = {:.3f} s, {} bulged joint{}, largest bend {:.1f} degrees\n",
      options.output, pose.primitives.size(), pose.primitives.size() == 1 ? "" : "es", time,
      bind.character.bulgeCount(), bind.character.bulgeCount() == 1 ? "" : "s", pose.max_bend);
  return kExitOk;
}

void setupDeform(CLI::App& app) {
  auto options = std::make_shared<DeformOptions>();
  CLI::App* command =
      app.add_subcommand("deform", "Write the deformed mesh of a scene at one pose");
  command->footer(
      "Skins every mesh at the pose and adds the bulges of its joints. OUT.obj keeps the\n"
      "input's vertex order; OUT.glb/.gltf is the scene with its meshes replaced by the\n"
      "deformed ones, as static meshes. The animation is the first one unless named.\n\n"
      "Example:\n  bulge deform wire/arm.gltf --time 1.0 -o arm_bent.obj\n"
      "  bulge deform wire/hero.glb --animation walk --frame 12 --fps 30 -o hero12.glb");
  command->add_option("SCENE", options->scene, "The .gltf or .glb scene")->required();
  command->add_option("-o,--output", options->output, "OUT.obj, OUT.glb or OUT.gltf")->required();
  auto* time = command->add_option("--time", options->time, "Time in seconds (default 0)");
  auto* frame = command->add_option("--frame", options->frame, "Frame number, at --fps");
  time->excludes(frame);
  command->add_option("--fps", options->fps, "Frames per second for --frame (default 24)");
  command->add_option("--animation", options->animation,
                      "Animation name or index (default: the first)");
  addProjectOptions(command, options->project);
  command->callback([options] { exitCode() = runDeform(*options); });
}

BULGE_COMMAND(220, setupDeform);

}  // namespace
}  // namespace bulge
