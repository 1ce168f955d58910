// bulge add NAME [--code N] [--like CODE]: a new definition in the project's catalogue.
#include <algorithm>
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "command.h"
#include "edit_support.h"

namespace bulge {
namespace {

struct AddOptions {
  ProjectOptions project;
  std::string name;
  std::string code;
  std::string like;
  bool yes = false;
};

int runAdd(const AddOptions& options) {
  std::optional<std::int64_t> code;
  if (!options.code.empty()) {
    code = parseInteger(options.code, "--code");
    if (!code) return kExitUsage;
  }
  std::optional<std::int32_t> like;
  if (!options.like.empty()) {
    const CodeArgument argument = parseCode(options.like, "--like");
    if (!argument.code) return argument.exit_code;
    like = argument.code;
  }
  const std::optional<EditTarget> target = lookUpEditTarget(options.project);
  if (!target) return kExitUsage;
  // Codes that scenes still reference are not handed out: a new bulge must
  // not silently take over the joints of one that was removed.
  const bulgekit::ReferenceScan scan = scanTargetReferences(*target);
  std::vector<std::int32_t> reserved;
  for (const bulgekit::SceneReference& reference : scan.references)
    reserved.push_back(reference.code);

  EditSpec spec;
  spec.change = "add";
  spec.apply = [&](bulgekit::Catalogue& catalogue) {
    return bulgekit::addDefinition(catalogue, options.name, code, like, reserved);
  };
  spec.done = [&](const bulgekit::EditReport& report, const bulgekit::EditResult&) {
    std::cout << fmt::format("added \"{}\" with code {} to {}\n", options.name, report.code,
                             target->file.path.string());
    const std::vector<bulgekit::SceneReference> users = bulgekit::referencesTo(scan, report.code);
    for (const bulgekit::SceneReference& reference : users) {
      printError(
          fmt::format("note: {} joint {} referenced the missing code {}; it now uses this bulge",
                      displayScene(*target, reference.scene), reference.joint, report.code));
    }
    return kExitOk;
  };
  return runCatalogueEdit(*target, spec, options.yes);
}

void setupAdd(CLI::App& app) {
  auto options = std::make_shared<AddOptions>();
  CLI::App* command =
      app.add_subcommand("add", "Add a bulge definition to the project's catalogue");
  command->footer(
      "The new bulge is a copy of the sections of --like CODE, or else one flat\n"
      "section at angle 0 with the keypoints 0 0 0 and 1 1 0. It takes the next free\n"
      "code (greater than every code in the catalogue and in the project's scenes)\n"
      "unless --code is given; a code already in use is refused.\n\n"
      "Examples:\n"
      "  bulge add \"Biceps left\"\n"
      "  bulge add \"Biceps big\" --like 2 --code 40 --project my_character");
  command->add_option("NAME", options->name, "The bulge's name (ASCII 32-126, no double quote)")
      ->required();
  command->add_option("--code", options->code, "Its code (default: the next free one)");
  command->add_option("--like", options->like, "Copy the sections of the bulge with this code");
  command->add_flag("--yes,-y", options->yes, "Do not ask for confirmation (for scripts)");
  addProjectOptions(command, options->project);
  command->callback([options] { exitCode() = runAdd(*options); });
}

BULGE_COMMAND(110, setupAdd);

}  // namespace
}  // namespace bulge
