// bulgekit/format.h: reading and writing the `bulge_types` text format.
//
// This layer works on text and knows nothing of files: callers read the bytes
// and hand them over. The grammar, the recovery rules, the canonical form and
// every message are in docs/format.md.
#pragma once

#include <memory>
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

// Reads a whole `bulge_types` text (docs/format.md). Never throws
// and never stops early: a definition with any fault is skipped whole and kept
// verbatim in catalogue.skipped, with exactly one error diagnostic for its
// first fault; reading resumes at the next `bulge:`. A code already held by an
// earlier accepted definition is replaced by the smallest code above every
// code read (skipped definitions included), or past 2^31 - 1 the smallest
// code the file does not name, with a warning; a repeated name is a warning.
// The catalogue keeps a copy of `text` (Catalogue::source) and each
// definition's and skipped text's span in it, for writeEditedCatalogue().
// Diagnostics come in text order; each one's offset is a byte offset into
// `text` (text.size() for the end of the file), and its line and column, both
// from 1, count LFs and bytes, a column starting after a leading BOM.
[[nodiscard]] ReadResult readCatalogue(std::string_view text);
// The same read of `*text`, keeping `text` itself as Catalogue::source instead
// of a copy: a caller that owns the bytes (a file just read) moves them in, and
// a large catalogue is then read without copying it (docs/format.md, "Reading
// fast"). A null `text` reads as an empty file.
[[nodiscard]] ReadResult readCatalogue(std::shared_ptr<const std::string> text);

// The canonical form of a catalogue: read(write(c)) == c for every valid
// catalogue, and a canonical file is written back byte for byte. Skipped texts
// are written back verbatim where they stood (before the definition at their
// `before` index); one that would begin the file with the bytes of a BOM gets
// a BOM in front, so that they survive the next read.
[[nodiscard]] std::string writeCatalogue(const Catalogue& catalogue);
// The catalogue as an edit of the text it was read from (Catalogue::source),
// which is what a save writes (docs/format.md, "Edits keep bytes"): each
// definition whose bytes in the source still read as exactly it, and each
// skipped text, is written as those bytes, after the blanks and line breaks
// that stood before it; a definition that changed is written in canonical
// form in its place; one without a place in the source (added, or moved in
// from another catalogue) comes after one blank line. What was removed takes
// the separator before it along. The file's leading and trailing blank lines,
// its BOM and its line break (LF, or CRLF when its first line ends so, used
// in the canonical text too) are kept. The result reads back as `catalogue`;
// when it would not, or without a source, this is writeCatalogue().
[[nodiscard]] std::string writeEditedCatalogue(const Catalogue& catalogue);
// One definition in canonical form, ending with a newline.
[[nodiscard]] std::string writeDefinition(const Definition& definition);

// A number as the writer spells it: `%.6f` when that reads back to the same
// double (sign of zero included), otherwise the shortest text that does.
// Independent of the C locale.
[[nodiscard]] std::string formatNumber(double value);

// The catalogue that ships with bulgekit (data/bulge_types, compiled in).
[[nodiscard]] std::string_view defaultCatalogueText();

}  // namespace bulgekit
