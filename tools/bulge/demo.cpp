// bulge demo [DIR]: the main job on the built-in arm.
#include <fmt/format.h>

#include <iostream>
#include <memory>

#include "bulgekit/demo.h"
#include "command.h"

namespace bulge {
namespace {

int runDemoCommand(const std::string& dir) {
  bulgekit::DemoResult result = bulgekit::runDemo(dir);
  printDiagnostics("demo", result.diagnostics);
  if (!result.ok()) return kExitFaulty;
  std::cout << fmt::format("project   {}\n", result.project.string());
  for (const auto& path : result.written) std::cout << fmt::format("wrote     {}\n", path.string());
  std::cout << fmt::format(
      "The upper arm's \"Biceps\" bulge (code {}) swells as the elbow bends: at full bend\n"
      "({:.0f} degrees) it moves the skin up to {:.1f} mm ({:.4f} scene units).\n"
      "Open {} in Blender or three.js and play \"elbow_bend\".\n",
      bulgekit::kDemoBicepsCode, result.full_bend_degrees, result.max_displacement * 1000.0,
      result.max_displacement, result.baked.string());
  return kExitOk;
}

void setupDemo(CLI::App& app) {
  auto dir = std::make_shared<std::string>("bulge-demo");
  CLI::App* command = app.add_subcommand("demo", "Run the main job on the built-in arm");
  command->footer(
      "Creates a project (default ./bulge-demo) with the default catalogue and a skinned\n"
      "arm whose upper-arm joint has the Biceps bulge, then bakes it so any glTF viewer\n"
      "plays the bulge with the elbow-bend animation.\n\n"
      "Example:\n  bulge demo\n  bulge demo /tmp/arm-demo");
  command->add_option("DIR", *dir, "Where to make the demo project (default: bulge-demo)");
  command->callback([dir] { exitCode() = runDemoCommand(*dir); });
}

BULGE_COMMAND(900, setupDemo);

}  // namespace
}  // namespace bulge
