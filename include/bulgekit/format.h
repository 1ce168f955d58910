// bulgekit/format.h: reading and writing the `bulge_types` text format.
//
// This layer works on text and knows nothing of files: callers read the bytes
// and hand them over. The grammar, the recovery rules and the canonical form are
// DESIGN.md §2; the rules a rigger meets are in docs/format.md.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "bulgekit/catalogue.h"
#include "bulgekit/diagnostic.h"

namespace bulgekit {

struct ReadResult {
  Catalogue catalogue;                  // every definition that was accepted, in file order
  std::vector<Diagnostic> diagnostics;  // in text order; one error per skipped definition
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// Reads a whole `bulge_types` text. Never throws and never stops early: a
// definition with any fault is skipped whole (and kept in catalogue.skipped),
// reading resumes at the next `bulge:`, and a duplicate code is reassigned.
[[nodiscard]] ReadResult readCatalogue(std::string_view text);

// The canonical form of a catalogue: read(write(c)) == c for every valid
// catalogue, and a canonical file is written back byte for byte. Skipped texts
// are written back verbatim where they stood.
[[nodiscard]] std::string writeCatalogue(const Catalogue& catalogue);
[[nodiscard]] std::string writeDefinition(const Definition& definition);

// A number as the writer spells it: `%.6f` when that reads back to the same
// double, otherwise the shortest text that does.
[[nodiscard]] std::string formatNumber(double value);

// The catalogue that ships with bulgekit (data/bulge_types, compiled in).
[[nodiscard]] std::string_view defaultCatalogueText();

}  // namespace bulgekit
