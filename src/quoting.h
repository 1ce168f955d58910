// src/quoting.h: how bulgekit quotes names, values and paths in its messages (internal; the
// rule is in docs/house-style.md, "Diagnostics", and docs/scenes.md, "Diagnostics").
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace bulgekit {

// `value` in single quotes for a diagnostic: at most about 80 characters of it, control
// characters escaped (\n, \xHH), and when it is longer, the first ~70 then "...' (N bytes)".
[[nodiscard]] std::string quoteValue(std::string_view value);

// A path in single quotes for a diagnostic, escaped as quoteValue() does but whole: the user
// must be able to find the file it names however deep its folder is (docs/security.md). Only a
// path longer than the system's PATH_MAX (4096), which no file can have, is cut.
[[nodiscard]] std::string quotePath(const std::filesystem::path& path);

// A path bulgekit chose itself (a project's file, a temporary) in single quotes, as it is.
[[nodiscard]] std::string quoted(const std::filesystem::path& path);

}  // namespace bulgekit
