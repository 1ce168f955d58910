// Quoting for diagnostics and messages (src/quoting.h, docs/house-style.md, "Diagnostics").
#include "quoting.h"

namespace bulgekit {

namespace {

// `limit` characters of the value shown, escapes included; when it is longer, `cut` of them
// before "...".
std::string quoteEscaped(std::string_view value, std::size_t limit, std::size_t cut) {
  static constexpr char kHex[] = "0123456789abcdef";
  const auto escaped = [](unsigned char c) -> std::string {
    switch (c) {
      case '\n':
        return "\\n";
      case '\r':
        return "\\r";
      case '\t':
        return "\\t";
      case '\'':
        return "\\'";
      case '\\':
        return "\\\\";
      default:
        if (c < 0x20 || c == 0x7f) return std::string("\\x") + kHex[c >> 4] + kHex[c & 15];
        return std::string(1, static_cast<char>(c));
    }
  };
  std::string whole;
  bool fits = true;
  for (const char c : value) {
    whole += escaped(static_cast<unsigned char>(c));
    if (whole.size() > limit) {
      fits = false;
      break;
    }
  }
  if (fits) return "'" + whole + "'";
  std::string shown;
  std::size_t i = 0;
  for (; i < value.size(); ++i) {
    const std::string next = escaped(static_cast<unsigned char>(value[i]));
    if (shown.size() + next.size() > cut) break;
    shown += next;
  }
  // Not in the middle of a UTF-8 sequence.
  while (i > 0 && i < value.size() && (static_cast<unsigned char>(value[i]) & 0xC0) == 0x80) {
    --i;
    shown.pop_back();
  }
  return "'" + shown + "...' (" + std::to_string(value.size()) + " bytes)";
}

}  // namespace

std::string quoteValue(std::string_view value) {
  return quoteEscaped(value, 80, 70);
}

std::string quotePath(const std::filesystem::path& path) {
  // PATH_MAX on Linux: a path the system can open is never cut; only one built from a
  // stranger's uri that no file could have is.
  return quoteEscaped(path.native(), 4096, 4000);
}

// Built by appending: GCC 12 warns falsely (-Wrestrict) on "'" + std::string.
std::string quoted(const std::filesystem::path& path) {
  std::string out = "'";
  out += path.string();
  out += '\'';
  return out;
}

}  // namespace bulgekit
