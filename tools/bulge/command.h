// The `bulge` tool: one file per subcommand, each thin over the library.
//
// A subcommand registers itself with BULGE_COMMAND(order, function): the
// function adds a CLI11 subcommand whose callback stores the exit code. This
// keeps main.cpp free of a list that every new command would have to edit.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <CLI/CLI.hpp>

#include "bulgekit/diagnostic.h"
#include "bulgekit/format.h"

namespace bulge {

// Exit codes (docs/house-style.md, "Commands"): success, faulty input (a skipped definition, a
// refused edit), usage or I/O error.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFaulty = 1;
inline constexpr int kExitUsage = 2;

using CommandSetup = void (*)(CLI::App& app);

bool registerCommand(int order, CommandSetup setup);

// The exit code the running subcommand's callback decided on.
int& exitCode();

// Prints `bulge: MESSAGE` on stderr.
void printError(std::string_view message);

// Prints each diagnostic on stderr as FILE:LINE:COL: error: MESSAGE.
void printDiagnostics(std::string_view file, const std::vector<bulgekit::Diagnostic>& diagnostics);

// A catalogue file read and parsed, or the I/O error already printed.
struct LoadedCatalogue {
  bool ok = false;           // false: the file could not be read (exit 2)
  std::string path;          // the file read, "-" for stdin
  std::string display_name;  // what diagnostics call the file ("<stdin>" for -)
  std::string text;
  bulgekit::ReadResult read;
};

// Reads FILE (or "-" for stdin) and parses it; prints an I/O error when it fails.
LoadedCatalogue loadCatalogueFile(const std::string& path);

// 0 when nothing was skipped and there was no error, 1 otherwise.
int exitCodeFor(const bulgekit::ReadResult& read);

}  // namespace bulge

#define BULGE_CONCAT_INNER(a, b) a##b
#define BULGE_CONCAT(a, b) BULGE_CONCAT_INNER(a, b)
#define BULGE_COMMAND(order, setup)                             \
  static const bool BULGE_CONCAT(bulge_registered_, __LINE__) = \
      ::bulge::registerCommand(order, setup)
