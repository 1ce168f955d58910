// bulgekit/diagnostic.h: what the library says about its input.
//
// Every reader in bulgekit returns the value it could build together with a
// list of diagnostics; nothing throws across the public API. A diagnostic is a
// plain value that names where (line, column, byte offset) and what (message),
// and, for the catalogue, which definition (name and code, where they were read).
//
// Results (docs/house-style.md, "Results"): every public function that either
// works or says why not returns a `Status`; every function that returns a value
// returns a result struct holding the value and `std::vector<Diagnostic>
// diagnostics`, with `ok()` true when no diagnostic is an error. The error's
// text is always in the diagnostics, never in a separate string.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace bulgekit {

enum class Severity { kWarning, kError };

struct Diagnostic {
  Severity severity = Severity::kError;
  // 64-bit, so that neither wraps however large the text (docs/format.md, "Diagnostics").
  std::int64_t line = 0;    // 1-based; 0 when the diagnostic is not about a place in a text
  std::int64_t column = 0;  // 1-based, in bytes from the start of the line
  std::size_t offset = 0;   // byte offset into the text that was read
  std::string message;
  std::optional<std::string> bulge;  // the definition's name, when it was read
  std::optional<std::int32_t> code;  // the definition's code, when it was read
  // The file the diagnostic is about when that is not the text being read (a
  // project's catalogue, lock or errlog, a scene being saved); empty otherwise.
  // The initializer lets a brace list that stops before it leave it out without
  // a -Wmissing-field-initializers warning.
  std::string file = {};
  // The errno of the failing system call; 0 when the failure is not a system error.
  int error_number = 0;

  bool operator==(const Diagnostic&) const = default;
};

// "error" or "warning".
[[nodiscard]] std::string_view severityName(Severity severity);

// Formats `FILE:LINE:COL: error: MESSAGE` the way compilers do. When the
// diagnostic has no place (line 0), the line and column are left out.
[[nodiscard]] std::string formatDiagnostic(std::string_view file, const Diagnostic& diagnostic);

[[nodiscard]] bool hasErrors(const std::vector<Diagnostic>& diagnostics);

// What a function that either works or says why not returns: ok() when none of
// the diagnostics is an error (warnings may be there either way).
struct [[nodiscard]] Status {
  std::vector<Diagnostic> diagnostics;
  // The empty test first, inline: the reader asks it of every value it checks.
  [[nodiscard]] bool ok() const { return diagnostics.empty() || !hasErrors(diagnostics); }
  // The first error's message; empty when ok().
  [[nodiscard]] std::string_view message() const;
  bool operator==(const Status&) const = default;
};

// The first error among `diagnostics`, nullptr when there is none.
[[nodiscard]] const Diagnostic* firstError(const std::vector<Diagnostic>& diagnostics);

// The first error's message among `diagnostics`, as Status::message() says it;
// empty when there is none.
[[nodiscard]] std::string firstErrorMessage(const std::vector<Diagnostic>& diagnostics);

// The messages of the warnings among `diagnostics`, in their order.
[[nodiscard]] std::vector<std::string> warningMessages(const std::vector<Diagnostic>& diagnostics);

// The 1-based column of the byte at `offset` on the line that starts at byte
// `line_start` (requires line_start <= offset). Never negative, whatever the
// line's length: past 2^31 bytes it goes on counting.
[[nodiscard]] std::int64_t columnOf(std::size_t offset, std::size_t line_start);

}  // namespace bulgekit
