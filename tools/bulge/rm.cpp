// bulge rm CODE [--yes]: removes a definition, after confirming when scenes use it.
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "command.h"
#include "edit_support.h"

namespace bulge {
namespace {

struct RmOptions {
  ProjectOptions project;
  std::string code;
  bool yes = false;
};

int runRm(const RmOptions& options) {
  std::string name;
  return runDefinitionEdit(options.code, options.project, options.yes,
                           [&name](std::int32_t code, const EditTarget& target, EditSpec& spec) {
                             spec.change = fmt::format("removing bulge {}", code);
                             spec.apply = [&name, code](bulgekit::Catalogue& catalogue) {
                               name = definitionName(catalogue, code);
                               return bulgekit::removeDefinition(catalogue, code);
                             };
                             spec.done = [&name, code, &target](const bulgekit::EditReport&,
                                                                const bulgekit::EditResult&) {
                               std::cout << fmt::format("removed bulge \"{}\" (code {}) from {}\n",
                                                        name, code, target.file.path.string());
                               return kExitOk;
                             };
                           });
}

void setupRm(CLI::App& app) {
  auto options = std::make_shared<RmOptions>();
  CLI::App* command = app.add_subcommand("rm", "Remove a bulge definition");
  command->footer(
      "When scenes in wire/ reference the code, their joints are listed first and the\n"
      "removal is confirmed: y/N on a terminal (default no), refused without one unless\n"
      "--yes is given. Those joints then reference a missing code (see `bulge refs`).\n\n"
      "Example:\n  bulge rm 7\n  bulge rm 7 --yes --project my_character");
  command->add_option("CODE", options->code, "The bulge's code")->required();
  command->add_flag("--yes,-y", options->yes, "Remove a referenced bulge without asking");
  addProjectOptions(command, options->project);
  command->callback([options] { exitCode() = runRm(*options); });
}

BULGE_COMMAND(115, setupRm);

}  // namespace
}  // namespace bulge
