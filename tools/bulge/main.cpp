// bulge: the command-line face of bulgekit. Every subcommand lives in its own
// file and registers itself (command.h); this file only parses and dispatches.
#include <algorithm>
#include <iostream>
#include <utility>
#include <vector>

#include "command.h"

namespace bulge {

namespace {

std::vector<std::pair<int, CommandSetup>>& registry() {
  static std::vector<std::pair<int, CommandSetup>> commands;
  return commands;
}

}  // namespace

bool registerCommand(int order, CommandSetup setup) {
  registry().emplace_back(order, setup);
  return true;
}

int& exitCode() {
  static int code = kExitOk;
  return code;
}

}  // namespace bulge

int main(int argc, char** argv) {
  CLI::App app{
      "bulge: muscle bulges for skeleton joints, after Alias's Character Builder.\n"
      "The bulge shapes live in a catalogue, misc_data/bulge_types; joints store only a code.",
      "bulge"};
  app.set_version_flag("--version", "bulge 0.1.0");
  app.require_subcommand(1);
  app.fallthrough();
  auto& commands = bulge::registry();
  std::stable_sort(commands.begin(), commands.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [order, setup] : commands) setup(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return bulge::kExitUsage;
  }
  return bulge::exitCode();
}
