// bulge fmt [FILE] [-i] [--check]: the canonical form of a catalogue.
#include <fmt/format.h>

#include <iostream>
#include <memory>

#include "bulgekit/file_io.h"
#include "command.h"
#include "project_options.h"

namespace bulge {
namespace {

struct FmtOptions {
  ProjectOptions project;
  std::string file;
  bool in_place = false;
  bool check = false;
};

int runFmt(const FmtOptions& options) {
  const std::optional<LoadedCatalogue> read = readCatalogueToRead(options.file, options.project);
  if (!read) return kExitUsage;
  const LoadedCatalogue& loaded = *read;
  const std::string canonical = bulgekit::writeCatalogue(loaded.read.catalogue);
  if (options.check) {
    if (const std::size_t skipped = loaded.read.catalogue.skipped.size(); skipped > 0) {
      printError(fmt::format("{} is not in canonical form: {} definition{} could not be read",
                             loaded.display_name, skipped, skipped == 1 ? "" : "s"));
      return kExitFaulty;
    }
    if (canonical != loaded.text) {
      printError(loaded.display_name + " is not in canonical form (bulge fmt -i rewrites it)");
      return kExitFaulty;
    }
    return kExitOk;
  }
  if (!options.in_place) {
    std::cout << canonical;
    return exitCodeFor(loaded.read);
  }
  if (loaded.path == "-") {
    printError("-i needs a file, not standard input");
    return kExitUsage;
  }
  if (!loaded.read.catalogue.skipped.empty()) {
    // Rewriting would keep them verbatim, but a file that still does not read
    // is not what -i promises; the user fixes them first.
    const std::size_t count = loaded.read.catalogue.skipped.size();
    std::string names;
    for (const bulgekit::SkippedText& s : loaded.read.catalogue.skipped) {
      std::string what =
          s.reason.bulge ? "\"" + *s.reason.bulge + "\"" : "a definition whose name was not read";
      if (s.reason.code) what += fmt::format(" (code {})", *s.reason.code);
      names += fmt::format("\n  {}:{}:{}: {}: {}", loaded.display_name, s.reason.line,
                           s.reason.column, what, s.reason.message);
    }
    printError(
        fmt::format("not rewriting {}: {} definition{} could not be read, and -i does not "
                    "drop {}; fix {} first:{}",
                    loaded.display_name, count, count == 1 ? "" : "s", count == 1 ? "it" : "them",
                    count == 1 ? "it" : "them", names));
    return kExitFaulty;
  }
  if (canonical == loaded.text) return kExitOk;
  if (const bulgekit::Status written =
          bulgekit::writeFileAtomically(loaded.path, canonical, loaded.path + ".bak");
      !written.ok()) {
    printError(written.message());
    return kExitUsage;
  }
  return kExitOk;
}

void setupFmt(CLI::App& app) {
  auto options = std::make_shared<FmtOptions>();
  CLI::App* command = app.add_subcommand("fmt", "Write a bulge_types file in canonical form");
  command->footer(
      "Canonical form: one definition after another with a blank line between, numbers\n"
      "as %.6f when that reads back exactly. -i keeps the previous file as FILE.bak and\n"
      "refuses when a definition could not be read, naming it; a file already canonical\n"
      "is left as it is. --check exits 1 when the file is not canonical.\n"
      "Without FILE, the project's catalogue (--project, $BULGE_PROJECT, the nearest\n"
      "misc_data/ above).\n\n"
      "Example:\n  bulge fmt misc_data/bulge_types --check\n  bulge fmt misc_data/bulge_types -i");
  addCatalogueFileArgument(command, options->file);
  CLI::Option* in_place =
      command->add_flag("-i,--in-place", options->in_place, "Rewrite the file in place");
  command->add_flag("--check", options->check, "Exit 1 when the file is not canonical")
      ->excludes(in_place);
  addProjectOptions(command, options->project);
  command->callback([options] { exitCode() = runFmt(*options); });
}

BULGE_COMMAND(40, setupFmt);

}  // namespace
}  // namespace bulge
