#include "bulgekit/diagnostic.h"

#include <algorithm>

namespace bulgekit {

std::string_view severityName(Severity severity) {
  return severity == Severity::kError ? "error" : "warning";
}

std::string formatDiagnostic(std::string_view file, const Diagnostic& diagnostic) {
  std::string out(file);
  if (diagnostic.line > 0) {
    out += ':' + std::to_string(diagnostic.line) + ':' + std::to_string(diagnostic.column);
  }
  out += ": ";
  out += severityName(diagnostic.severity);
  out += ": ";
  out += diagnostic.message;
  return out;
}

std::int64_t columnOf(std::size_t offset, std::size_t line_start) {
  return static_cast<std::int64_t>(offset - line_start) + 1;
}

bool hasErrors(const std::vector<Diagnostic>& diagnostics) {
  return std::any_of(diagnostics.begin(), diagnostics.end(),
                     [](const Diagnostic& d) { return d.severity == Severity::kError; });
}

const Diagnostic* firstError(const std::vector<Diagnostic>& diagnostics) {
  for (const Diagnostic& d : diagnostics) {
    if (d.severity == Severity::kError) return &d;
  }
  return nullptr;
}

std::string firstErrorMessage(const std::vector<Diagnostic>& diagnostics) {
  const Diagnostic* error = firstError(diagnostics);
  return error != nullptr ? error->message : std::string();
}

std::vector<std::string> warningMessages(const std::vector<Diagnostic>& diagnostics) {
  std::vector<std::string> messages;
  for (const Diagnostic& d : diagnostics) {
    if (d.severity == Severity::kWarning) messages.push_back(d.message);
  }
  return messages;
}

std::string_view Status::message() const {
  const Diagnostic* error = firstError(diagnostics);
  return error ? std::string_view(error->message) : std::string_view();
}

}  // namespace bulgekit
