// bulge plot (FILE | --project DIR) CODE|NAME -o OUT.(png|svg): a picture of one bulge shape.
#include <iostream>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "bulgekit/file_io.h"
#include "bulgekit/plot.h"
#include "command.h"
#include "project_options.h"

namespace bulge {
namespace {

struct PlotCommandOptions {
  std::vector<std::string> args;  // [FILE] KEY
  ProjectOptions project;
  std::string output;
  int width = 1200;
  int height = 800;
};

int runPlot(const PlotCommandOptions& options) {
  if (options.args.empty() || options.args.size() > 2) {
    printError("plot takes [FILE] CODE|NAME; see bulge plot --help");
    return kExitUsage;
  }
  if (options.args.size() == 2 &&
      (!options.project.project.empty() || !options.project.catalogue.empty())) {
    printError("give either FILE or --project/--catalogue, not both");
    return kExitUsage;
  }
  const std::optional<bulgekit::PlotFormat> format = bulgekit::plotFormatForPath(options.output);
  if (!format) {
    printError("the output '" + options.output + "' must end in .png or .svg");
    return kExitUsage;
  }

  // The catalogue: a file named on the command line, else the project's.
  bulgekit::Catalogue catalogue;
  std::string source;
  if (options.args.size() == 2) {
    LoadedCatalogue loaded = loadCatalogueFile(options.args[0]);
    if (!loaded.ok) return kExitUsage;
    printDiagnostics(loaded.display_name, loaded.read.diagnostics);
    catalogue = std::move(loaded.read.catalogue);
    source = loaded.display_name;
  } else {
    std::optional<ProjectCatalogue> loaded = loadProjectCatalogue(options.project);
    if (!loaded) return kExitUsage;
    catalogue = std::move(loaded->load.read.catalogue);
    source = loaded->lookup.file->path.string();
  }

  const std::string& key = options.args.back();
  const bulgekit::Definition* definition = bulgekit::findDefinition(catalogue, key);
  if (!definition) {
    printError("no bulge with the code or name '" + key + "' in " + source);
    return kExitFaulty;
  }
  bulgekit::PlotOptions plot_options;
  plot_options.width = options.width;
  plot_options.height = options.height;
  plot_options.format = *format;
  const bulgekit::PlotResult plot = bulgekit::plotDefinition(*definition, plot_options);
  if (!plot.ok()) {
    printError(bulgekit::firstError(plot.diagnostics)->message);
    return kExitFaulty;
  }
  const bulgekit::Status written = bulgekit::writeFileAtomically(
      options.output,
      std::string_view(reinterpret_cast<const char*>(plot.bytes.data()), plot.bytes.size()));
  if (!written.ok()) {
    printError(written.message());
    return kExitUsage;
  }
  std::cout << "wrote " << options.output << " (" << plot_options.width << "x"
            << plot_options.height << ", \"" << definition->name << "\" code " << definition->code
            << ")\n";
  return kExitOk;
}

void setupPlot(CLI::App& app) {
  auto options = std::make_shared<PlotCommandOptions>();
  CLI::App* command =
      app.add_subcommand("plot", "Draw a bulge definition's sections and cross-section (PNG/SVG)");
  command->footer(
      "One panel per section (p along the bone across, the outward offset up): each\n"
      "keypoint's circle icon on the bone, its X icon at (x, y), an arrow for the\n"
      "cluster's motion, and the deformer's interpolated profile through the X icons.\n"
      "A last panel shows a unit ring around the bone at p = 0.25, 0.5 and 0.75,\n"
      "bulged by the whole definition. The format follows OUT's extension.\n\n"
      "Example:\n"
      "  bulge plot misc_data/bulge_types Biceps -o biceps.png\n"
      "  bulge plot --project ~/arm 5 -o generic.svg --width 1600 --height 1000");
  command
      ->add_option("ARGS", options->args,
                   "[FILE] CODE|NAME: the bulge_types file (default: "
                   "the project's), then the definition's code or name")
      ->required()
      ->expected(1, 2);
  addProjectOptions(command, options->project);
  command->add_option("-o,--output", options->output, "OUT.png or OUT.svg")->required();
  command->add_option("--width", options->width, "Picture width in pixels (default 1200)")
      ->check(CLI::Range(bulgekit::kMinPlotSize, bulgekit::kMaxPlotSize));
  command->add_option("--height", options->height, "Picture height in pixels (default 800)")
      ->check(CLI::Range(bulgekit::kMinPlotSize, bulgekit::kMaxPlotSize));
  command->callback([options] { exitCode() = runPlot(*options); });
}

BULGE_COMMAND(160, setupPlot);

}  // namespace
}  // namespace bulge
