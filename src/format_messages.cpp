// How the catalogue reader shows a token in a message (docs/format.md, "Diagnostics").
#include <charconv>
#include <string>
#include <string_view>

#include <fmt/format.h>

#include "format_reader.h"

namespace bulgekit {

std::string showText(std::string_view text) {
  std::string out = "'";
  std::size_t i = 0;
  for (; i < text.size() && i < kShownBytes; ++i) {
    const auto byte = static_cast<unsigned char>(text[i]);
    const std::size_t width = byte >= 32 && byte <= 126 ? 1 : 4;
    if (out.size() - 1 + width > kQuotedCharacters) break;
    if (width == 1) {
      out += static_cast<char>(byte);
    } else {
      out += fmt::format("\\x{:02X}", byte);
    }
  }
  if (i < text.size()) out += "...";
  out += '\'';
  return out;
}

std::string shortened(std::string_view digits) {
  if (digits.size() <= kShownBytes) return std::string(digits);
  return std::string(digits.substr(0, kShownBytes)) + "...";
}

std::string shownName(std::string_view name) {
  if (name.size() <= kQuotedCharacters) return std::string(name);
  return std::string(name.substr(0, kQuotedCharacters - 3)) + "...";
}

std::string describeFound(const Token& token) {
  if (token.atEnd()) return "the end of the file";
  return showText(token.text);
}

bool isHexadecimal(std::string_view text) {
  if (!text.empty() && text.front() == '-') text.remove_prefix(1);
  return text.size() >= 2 && text[0] == '0' && (text[1] == 'x' || text[1] == 'X');
}

bool looksNumeric(const Token& token) {
  if (token.atEnd() || token.quoted) return false;
  const char c = token.text.front();
  if ((c >= '0' && c <= '9') || c == '-' || c == '+' || c == '.') return true;
  double value = 0;
  const char* end = token.text.data() + token.text.size();
  const auto [ptr, ec] = std::from_chars(token.text.data(), end, value);
  return ec == std::errc() && ptr == end;
}

}  // namespace bulgekit
