// Reads the default catalogue with the format layer alone.
#include <cstdio>

#include "bulgekit/format.h"

int main() {
  const bulgekit::ReadResult read = bulgekit::readCatalogue(bulgekit::defaultCatalogueText());
  if (!read.ok()) return 1;
  std::printf("%zu definitions\n", read.catalogue.definitions.size());
}
