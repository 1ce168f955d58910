// bulge rename CODE NAME: gives a definition a new name.
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "command.h"
#include "edit_support.h"

namespace bulge {
namespace {

struct RenameOptions {
  ProjectOptions project;
  std::string code;
  std::string name;
  bool yes = false;
};

int runRename(const RenameOptions& options) {
  std::string old_name;
  return runDefinitionEdit(
      options.code, options.project, options.yes,
      [&](std::int32_t code, const EditTarget& target, EditSpec& spec) {
        spec.change = fmt::format("renaming bulge {} to \"{}\"", code, options.name);
        spec.apply = [&old_name, &options, code](bulgekit::Catalogue& catalogue) {
          old_name = definitionName(catalogue, code);
          return bulgekit::renameDefinition(catalogue, code, options.name);
        };
        spec.done = [&old_name, &options, code, &target](const bulgekit::EditReport&,
                                                         const bulgekit::EditResult& result) {
          if (result.status == bulgekit::EditStatus::kUnchanged) {
            std::cout << fmt::format("bulge {} is already named \"{}\"; nothing changed\n", code,
                                     options.name);
          } else {
            std::cout << fmt::format("renamed bulge {} from \"{}\" to \"{}\" in {}\n", code,
                                     old_name, options.name, target.file.path.string());
          }
          return kExitOk;
        };
      });
}

void setupRename(CLI::App& app) {
  auto options = std::make_shared<RenameOptions>();
  CLI::App* command = app.add_subcommand("rename", "Give a bulge definition a new name");
  command->footer(
      "Joints store only the code, so a rename changes no scene's shape; it is still\n"
      "confirmed when scenes reference the bulge, as every change to a referenced\n"
      "bulge is (see docs/editing.md).\n\n"
      "Example:\n  bulge rename 5 \"Generic soft\" --yes");
  command->add_option("CODE", options->code, "The bulge's code")->required();
  command->add_option("NAME", options->name, "The new name (ASCII 32-126, no double quote)")
      ->required();
  command->add_flag("--yes,-y", options->yes, "Change referenced bulges without asking");
  addProjectOptions(command, options->project);
  command->callback([options] { exitCode() = runRename(*options); });
}

BULGE_COMMAND(111, setupRename);

}  // namespace
}  // namespace bulge
