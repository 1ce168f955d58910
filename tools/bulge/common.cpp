#include <iostream>

#include "bulgekit/file_io.h"
#include "command.h"

namespace bulge {

void printError(std::string_view message) {
  std::cerr << "bulge: " << message << '\n';
}

void printDiagnostics(std::string_view file, const std::vector<bulgekit::Diagnostic>& diagnostics) {
  for (const bulgekit::Diagnostic& d : diagnostics) {
    // A scene's diagnostics carry its name at the start of the message (docs/scenes.md), for
    // callers that print the message alone; here the file is named once, in front.
    const std::string prefix = std::string(file) + ": ";
    if (d.line == 0 && d.message.size() > prefix.size() && d.message.rfind(prefix, 0) == 0) {
      bulgekit::Diagnostic shown = d;
      shown.message.erase(0, prefix.size());
      std::cerr << bulgekit::formatDiagnostic(file, shown) << '\n';
    } else {
      std::cerr << bulgekit::formatDiagnostic(file, d) << '\n';
    }
  }
}

LoadedCatalogue loadCatalogueFile(const std::string& path) {
  LoadedCatalogue loaded;
  loaded.path = path;
  loaded.display_name = path == "-" ? "<stdin>" : path;
  bulgekit::FileRead file = bulgekit::readFile(path);
  if (!file.ok()) {
    printError(bulgekit::firstError(file.diagnostics)->message);
    return loaded;
  }
  loaded.text = std::move(file.contents);
  loaded.read = bulgekit::readCatalogue(loaded.text);
  loaded.ok = true;
  return loaded;
}

int exitCodeFor(const bulgekit::ReadResult& read) {
  return read.ok() && read.catalogue.skipped.empty() ? kExitOk : kExitFaulty;
}

}  // namespace bulge
