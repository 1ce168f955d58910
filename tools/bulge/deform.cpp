// bulge deform SCENE [--time T... | --frame N [--fps F]] [--animation A] [--space world|mesh]
// -o OUT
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
  std::vector<double> times;
  std::optional<int> frame;
  double fps = 24;
  std::string animation;
  std::string space = "world";
  bool space_given = false;
  ProjectOptions project;
};

std::string lowerExtension(const std::string& path) {
  std::string extension = std::filesystem::path(path).extension().string();
  for (char& c : extension) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return extension;
}

// OUT with its run of '#' replaced by `index`, zero-padded to the run's length.
std::string numberedOutput(const std::string& output, std::size_t index) {
  const std::size_t slash = output.find_last_of('/');
  const std::size_t first = output.find('#', slash == std::string::npos ? 0 : slash + 1);
  if (first == std::string::npos) return output;
  std::size_t last = first;
  while (last < output.size() && output[last] == '#') ++last;
  std::string number = std::to_string(index);
  if (number.size() < last - first) number.insert(0, last - first - number.size(), '0');
  return output.substr(0, first) + number + output.substr(last);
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
  if (options.space != "world" && options.space != "mesh") {
    printError("--space " + options.space + ": the space is world or mesh");
    return kExitUsage;
  }
  if (options.space_given && extension != ".obj") {
    printError("--space applies to .obj output; a .glb/.gltf is the whole scene, in world space");
    return kExitUsage;
  }
  const std::string base_name = std::filesystem::path(options.output).filename().string();
  if (options.times.size() > 1 && base_name.find('#') == std::string::npos) {
    printError("-o " + options.output +
               ": with several --time values the file name needs a run of '#' for the number");
    return kExitUsage;
  }
  int failure_exit = kExitFaulty;
  std::optional<bulgekit::SceneDocument> document = loadSceneFile(options.scene, failure_exit);
  if (!document) return failure_exit;
  std::optional<ProjectCatalogue> catalogue = loadCatalogueForScene(options.project, options.scene);
  if (!catalogue) return kExitUsage;
  std::optional<int> animation = chooseAnimation(*document, options.animation);
  if (!animation) return kExitUsage;
  std::vector<double> times = options.times;
  if (times.empty()) times.push_back(options.frame ? *options.frame / options.fps : 0.0);

  bulgekit::ThreadPool pool;
  ProgressBar progress("deform");
  progress.update(0);
  bulgekit::CharacterBind bind = bulgekit::bindCharacter(*document, catalogue->load.read.catalogue,
                                                         &pool, bulgekit::BindPurpose::kFrames);
  printDiagnostics(options.scene, bind.diagnostics);
  if (!bind.ok()) return kExitFaulty;
  for (std::size_t i = 0; i < times.size(); ++i) {
    const double time = times[i];
    progress.update(0.1 + 0.9 * static_cast<double>(i) / static_cast<double>(times.size()));
    bulgekit::CharacterPose pose =
        bulgekit::deformCharacter(bind.character, *animation, time, pool);
    const std::string output = numberedOutput(options.output, i);
    bulgekit::Status error;
    if (extension == ".obj") {
      if (options.space == "world") {
        const std::vector<bulgekit::DeformedPrimitive> world =
            bulgekit::deformedInWorldSpace(*document, pose.primitives, *animation, time);
        error = bulgekit::writeObj(*document, world, output);
      } else {
        error = bulgekit::writeObj(*document, pose.primitives, output);
      }
    } else {
      // The frozen scene replaces the meshes: each time starts from the scene as read.
      bulgekit::SceneDocument frozen = *document;
      error = bulgekit::replaceWithDeformedMeshes(frozen, pose.primitives, *animation, time);
      if (error.ok()) error = bulgekit::saveScene(frozen, output);
    }
    if (!error.ok()) {
      progress.finish();
      printError(error.message());
      return kExitUsage;
    }
    std::cout << fmt::format(
        "wrote {}: {} mesh{} at t = {:.3f} s{}, {} bulged joint{}, largest bend {:.1f} degrees\n",
        output, pose.primitives.size(), pose.primitives.size() == 1 ? "" : "es", time,
        extension == ".obj" ? (options.space == "world" ? " in world space" : " in mesh space")
                            : "",
        bind.character.bulgeCount(), bind.character.bulgeCount() == 1 ? "" : "s", pose.max_bend);
  }
  progress.finish();
  return kExitOk;
}

void setupDeform(CLI::App& app) {
  auto options = std::make_shared<DeformOptions>();
  CLI::App* command = app.add_subcommand(
      "deform", "Write the deformed mesh of a scene at one pose, or one file per --time");
  command->footer(
      "Skins every mesh at the pose and adds the bulges of its joints. OUT.obj keeps the\n"
      "input's vertex order and is in world space, as a viewer shows the scene (a skinned\n"
      "mesh node's own transform has no effect, as glTF says); --space mesh writes the\n"
      "mesh node's own coordinates instead. OUT.glb/.gltf is the scene with its meshes\n"
      "replaced by the deformed ones, as static meshes under their nodes. The animation\n"
      "is the first one unless named. Several --time values write one file each: the\n"
      "run of '#' in OUT's name becomes the value's index (0-based, zero-padded).\n\n"
      "Example:\n  bulge deform wire/arm.gltf --time 1.0 -o arm_bent.obj\n"
      "  bulge deform wire/hero.glb --animation walk --frame 12 --fps 30 -o hero12.glb\n"
      "  bulge deform wire/arm.gltf --time 0 --time 0.5 --time 1 -o frames/arm_##.obj");
  command->add_option("SCENE", options->scene, "The .gltf or .glb scene")->required();
  command->add_option("-o,--output", options->output, "OUT.obj, OUT.glb or OUT.gltf")->required();
  auto* time = command->add_option("--time", options->times,
                                   "Time in seconds (default 0); give it again for more files");
  time->allow_extra_args(false);
  auto* frame = command->add_option("--frame", options->frame, "Frame number, at --fps");
  time->excludes(frame);
  command->add_option("--fps", options->fps, "Frames per second for --frame (default 24)");
  command->add_option("--animation", options->animation,
                      "Animation name or index (default: the first)");
  command
      ->add_option("--space", options->space,
                   "Space of OUT.obj: world (default, what a viewer shows) or mesh (the skinned "
                   "mesh node's own)")
      ->each([options](const std::string&) { options->space_given = true; });
  addProjectOptions(command, options->project);
  command->callback([options] { exitCode() = runDeform(*options); });
}

BULGE_COMMAND(220, setupDeform);

}  // namespace
}  // namespace bulge
