// bulge show [FILE] CODE|NAME [--json]: one definition, in canonical form.
#include <iostream>
#include <memory>

#include "bulgekit/catalogue_json.h"
#include "command.h"
#include "project_options.h"

namespace bulge {
namespace {

struct ShowOptions {
  ProjectOptions project;
  std::string file;
  std::string key;
  bool json = false;
};

int runShow(const ShowOptions& options) {
  // One argument is the KEY, of the project's catalogue.
  const bool key_only = options.key.empty();
  const std::string key = key_only ? options.file : options.key;
  if (key.empty()) {
    printError("show: give the KEY (a code or a name) of the definition to show");
    return kExitUsage;
  }
  const std::optional<LoadedCatalogue> read =
      readCatalogueToRead(key_only ? std::string() : options.file, options.project);
  if (!read) return kExitUsage;
  const LoadedCatalogue& loaded = *read;
  const bulgekit::Definition* definition = bulgekit::findDefinition(loaded.read.catalogue, key);
  if (!definition) {
    printError("no bulge with the code or name '" + key + "' in " + loaded.display_name);
    return kExitFaulty;
  }
  if (options.json) {
    std::cout << bulgekit::definitionToJson(*definition) << '\n';
  } else {
    std::cout << bulgekit::writeDefinition(*definition);
  }
  // Shown, but the file is faulty all the same: the same answer as check and list.
  return exitCodeFor(loaded.read);
}

void setupShow(CLI::App& app) {
  auto options = std::make_shared<ShowOptions>();
  CLI::App* command = app.add_subcommand("show", "Print one bulge definition in canonical form");
  command->footer(
      "The definition is found by its code, or else by its name (the first of that name).\n"
      "Without FILE, the project's catalogue (--project, $BULGE_PROJECT, the nearest\n"
      "misc_data/ above).\n"
      "Exit 0: shown, and the file has no error; 1: not found, or a definition of the\n"
      "file was skipped; 2: usage or I/O error.\n\n"
      "Example:\n  bulge show 5\n  bulge show misc_data/bulge_types 5\n  bulge show "
      "misc_data/bulge_types Biceps "
      "--json");
  addCatalogueFileArgument(command, options->file);
  command->add_option("KEY", options->key, "The definition's code or name");
  command->add_flag("--json", options->json, "Print the definition as JSON");
  addProjectOptions(command, options->project);
  command->callback([options] { exitCode() = runShow(*options); });
}

BULGE_COMMAND(30, setupShow);

}  // namespace
}  // namespace bulge
