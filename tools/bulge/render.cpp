// bulge render SCENE [--time T] [--view V] [--size N] [--compare] -o OUT.png: a shaded picture.
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <string_view>

#include "bulgekit/file_io.h"
#include "bulgekit/format.h"
#include "bulgekit/plot.h"
#include "bulgekit/scene.h"
#include "bulgekit/scene_render.h"
#include "command.h"
#include "project_options.h"
#include "scene_options.h"

namespace bulge {
namespace {

struct RenderCommandOptions {
  std::string scene;
  ProjectOptions project;
  std::string output;
  double time = 0;
  std::string animation;  // name or index; empty: the first
  std::string view = "front";
  int size = 1024;
  int samples = 8;
  bool compare = false;
  std::string title;
};

// The catalogue the scene's codes refer to: --catalogue, --project, the
// scene's project, $BULGE_PROJECT or the folder walk; with none of them set
// and no project found, the built-in default catalogue, so that a scene
// outside any project still renders.
std::optional<bulgekit::Catalogue> catalogueFor(const RenderCommandOptions& options) {
  bulgekit::ProjectQuery query;
  if (!options.project.project.empty()) query.project_dir = options.project.project;
  query.scene = options.scene;
  std::optional<std::filesystem::path> override_path;
  if (!options.project.catalogue.empty()) override_path = options.project.catalogue;
  const bulgekit::CatalogueLookup lookup = bulgekit::resolveCatalogue(override_path, query);
  if (!lookup.ok() && options.project.project.empty() && options.project.catalogue.empty()) {
    printError("no project found; using the built-in catalogue");
    return bulgekit::readCatalogue(bulgekit::defaultCatalogueText()).catalogue;
  }
  std::optional<ProjectCatalogue> loaded = loadCatalogueForScene(options.project, options.scene);
  if (!loaded) return std::nullopt;
  return std::move(loaded->load.read.catalogue);
}

int runRender(const RenderCommandOptions& options) {
  const std::optional<bulgekit::View> view = bulgekit::parseView(options.view);
  if (!view) {
    printError("unknown view '" + options.view + "': use front, side, top or 3q");
    return kExitUsage;
  }
  if (bulgekit::plotFormatForPath(options.output) != bulgekit::PlotFormat::kPng) {
    printError("the output '" + options.output + "' must end in .png");
    return kExitUsage;
  }
  if (!std::isfinite(options.time)) {
    printError("--time must be a finite number of seconds");
    return kExitUsage;
  }
  int failure_exit = kExitFaulty;
  const std::optional<bulgekit::SceneDocument> loaded = loadSceneFile(options.scene, failure_exit);
  if (!loaded) return failure_exit;
  const bulgekit::SceneDocument& document = *loaded;

  bulgekit::SceneRenderOptions render;
  const std::optional<int> animation = chooseAnimation(document, options.animation);
  if (!animation) return kExitFaulty;
  render.animation = *animation;
  render.time = options.time;
  render.view = *view;
  render.size = options.size;
  render.samples = options.samples;
  render.compare = options.compare;
  render.title = options.title;

  // A scene with no mesh is refused before any catalogue is looked for.
  if (bulgekit::skinnedPrimitives(document).empty()) {
    printError(options.scene + ": the scene has no skinned triangle mesh to render");
    return kExitFaulty;
  }
  const std::optional<bulgekit::Catalogue> catalogue = catalogueFor(options);
  if (!catalogue) return kExitUsage;

  const bulgekit::SceneRenderResult result = bulgekit::renderScene(document, *catalogue, render);
  printDiagnostics(options.scene, result.diagnostics);
  if (!result.ok()) return kExitFaulty;
  const bulgekit::Status written = bulgekit::writeFileAtomically(
      options.output,
      std::string_view(reinterpret_cast<const char*>(result.png.data()), result.png.size()));
  if (!written.ok()) {
    printError(written.message());
    return kExitUsage;
  }
  std::cout << "wrote " << options.output << " (" << result.vertices << " vertices";
  if (result.max_displacement > 0) {
    std::cout << ", bulges move a vertex up to " << result.max_displacement * 1000 << " mm";
  }
  std::cout << ")\n";
  return kExitOk;
}

void setupRender(CLI::App& app) {
  auto options = std::make_shared<RenderCommandOptions>();
  CLI::App* command =
      app.add_subcommand("render", "Render a scene's deformed character to PNG (no GPU needed)");
  command->footer(
      "A software rasterizer draws the skinned, bulged mesh at --time with soft light and\n"
      "antialiasing, fitted to the frame (orthographic camera). --compare draws three\n"
      "panels with one camera: the rest pose, skinning only, and skinning with bulges,\n"
      "the bulged areas tinted by how far they moved, with a legend in mm.\n"
      "The bulge codes are read from the scene's project catalogue (or --catalogue).\n\n"
      "Example:\n"
      "  bulge render wire/arm.gltf --time 1 --view 3q --compare -o arm_compare.png\n"
      "  bulge render wire/hero.glb --animation walk --time 0.5 --size 2048 -o hero.png");
  command->add_option("SCENE", options->scene, "The .gltf or .glb scene")->required();
  command->add_option("-o,--output", options->output, "OUT.png")->required();
  command->add_option("--time", options->time, "Seconds into the animation (default 0)");
  command->add_option("--animation", options->animation,
                      "Animation name or index (default: the first, if any)");
  command->add_option("--view", options->view, "front, side, top or 3q (default front)");
  command->add_option("--size", options->size, "Picture (or panel) size in pixels (default 1024)")
      ->check(CLI::Range(16, bulgekit::kMaxRenderSize));
  command->add_option("--samples", options->samples, "Antialiasing samples per pixel: 1, 4, 8, 16")
      ->check(CLI::IsMember({1, 4, 8, 16}));
  command->add_flag("--compare", options->compare,
                    "Rest pose | skinning only | skinning with bulges, side by side");
  command->add_option("--title", options->title, "Heading (default: the scene's file name)");
  addProjectOptions(command, options->project);
  command->callback([options] { exitCode() = runRender(*options); });
}

BULGE_COMMAND(170, setupRender);

}  // namespace
}  // namespace bulge
