// bulge merge (PROJECT_DIR | FILE) [--dry-run] [--scenes DIR]: brings in another catalogue.
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "bulgekit/file_io.h"
#include "bulgekit/format.h"
#include "command.h"
#include "edit_support.h"

namespace bulge {
namespace {

namespace fs = std::filesystem;

struct MergeOptions {
  ProjectOptions project;
  std::string source;
  std::string scenes;
  bool dry_run = false;
  bool json = false;
  bool yes = false;
};

// A project folder means its misc_data/bulge_types; a misc_data/ folder its
// bulge_types; anything else is the file itself.
fs::path sourceFile(const fs::path& source) {
  std::error_code ec;
  if (!fs::is_directory(source, ec)) return source;
  const fs::path in_project = source / bulgekit::kMiscDataFolder / bulgekit::kCatalogueFileName;
  if (fs::exists(in_project, ec)) return in_project;
  return source / bulgekit::kCatalogueFileName;
}

int runMerge(const MergeOptions& options) {
  const fs::path file = sourceFile(options.source);
  // Read, not loaded: the other project is not ours, so its errlog and
  // folder are left alone.
  bulgekit::FileRead read = bulgekit::readFile(file.string());
  if (!read.ok()) {
    printError(bulgekit::firstError(read.diagnostics)->message);
    return kExitUsage;
  }
  bulgekit::ReadResult incoming =
      bulgekit::readCatalogue(std::make_shared<const std::string>(std::move(read.contents)));
  printDiagnostics(file.string(), incoming.diagnostics);
  if (!incoming.catalogue.skipped.empty()) {
    printError(fmt::format(
        "warning: {} definition{} of {} could not be read and {} not merged (see the errors above)",
        incoming.catalogue.skipped.size(), incoming.catalogue.skipped.size() == 1 ? "" : "s",
        file.string(), incoming.catalogue.skipped.size() == 1 ? "is" : "are"));
  }
  const std::optional<EditTarget> target = lookUpEditTarget(options.project);
  if (!target) return kExitUsage;
  MergeSpec spec;
  spec.source_name = file.string();
  spec.incoming = std::move(incoming.catalogue);
  if (!options.scenes.empty()) spec.scenes_from = options.scenes;
  spec.dry_run = options.dry_run;
  spec.json = options.json;
  return bulge::runMerge(*target, spec);
}

void setupMerge(CLI::App& app) {
  auto options = std::make_shared<MergeOptions>();
  CLI::App* command =
      app.add_subcommand("merge", "Bring the definitions of another catalogue into this one");
  command->footer(
      "A definition with the same name and shape as one here is kept once. One whose\n"
      "code is taken here gets a new code (greater than every code of both\n"
      "catalogues); the remap table (incoming code -> code here) is printed.\n"
      "--scenes DIR copies the scenes of DIR into this project's wire/, with the remap\n"
      "applied to their joints; an existing scene is never overwritten.\n\n"
      "Examples:\n"
      "  bulge merge ../other_character --dry-run\n"
      "  bulge merge ../other_character --scenes ../other_character/wire\n"
      "  bulge merge shared/bulge_types --json");
  command->add_option("SOURCE", options->source, "A project folder, or a bulge_types file")
      ->required();
  command->add_option("--scenes", options->scenes,
                      "Copy the scenes of this folder into wire/, remapped");
  command->add_flag("--dry-run,-n", options->dry_run, "Show what would happen; write nothing");
  command->add_flag("--json", options->json, "Print the result as JSON");
  command->add_flag("--yes,-y", options->yes,
                    "Accepted for scripts; a merge only adds, so it asks nothing");
  addProjectOptions(command, options->project);
  command->callback([options] { exitCode() = runMerge(*options); });
}

BULGE_COMMAND(130, setupMerge);

}  // namespace
}  // namespace bulge
