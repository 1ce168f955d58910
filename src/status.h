// src/status.h: building a Status (docs/house-style.md, "Results") inside the library.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "bulgekit/diagnostic.h"

namespace bulgekit {

// An error that is about no place in a text, about `file` when it is not empty,
// from a system call that failed with `error_number` when that is not 0.
[[nodiscard]] inline Diagnostic errorDiagnostic(std::string message, std::string file = {},
                                                int error_number = 0) {
  Diagnostic error;
  error.message = std::move(message);
  error.file = std::move(file);
  error.error_number = error_number;
  return error;
}

// A warning that is about no place in a text, about `file` when it is not empty.
[[nodiscard]] inline Diagnostic warningDiagnostic(std::string message, std::string file = {}) {
  Diagnostic warning = errorDiagnostic(std::move(message), std::move(file));
  warning.severity = Severity::kWarning;
  return warning;
}

// A Status holding one error, about `file` when it is not empty.
[[nodiscard]] inline Status errorStatus(std::string message, std::string file = {}) {
  return Status{{errorDiagnostic(std::move(message), std::move(file))}};
}

// A Status holding the one error `error`.
[[nodiscard]] inline Status errorStatus(Diagnostic error) {
  return Status{{std::move(error)}};
}

// A Status holding `error` when there is one: for the internal steps of the
// project layer, which stop at their first error.
[[nodiscard]] inline Status statusOf(std::optional<Diagnostic> error) {
  Status status;
  if (error) status.diagnostics.push_back(std::move(*error));
  return status;
}

}  // namespace bulgekit
