// bulge init [DIR]: makes a folder a bulgekit project.
#include <iostream>
#include <memory>

#include "bulgekit/project.h"
#include "command.h"

namespace bulge {
namespace {

int runInit(const std::string& dir) {
  bulgekit::InitResult result = bulgekit::initProject(dir.empty() ? "." : dir);
  if (!result.ok()) {
    printError(bulgekit::firstErrorMessage(result.diagnostics));
    return kExitUsage;
  }
  const auto& root = result.project.root;
  std::cout << (result.created_misc_data ? "created " : "kept ") << (root / "misc_data").string()
            << '\n'
            << (result.created_wire ? "created " : "kept ") << (root / "wire").string() << '\n';
  if (result.installed_default) {
    std::cout << "installed the default catalogue at " << result.project.catalogue().string()
              << '\n';
  }
  return kExitOk;
}

void setupInit(CLI::App& app) {
  auto dir = std::make_shared<std::string>();
  CLI::App* command = app.add_subcommand("init", "Make a folder a project (misc_data/ and wire/)");
  command->footer(
      "Creates DIR/misc_data with the default bulge_types catalogue and DIR/wire for\n"
      "scenes. What already exists is kept as it is.\n\n"
      "Example:\n  bulge init my_character\n  bulge init            # the current folder");
  command->add_option("DIR", *dir, "The project folder (default: the current folder)");
  command->callback([dir] { exitCode() = runInit(*dir); });
}

BULGE_COMMAND(100, setupInit);

}  // namespace
}  // namespace bulge
