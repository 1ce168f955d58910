// Draws a plot through the pictures layer, which links cairo.
#include <cstdio>

#include "bulgekit/format.h"
#include "bulgekit/plot.h"

int main() {
  const bulgekit::ReadResult read = bulgekit::readCatalogue(bulgekit::defaultCatalogueText());
  if (read.catalogue.definitions.empty()) return 1;
  const bulgekit::PlotResult plot = bulgekit::plotDefinition(read.catalogue.definitions.front());
  std::printf("%zu bytes\n", plot.bytes.size());
  return plot.ok() ? 0 : 1;
}
