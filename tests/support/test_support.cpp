#include "test_support.h"

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <fstream>
#include <sstream>

namespace bulgekit::testing {

Catalogue defaultCatalogue() {
  ReadResult read = readCatalogue(defaultCatalogueText());
  EXPECT_TRUE(read.ok());
  return read.catalogue;
}

std::filesystem::path testDataDir() {
  return std::filesystem::path(BULGEKIT_SOURCE_DIR) / "tests" / "data";
}

std::string bulgeExecutable() {
  return BULGE_EXECUTABLE;
}

std::filesystem::path makeScratchDir(const std::string& name) {
  const auto dir = std::filesystem::path(BULGEKIT_BINARY_DIR) / "test-scratch" / name;
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

std::string readText(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

void writeText(const std::filesystem::path& path, const std::string& text) {
  std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path, std::ios::binary);
  out << text;
}

CommandResult runCommand(const std::string& command_line) {
  static int counter = 0;
  const auto dir = std::filesystem::temp_directory_path();
  const std::string stem =
      "bulgekit-test-" + std::to_string(::getpid()) + "-" + std::to_string(counter++);
  const auto out_path = dir / (stem + ".out");
  const auto err_path = dir / (stem + ".err");
  const std::string full = command_line + " >" + out_path.string() + " 2>" + err_path.string();
  const int status = std::system(full.c_str());
  CommandResult result;
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  result.out = readText(out_path);
  result.err = readText(err_path);
  std::filesystem::remove(out_path);
  std::filesystem::remove(err_path);
  return result;
}

const Diagnostic& firstErrorOf(const std::vector<Diagnostic>& diagnostics) {
  static const Diagnostic kNone{};
  const Diagnostic* error = firstError(diagnostics);
  return error != nullptr ? *error : kNone;
}

::testing::AssertionResult firstErrorMentions(const std::vector<Diagnostic>& diagnostics,
                                              std::initializer_list<std::string_view> parts) {
  const std::string& message = firstErrorOf(diagnostics).message;
  std::string missing;
  for (std::string_view part : parts) {
    if (message.find(part) == std::string::npos) missing += " '" + std::string(part) + "'";
  }
  if (missing.empty()) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << "the first error lacks" << missing << ": '" << message << "'";
}

}  // namespace bulgekit::testing
