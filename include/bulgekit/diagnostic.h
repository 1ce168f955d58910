// bulgekit/diagnostic.h: what the library says about its input.
//
// Every reader in bulgekit returns the value it could build together with a
// list of diagnostics; nothing throws across the public API. A diagnostic is a
// plain value that names where (line, column, byte offset) and what (message),
// and, for the catalogue, which definition (name and code, where they were read).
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

  bool operator==(const Diagnostic&) const = default;
};

// "error" or "warning".
[[nodiscard]] std::string_view severityName(Severity severity);

// Formats `FILE:LINE:COL: error: MESSAGE` the way compilers do. When the
// diagnostic has no place (line 0), the line and column are left out.
[[nodiscard]] std::string formatDiagnostic(std::string_view file, const Diagnostic& diagnostic);

[[nodiscard]] bool hasErrors(const std::vector<Diagnostic>& diagnostics);

// The 1-based column of the byte at `offset` on the line that starts at byte
// `line_start` (requires line_start <= offset). Never negative, whatever the
// line's length: past 2^31 bytes it goes on counting.
[[nodiscard]] std::int64_t columnOf(std::size_t offset, std::size_t line_start);

}  // namespace bulgekit
