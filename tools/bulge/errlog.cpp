// bulge errlog [--tail N] [--clear]: the record of what loading the catalogue found.
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "command.h"
#include "edit_support.h"

namespace bulge {
namespace {

struct ErrlogOptions {
  ProjectOptions project;
  std::string tail;
  bool clear = false;
};

int runErrlog(const ErrlogOptions& options, bool tail_given) {
  std::optional<std::size_t> tail;
  if (tail_given) {
    const std::optional<std::int64_t> value = parseInteger(options.tail, "--tail");
    if (!value) return kExitUsage;
    if (*value < 0) {
      printError("--tail: the number of lines cannot be negative");
      return kExitUsage;
    }
    tail = static_cast<std::size_t>(*value);
  }
  const std::optional<EditTarget> target = lookUpEditTarget(options.project);
  if (!target) return kExitUsage;
  if (!target->file.errlog) {
    printError(fmt::format("{} is not in a misc_data/ folder, so it has no errlog",
                           target->file.path.string()));
    return kExitUsage;
  }
  const std::filesystem::path& errlog = *target->file.errlog;
  // --clear alone only clears; with --tail the lines are shown first.
  if (!options.clear || tail) {
    const bulgekit::ErrlogLines lines = bulgekit::readErrlog(errlog, tail);
    if (!lines.ok()) {
      printError(bulgekit::firstErrorMessage(lines.diagnostics));
      return kExitUsage;
    }
    for (const std::string& line : lines.lines) std::cout << line << '\n';
  }
  if (options.clear) {
    if (const bulgekit::Status cleared = bulgekit::clearErrlog(errlog); !cleared.ok()) {
      printError(cleared.message());
      return kExitUsage;
    }
    printError("cleared " + errlog.string());
  }
  return kExitOk;
}

void setupErrlog(CLI::App& app) {
  auto options = std::make_shared<ErrlogOptions>();
  CLI::App* command =
      app.add_subcommand("errlog", "Show or clear the project's errlog (misc_data/errlog)");
  command->footer(
      "Every load of the catalogue appends what it found there: each skipped or\n"
      "recoded definition, a default catalogue installed, a leftover temporary file\n"
      "removed, each line starting with the UTC time.\n\n"
      "Examples:\n  bulge errlog --tail 20\n  bulge errlog --clear");
  CLI::Option* tail = command->add_option("--tail", options->tail, "Only the last N lines");
  command->add_flag("--clear", options->clear, "Empty the errlog (after showing --tail lines)");
  addProjectOptions(command, options->project);
  command->callback([options, tail] { exitCode() = runErrlog(*options, tail->count() > 0); });
}

BULGE_COMMAND(140, setupErrlog);

}  // namespace
}  // namespace bulge
