// src/status.h: building a Status (docs/house-style.md, "Results") inside the library.
#pragma once

#include <string>
#include <utility>

#include "bulgekit/diagnostic.h"

namespace bulgekit {

// An error that is about no place in a text, about `file` when it is not empty.
[[nodiscard]] inline Diagnostic errorDiagnostic(std::string message, std::string file = {}) {
  Diagnostic error;
  error.message = std::move(message);
  error.file = std::move(file);
  return error;
}

// A Status holding one error, about `file` when it is not empty.
[[nodiscard]] inline Status errorStatus(std::string message, std::string file = {}) {
  return Status{{errorDiagnostic(std::move(message), std::move(file))}};
}

// A Status holding the one error `error`.
[[nodiscard]] inline Status errorStatus(Diagnostic error) {
  return Status{{std::move(error)}};
}

}  // namespace bulgekit
