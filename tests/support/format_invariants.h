// What every result of readCatalogue() must satisfy, whatever the text: shared
// by the corpus tests, the property tests and fuzz/format_fuzzer.cpp, so that
// all three hold the reader to one definition. Header-only, on the public API.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "bulgekit/catalogue.h"
#include "bulgekit/format.h"

namespace bulgekit::testing {

// Where a diagnostic points. With b = 3 when the text starts with a UTF-8 BOM
// and 0 otherwise, a diagnostic at byte `offset` of `text` must have
//   b <= offset <= text.size()                    (offset == size: the end of the file)
//   line   == 1 + the number of '\n' in text[0, offset)
//   column == offset - s + 1, where s is the byte after the last '\n' before
//             `offset`, or b when there is none
// so columns count bytes from 1, and a lone CR is a byte like any other.
// Returns an empty string when `d` is so placed, otherwise what is wrong.
inline std::string checkPlace(std::string_view text, const Diagnostic& d) {
  const std::size_t bom = text.substr(0, 3) == "\xEF\xBB\xBF" ? 3 : 0;
  if (d.offset < bom || d.offset > text.size()) {
    return "offset " + std::to_string(d.offset) + " is outside the text of " +
           std::to_string(text.size()) + " bytes";
  }
  int line = 1;
  std::size_t line_start = bom;
  for (std::size_t i = 0; i < d.offset; ++i) {
    if (text[i] == '\n') {
      ++line;
      line_start = i + 1;
    }
  }
  const int column = static_cast<int>(d.offset - line_start) + 1;
  if (d.line != line || d.column != column) {
    return "offset " + std::to_string(d.offset) + " is " + std::to_string(line) + ":" +
           std::to_string(column) + ", not " + std::to_string(d.line) + ":" +
           std::to_string(d.column);
  }
  return {};
}

inline bool isFormatSpace(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n';
}

// Everything readCatalogue() promises about `result`, read from `text`:
// - every diagnostic is placed as checkPlace() says, in text order;
// - exactly one error per skipped text, and they are its reason, in order;
// - skipped texts are pieces of the input, in order, trimmed, each starting at
//   `bulge:` except text before the first `bulge:`;
// - the accepted definitions obey every rule, with unique codes;
// - writing is a fixed point: reading what was written gives the same
//   definitions and skipped texts back, with no new error, and writes the same
//   bytes again; the accepted definitions alone read back with no error at all.
// Returns an empty string when all hold, otherwise the first that does not.
inline std::string checkReadInvariants(std::string_view text, const ReadResult& result) {
  const Catalogue& catalogue = result.catalogue;
  std::size_t previous_offset = 0;
  std::size_t errors = 0;
  for (const Diagnostic& d : result.diagnostics) {
    if (std::string error = checkPlace(text, d); !error.empty()) {
      return "diagnostic '" + d.message + "': " + error;
    }
    if (d.offset < previous_offset) return "diagnostics are not in text order";
    previous_offset = d.offset;
    if (d.message.empty()) return "a diagnostic has no message";
    if (d.severity != Severity::kError) continue;
    if (errors >= catalogue.skipped.size()) return "an error that skipped nothing: " + d.message;
    if (!(catalogue.skipped[errors].reason == d)) {
      return "error '" + d.message + "' is not the reason of skipped text " +
             std::to_string(errors);
    }
    ++errors;
  }
  if (errors != catalogue.skipped.size()) {
    return std::to_string(catalogue.skipped.size()) + " skipped texts but " +
           std::to_string(errors) + " errors";
  }

  std::size_t search_from = 0;
  std::size_t previous_before = 0;
  for (std::size_t i = 0; i < catalogue.skipped.size(); ++i) {
    const SkippedText& s = catalogue.skipped[i];
    if (s.text.empty()) return "skipped text " + std::to_string(i) + " is empty";
    if (isFormatSpace(s.text.front()) || isFormatSpace(s.text.back())) {
      return "skipped text " + std::to_string(i) + " is not trimmed";
    }
    const bool pre_text = i == 0 && s.before == 0 && s.text.rfind("bulge:", 0) != 0;
    if (!pre_text && s.text.rfind("bulge:", 0) != 0) {
      return "skipped text " + std::to_string(i) + " does not start at 'bulge:'";
    }
    const std::size_t found = text.find(s.text, search_from);
    if (found == std::string_view::npos) {
      return "skipped text " + std::to_string(i) + " is not in the input, in order";
    }
    search_from = found + s.text.size();
    if (s.before < previous_before || s.before > catalogue.definitions.size()) {
      return "skipped text " + std::to_string(i) + " stands at a wrong place";
    }
    previous_before = s.before;
  }

  Catalogue accepted;
  accepted.definitions = catalogue.definitions;
  if (const Status broken = checkCatalogue(accepted); !broken.ok())
    return "accepted catalogue breaks a rule: " + std::string(broken.message());

  const std::string written = writeCatalogue(catalogue);
  const ReadResult again = readCatalogue(written);
  if (again.catalogue.definitions != catalogue.definitions) {
    return "the written catalogue reads back to other definitions";
  }
  if (again.catalogue.skipped.size() != catalogue.skipped.size()) {
    return "the written catalogue reads back to another number of skipped texts";
  }
  for (std::size_t i = 0; i < catalogue.skipped.size(); ++i) {
    if (again.catalogue.skipped[i].text != catalogue.skipped[i].text ||
        again.catalogue.skipped[i].before != catalogue.skipped[i].before) {
      return "skipped text " + std::to_string(i) + " does not read back where it was";
    }
  }
  if (writeCatalogue(again.catalogue) != written) return "writing is not a fixed point";

  const ReadResult alone = readCatalogue(writeCatalogue(accepted));
  if (!alone.ok() || alone.catalogue != accepted) {
    return "the accepted definitions do not read back alone";
  }
  return {};
}

}  // namespace bulgekit::testing
