// Helpers shared by the C++ tests.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

#include "bulgekit/format.h"

namespace bulgekit::testing {

// The catalogue `bulge init` writes (defaultCatalogueText()), parsed; a test that uses it
// fails when it does not read cleanly.
Catalogue defaultCatalogue();

// The repository's tests/data folder.
std::filesystem::path testDataDir();
// The `bulge` executable of this build.
std::string bulgeExecutable();
// A fresh, empty folder under the build tree, named after the running test.
std::filesystem::path makeScratchDir(const std::string& name);
// The whole file, or an empty string when it cannot be read (the test then fails on content).
std::string readText(const std::filesystem::path& path);
void writeText(const std::filesystem::path& path, const std::string& text);

struct CommandResult {
  int exit_code = -1;
  std::string out;  // stdout
  std::string err;  // stderr
};
// Runs a shell command line, capturing stdout and stderr.
CommandResult runCommand(const std::string& command_line);

// The first error among `diagnostics`, or an empty diagnostic when there is
// none, so that a failed expectation prints an empty text instead of crashing.
[[nodiscard]] const Diagnostic& firstErrorOf(const std::vector<Diagnostic>& diagnostics);

// Whether the first error among `diagnostics` mentions every one of `parts`;
// a failure names the parts it lacks and prints the message.
[[nodiscard]] ::testing::AssertionResult firstErrorMentions(
    const std::vector<Diagnostic>& diagnostics, std::initializer_list<std::string_view> parts);

}  // namespace bulgekit::testing
