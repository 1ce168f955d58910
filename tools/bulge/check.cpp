// bulge check [FILE] [--json]: reads a catalogue and reports every problem.
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>

#include "bulgekit/catalogue_json.h"
#include "command.h"
#include "project_options.h"

namespace bulge {
namespace {

struct CheckOptions {
  ProjectOptions project;
  std::string file;
  bool json = false;
};

int runCheck(const CheckOptions& options) {
  const std::optional<LoadedCatalogue> read = readCatalogueToRead(options.file, options.project);
  if (!read) return kExitUsage;
  const LoadedCatalogue& loaded = *read;
  if (options.json) {
    nlohmann::ordered_json summary = {
        {"file", loaded.display_name},
        {"definitions", loaded.read.catalogue.definitions.size()},
        {"skipped", loaded.read.catalogue.skipped.size()},
        {"diagnostics",
         nlohmann::ordered_json::parse(bulgekit::diagnosticsToJson(loaded.read.diagnostics))}};
    // A path is whatever bytes the user typed; replace what is not UTF-8 rather than throw.
    std::cout << summary.dump(-1, ' ', false, nlohmann::ordered_json::error_handler_t::replace)
              << '\n';
  }
  return exitCodeFor(loaded.read);
}

void setupCheck(CLI::App& app) {
  auto options = std::make_shared<CheckOptions>();
  CLI::App* command =
      app.add_subcommand("check", "Check a bulge_types file and report every problem");
  command->footer(
      "Each problem is printed on stderr as FILE:LINE:COL: error: MESSAGE.\n"
      "Exit 0: all definitions valid; 1: a definition was skipped or an error found;\n"
      "2: usage or I/O error.\n"
      "Without FILE, the project's catalogue (--project, $BULGE_PROJECT, the nearest\n"
      "misc_data/ above).\n\n"
      "Example:\n  bulge check misc_data/bulge_types\n  cat bulge_types | bulge check - --json");
  addCatalogueFileArgument(command, options->file);
  command->add_flag("--json", options->json,
                    "Also print {\"file\",\"definitions\",\"skipped\",\"diagnostics\"} as JSON on "
                    "stdout");
  addProjectOptions(command, options->project);
  command->callback([options] { exitCode() = runCheck(*options); });
}

BULGE_COMMAND(10, setupCheck);

}  // namespace
}  // namespace bulge
