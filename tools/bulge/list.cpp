// bulge list [FILE] [--json]: the Bulge Definitions Lister.
#include <fmt/format.h>

#include <iostream>
#include <memory>

#include "bulgekit/catalogue_json.h"
#include "command.h"
#include "project_options.h"

namespace bulge {
namespace {

struct ListOptions {
  ProjectOptions project;
  std::string file;
  bool json = false;
};

void printTable(const bulgekit::Catalogue& catalogue) {
  std::size_t name_width = 4;
  for (const auto& d : catalogue.definitions) name_width = std::max(name_width, d.name.size());
  std::cout << fmt::format("{:>10}  {:<{}}  {:>8}  {:<20}  {}\n", "CODE", "NAME", name_width,
                           "SECTIONS", "ANGLES", "KEYPOINTS");
  for (const auto& d : catalogue.definitions) {
    std::string angles;
    std::string keypoints;
    for (const auto& s : d.sections) {
      // Appended piecewise: GCC 12 warns falsely (-Wrestrict) on `"" + std::string`.
      if (!angles.empty()) angles += ' ';
      angles += std::to_string(s.angle);
      if (!keypoints.empty()) keypoints += ' ';
      keypoints += std::to_string(s.keypoints.size());
    }
    std::cout << fmt::format("{:>10}  {:<{}}  {:>8}  {:<20}  {}\n", d.code, d.name, name_width,
                             d.sections.size(), angles, keypoints);
  }
  std::cout << fmt::format("{} definition{}", catalogue.definitions.size(),
                           catalogue.definitions.size() == 1 ? "" : "s");
  if (!catalogue.skipped.empty()) {
    std::cout << fmt::format("; {} skipped (see the errors above)", catalogue.skipped.size());
  }
  std::cout << '\n';
}

int runList(const ListOptions& options) {
  const std::optional<LoadedCatalogue> read = readCatalogueToRead(options.file, options.project);
  if (!read) return kExitUsage;
  const LoadedCatalogue& loaded = *read;
  if (options.json) {
    std::cout << bulgekit::listingToJson(loaded.read.catalogue, loaded.read.diagnostics) << '\n';
  } else {
    printTable(loaded.read.catalogue);
  }
  return exitCodeFor(loaded.read);
}

void setupList(CLI::App& app) {
  auto options = std::make_shared<ListOptions>();
  CLI::App* command =
      app.add_subcommand("list", "List the bulge definitions of a bulge_types file");
  command->footer(
      "For each definition: its code, name, number of sections, their angles and the\n"
      "keypoints in each. Definitions that could not be read are reported on stderr.\n"
      "Without FILE, the project's catalogue (--project, $BULGE_PROJECT, the nearest\n"
      "misc_data/ above).\n\n"
      "Example:\n  bulge list misc_data/bulge_types\n  bulge list misc_data/bulge_types --json");
  addCatalogueFileArgument(command, options->file);
  command->add_flag("--json", options->json, "Print {\"bulges\":[...],\"diagnostics\":[...]}");
  addProjectOptions(command, options->project);
  command->callback([options] { exitCode() = runList(*options); });
}

BULGE_COMMAND(20, setupList);

}  // namespace
}  // namespace bulge
