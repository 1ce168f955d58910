// bulge copy CODE... --to PROJECT: copies chosen definitions into another project.
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "command.h"
#include "edit_support.h"

namespace bulge {
namespace {

namespace fs = std::filesystem;

struct CopyOptions {
  ProjectOptions project;
  std::vector<std::string> codes;
  std::string to;
  std::string scenes;
  bool dry_run = false;
  bool json = false;
  bool yes = false;
};

int runCopy(const CopyOptions& options) {
  std::vector<std::int32_t> codes;
  for (const std::string& text : options.codes) {
    const CodeArgument argument = parseCode(text, "CODE");
    if (!argument.code) return argument.exit_code;
    codes.push_back(*argument.code);
  }
  const std::optional<EditTarget> source = lookUpEditTarget(options.project);
  if (!source) return kExitUsage;
  const bulgekit::LoadResult load = bulgekit::loadCatalogue(source->file);
  if (!load.ok()) {
    printError(bulgekit::firstErrorMessage(load.diagnostics));
    return kExitUsage;
  }
  reportLoad(source->file, load);

  // --to names a project folder, or a catalogue file directly.
  ProjectOptions to;
  std::error_code ec;
  if (fs::is_directory(options.to, ec)) {
    to.project = options.to;
  } else {
    to.catalogue = options.to;
  }
  const std::optional<EditTarget> target = lookUpEditTarget(to);
  if (!target) return kExitUsage;
  if (fs::equivalent(target->file.path, source->file.path, ec)) {
    printError("copy: --to names the catalogue the bulges come from");
    return kExitUsage;
  }
  MergeSpec spec;
  spec.source_name = source->file.path.string();
  spec.incoming = load.read.catalogue;
  spec.codes = codes;
  if (!options.scenes.empty()) spec.scenes_from = options.scenes;
  spec.dry_run = options.dry_run;
  spec.json = options.json;
  return runMerge(*target, spec);
}

void setupCopy(CLI::App& app) {
  auto options = std::make_shared<CopyOptions>();
  CLI::App* command =
      app.add_subcommand("copy", "Copy chosen bulge definitions into another project");
  command->footer(
      "The bulges with the given codes are merged into PROJECT's catalogue by the rules\n"
      "of `bulge merge`: the same name and shape is kept once, a code taken there gets\n"
      "a new one, and the remap table is printed. --scenes DIR copies scenes along\n"
      "into PROJECT's wire/, remapped.\n\n"
      "Examples:\n"
      "  bulge copy 2 5 --to ../other_character\n"
      "  bulge copy 2 --to ../other_character --scenes wire --dry-run");
  command->add_option("CODE", options->codes, "The codes of the bulges to copy")->required();
  command->add_option("--to", options->to, "The project folder (or bulge_types file) to copy into")
      ->required();
  command->add_option("--scenes", options->scenes,
                      "Copy the scenes of this folder into PROJECT's wire/, remapped");
  command->add_flag("--dry-run,-n", options->dry_run, "Show what would happen; write nothing");
  command->add_flag("--json", options->json, "Print the result as JSON");
  command->add_flag("--yes,-y", options->yes,
                    "Accepted for scripts; a copy only adds, so it asks nothing");
  addProjectOptions(command, options->project);
  command->callback([options] { exitCode() = runCopy(*options); });
}

BULGE_COMMAND(131, setupCopy);

}  // namespace
}  // namespace bulge
