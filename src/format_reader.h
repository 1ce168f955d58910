// src/format_reader.h: the catalogue reader's toolbox (internal): its byte tables and scanning
// loops, tokens and places, and how a token is shown in a message (docs/format.md).
#pragma once

#include <array>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace bulgekit {

inline constexpr std::string_view kBulgeKeyword = "bulge:";
inline constexpr std::string_view kCodeKeyword = "code:";
inline constexpr std::string_view kAngleKeyword = "angle:";
inline constexpr std::string_view kUtf8Bom = "\xEF\xBB\xBF";

// One lookup per byte in the scanning loops: 1 for the blanks, 2 for the line break.
inline constexpr std::array<unsigned char, 256> kSpaceClass = [] {
  std::array<unsigned char, 256> table{};
  table[' '] = 1;
  table['\t'] = 1;
  table['\r'] = 1;  // a lone CR separates tokens but does not start a line
  table['\n'] = 2;
  return table;
}();

// Bytes that start no token std::from_chars would take as a double: every
// letter but those that begin "nan" and "inf", whatever their case.
inline constexpr std::array<bool, 256> kNotANumberStart = [] {
  std::array<bool, 256> table{};
  for (int c = 'a'; c <= 'z'; ++c) {
    const bool starts_special = c == 'n' || c == 'i';
    table[c] = !starts_special;
    table[c - 'a' + 'A'] = !starts_special;
  }
  table['"'] = true;
  return table;
}();

inline bool isSpace(char c) {
  return kSpaceClass[static_cast<unsigned char>(c)] != 0;
}

// Moves `pos` past blanks and line breaks, counting the lines it starts.
inline void skipBlanks(std::string_view text, std::size_t& pos, std::size_t& line_start,
                       std::int64_t& line) {
  while (pos < text.size()) {
    const unsigned char kind = kSpaceClass[static_cast<unsigned char>(text[pos])];
    if (kind == 0) break;
    ++pos;
    if (kind == 2) {
      ++line;
      line_start = pos;
    }
  }
}

// The first blank or line break at or after `from`, or `size`. Sixteen bytes
// at a time where they can be read (SSE2 is part of x86-64 itself).
inline std::size_t tokenEnd(const char* data, std::size_t size, std::size_t from) {
  std::size_t end = from;
#if defined(__SSE2__)
  const __m128i blank = _mm_set1_epi8(' ');
  const __m128i tab = _mm_set1_epi8('\t');
  const __m128i cr = _mm_set1_epi8('\r');
  const __m128i lf = _mm_set1_epi8('\n');
  while (end + 16 <= size) {
    const __m128i bytes = _mm_loadu_si128(reinterpret_cast<const __m128i*>(data + end));
    const __m128i spaces =
        _mm_or_si128(_mm_or_si128(_mm_cmpeq_epi8(bytes, blank), _mm_cmpeq_epi8(bytes, tab)),
                     _mm_or_si128(_mm_cmpeq_epi8(bytes, cr), _mm_cmpeq_epi8(bytes, lf)));
    const auto mask = static_cast<unsigned>(_mm_movemask_epi8(spaces));
    if (mask != 0) return end + static_cast<std::size_t>(std::countr_zero(mask));
    end += 16;
  }
#endif
  while (end < size && !isSpace(data[end])) ++end;
  return end;
}

// The keypoint number at `pos`: a token that std::from_chars reads whole, to
// a finite value. On success `pos` moves to the token's end; on failure
// nothing moves, and the slow path says why. A byte that starts no number (a
// keyword: the usual end of a section) costs no conversion attempt, and the
// token's end is found apart from the conversion, so that the next token's
// place does not wait for this one's value.
inline bool readWholeNumber(std::string_view text, std::size_t& pos, double& value) {
  if (pos == text.size() || kNotANumberStart[static_cast<unsigned char>(text[pos])]) return false;
  const std::size_t end = tokenEnd(text.data(), text.size(), pos);
  const auto [ptr, ec] = std::from_chars(text.data() + pos, text.data() + end, value);
  if (ec != std::errc() || ptr != text.data() + end || !std::isfinite(value)) return false;
  pos = end;
  return true;
}

// The rule for a keypoint's p: it does not decrease, and stays within [0, 1]
// (the first p's bound is 0). Written so that a NaN never passes.
inline bool pFollows(double p, double previous_p) {
  return p >= previous_p && p <= 1.0;
}

// Where a token starts. The column is derived on demand, as only diagnostics need it.
struct Place {
  std::size_t offset = 0;
  std::size_t line_start = 0;
  std::int64_t line = 1;
};

struct Token {
  std::string_view text;  // empty only at the end of the text
  Place at;
  bool quoted = false;        // began with a double quote
  bool unterminated = false;  // a quote with no closing quote on its line

  [[nodiscard]] bool atEnd() const { return text.empty(); }
  [[nodiscard]] bool is(std::string_view keyword) const { return !quoted && text == keyword; }
  [[nodiscard]] std::size_t end() const { return at.offset + text.size(); }
};

// A value quoted in a message shows at most kShownBytes of it and at most
// kQuotedCharacters characters, escapes included (docs/format.md, "Diagnostics"), then "...".
inline constexpr std::size_t kShownBytes = 40;
inline constexpr std::size_t kQuotedCharacters = 80;

// A token or byte shown in a message: cut short so that a stray megabyte stays
// readable, and bytes outside printable ASCII escaped so that the message is
// plain ASCII whatever the file held. The escapes count toward the limit.
[[nodiscard]] std::string showText(std::string_view text);

// A run of digits shown in a message, cut short like showText() but unquoted.
[[nodiscard]] std::string shortened(std::string_view digits);

// An accepted name (printable ASCII, up to kMaxNameLength) shown in a message.
[[nodiscard]] std::string shownName(std::string_view name);

// Warnings of one kind reported in full; the rest are counted in one summary.
inline constexpr std::size_t kWarningsOfAKind = 100;

[[nodiscard]] std::string describeFound(const Token& token);

[[nodiscard]] bool isHexadecimal(std::string_view text);

// A token that is meant as a number, right or wrong: it starts like one, or it
// is one of the spellings (nan, inf, infinity) that from_chars accepts.
[[nodiscard]] bool looksNumeric(const Token& token);

struct Fault {
  Place at;
  std::string message;
};

// What the duplicate passes need of an accepted definition, kept small as
// there is one per definition of the file.
struct AcceptedDefinition {
  std::size_t name_offset = 0;
  std::size_t code_offset = 0;
  std::int64_t name_line = 0;
  std::int64_t code_line = 0;
};

// A code and the index of its definition, sorted to find duplicate codes
// (only when the codes of the file are not ascending, which rules them out).
struct KeyedIndex {
  std::uint64_t key = 0;
  std::uint32_t index = 0;
  bool operator<(const KeyedIndex& other) const {
    return key != other.key ? key < other.key : index < other.index;
  }
};

inline constexpr std::uint32_t kEmptySlot = std::numeric_limits<std::uint32_t>::max();

}  // namespace bulgekit
