// readCatalogue(): the reader of the catalogue format (bulgekit/format.h, docs/format.md).
#include "bulgekit/format.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "bulgekit/embedded.h"
#include "format_reader.h"

namespace bulgekit {

namespace {

class Reader {
 public:
  // `source` holds the bytes of `text` when the caller shares them; otherwise
  // the reader keeps a copy (Catalogue::source).
  Reader(std::string_view text, std::shared_ptr<const std::string> source)
      : text_(text), source_(std::move(source)) {
    if (text_.substr(0, kUtf8Bom.size()) == kUtf8Bom) {
      text_start_ = kUtf8Bom.size();  // the BOM is not a column
      pos_ = text_start_;
      line_start_ = text_start_;
    }
  }

  ReadResult run() {
    result_.catalogue.source =
        source_ ? std::move(source_) : std::make_shared<const std::string>(text_);
    if (Token first = peek(); !first.atEnd() && !first.is(kBulgeKeyword)) {
      skip(first.at,
           Fault{first.at, "text before the first 'bulge:' belongs to no bulge definition"},
           std::nullopt, std::nullopt);
    }
    while (!peek().atEnd()) readDefinition();
    warnDuplicateNames();
    reassignDuplicateCodes();
    // Duplicate-code warnings are found last but belong where their code stands.
    std::stable_sort(result_.diagnostics.begin(), result_.diagnostics.end(),
                     [](const Diagnostic& a, const Diagnostic& b) { return a.offset < b.offset; });
    return std::move(result_);
  }

 private:
  // --- scanning ---------------------------------------------------------------

  void skipWhitespace() {
    // The usual separator is a single blank before a token: settled without the loop.
    if (pos_ + 1 < text_.size() && text_[pos_] == ' ' && !isSpace(text_[pos_ + 1])) {
      ++pos_;
      return;
    }
    skipBlanks(text_, pos_, line_start_, line_);
  }

  Place here() const { return Place{pos_, line_start_, line_}; }

  // The place of `offset` on `line`, for the few diagnostics made after the scan has moved on.
  Place placeAt(std::size_t offset, std::int64_t line) const {
    std::size_t line_start = offset;
    while (line_start > text_start_ && text_[line_start - 1] != '\n') --line_start;
    return Place{offset, line_start, line};
  }

  // The next token, without consuming it. A token that starts with a double
  // quote runs to the next double quote on the same line, so that a name may
  // hold spaces; any other token runs to the next whitespace.
  Token peek() {
    skipWhitespace();
    Token token;
    token.at = here();
    if (pos_ == text_.size()) return token;
    std::size_t end = pos_;
    if (text_[pos_] == '"') {
      token.quoted = true;
      ++end;
      while (end < text_.size() && text_[end] != '"' && text_[end] != '\n') ++end;
      if (end < text_.size() && text_[end] == '"') {
        ++end;
      } else {
        token.unterminated = true;
      }
    } else {
      end = tokenEnd(text_.data(), text_.size(), pos_);
    }
    token.text = text_.substr(pos_, end - pos_);
    return token;
  }

  // Tokens never hold a line break, so consuming one leaves the line as it is.
  void consume(const Token& token) { pos_ = token.end(); }

  // --- diagnostics ------------------------------------------------------------

  static Diagnostic diagnosticAt(const Place& at, Severity severity, std::string message,
                                 const std::optional<std::string>& name,
                                 std::optional<std::int32_t> code) {
    Diagnostic d;
    d.severity = severity;
    d.line = at.line;
    d.column = columnOf(at.offset, at.line_start);
    d.offset = at.offset;
    d.message = std::move(message);
    d.bulge = name;
    d.code = code;
    return d;
  }

  // Drops the definition that began at `start`: one error for its first fault,
  // then on to the next `bulge:`, keeping the text so a save can write it back.
  void skip(const Place& start, Fault fault, const std::optional<std::string>& name,
            std::optional<std::int32_t> code) {
    Diagnostic reason =
        diagnosticAt(fault.at, Severity::kError, std::move(fault.message), name, code);
    result_.diagnostics.push_back(reason);
    for (Token token = peek(); !token.atEnd() && !token.is(kBulgeKeyword); token = peek()) {
      consume(token);
    }
    const SourceSpan span = spanFrom(start);
    result_.catalogue.skipped.push_back(SkippedText{
        result_.catalogue.definitions.size(), std::string(text_.substr(span.offset, span.size)),
        std::move(reason), code, span});
  }

  // From `start` to the last byte before pos_ that is not a blank or a line break.
  SourceSpan spanFrom(const Place& start) const {
    std::size_t end = pos_;
    while (end > start.offset && isSpace(text_[end - 1])) --end;
    return SourceSpan{start.offset, end - start.offset, start.line};
  }

  // What to say when a token is none of the things that may stand where it is.
  static Fault unexpected(const Token& token, std::string_view expected) {
    if (token.atEnd()) {
      return {token.at, fmt::format("unexpected end of the file; expected {}", expected)};
    }
    const bool is_keyword =
        token.is(kBulgeKeyword) || token.is(kCodeKeyword) || token.is(kAngleKeyword);
    if (!token.quoted && !is_keyword) {
      for (std::string_view word : {kBulgeKeyword, kCodeKeyword, kAngleKeyword}) {
        if (token.text.starts_with(word)) {
          return {token.at, fmt::format("expected {}, found {}; a keyword is followed by a space",
                                        expected, showText(token.text))};
        }
      }
      if (token.text.back() == ':') {
        return {token.at, fmt::format("unknown keyword {}; the keywords are 'bulge:', 'code:' and "
                                      "'angle:', in lower case",
                                      showText(token.text))};
      }
    }
    return {token.at, fmt::format("expected {}, found {}", expected, showText(token.text))};
  }

  // Why a token meant as a number is not one; `what` is "a number" or "an integer code" etc.
  static std::string badNumber(const Token& token, std::string_view what) {
    if (isHexadecimal(token.text)) {
      return fmt::format("expected {}, found {}; numbers are decimal, not hexadecimal", what,
                         showText(token.text));
    }
    if (token.text.front() == '+') {
      return fmt::format("expected {}, found {}; a number has no leading '+'", what,
                         showText(token.text));
    }
    return fmt::format("expected {}, found {}", what, showText(token.text));
  }

  // A code or an angle. Returned wide so that the range check can name values
  // beyond 32 bits, with the place of the token; nullopt with `fault` set when
  // the token is not an integer.
  std::optional<std::int64_t> readInteger(std::string_view what, Place& at, Fault& fault) {
    const Token token = peek();
    at = token.at;
    std::int64_t value = 0;
    const char* end = token.text.data() + token.text.size();
    const auto [ptr, ec] = std::from_chars(token.text.data(), end, value);
    if (ec == std::errc() && ptr == end && !token.atEnd()) {
      consume(token);
      return value;
    }
    const std::string expected = fmt::format("an integer {}", what);
    if (!looksNumeric(token)) {
      fault = unexpected(token, expected);
    } else if (ec == std::errc::result_out_of_range && ptr == end) {
      // Every digit read but too many of them: the same words as checkCode() and checkAngle().
      fault = {token.at, what == "code" ? fmt::format("bulge code {} is out of range; a code is an "
                                                      "integer from 0 to {}",
                                                      shortened(token.text), kMaxCode)
                                        : fmt::format("angle {} is out of range; an angle is an "
                                                      "integer from 0 to 360",
                                                      shortened(token.text))};
    } else {
      fault = {token.at, badNumber(token, expected)};
    }
    return std::nullopt;
  }

  // The keypoint number at `token`, which readWholeNumber() refused: say why.
  static Fault badKeypointNumber(const Token& token) {
    double value = 0;
    const char* end = token.text.data() + token.text.size();
    const auto [ptr, ec] = std::from_chars(token.text.data(), end, value);
    if (ec == std::errc() && ptr == end) {
      return {token.at, fmt::format("{} is not a finite number; keypoint values are finite decimal "
                                    "numbers",
                                    showText(token.text))};
    }
    if (ec == std::errc::result_out_of_range && ptr == end) {
      return {token.at, fmt::format("{} is out of the range of a double", showText(token.text))};
    }
    return {token.at, badNumber(token, "a decimal number")};
  }

  // --- definitions ------------------------------------------------------------

  void readDefinition() {
    const Token start = peek();  // `bulge:`, as run() and skip() leave it
    consume(start);
    std::optional<std::string> name;
    std::optional<std::int32_t> code;
    auto fail = [&](Fault fault) {
      if (code) skipped_codes_.push_back(*code);
      skip(start.at, std::move(fault), name, code);
    };

    const Token name_token = peek();
    if (!name_token.quoted) {
      return fail(unexpected(name_token, "a bulge name in double quotes after 'bulge:'"));
    }
    if (name_token.unterminated) {
      return fail({name_token.at, "bulge name has no closing double quote on its line"});
    }
    const std::string_view raw_name = name_token.text.substr(1, name_token.text.size() - 2);
    if (const Status broken = checkName(raw_name); !broken.ok())
      return fail({nameFaultPlace(name_token, raw_name), std::string(broken.message())});
    consume(name_token);
    name = std::string(raw_name);
    if (pos_ < text_.size() && !isSpace(text_[pos_])) {
      const Token glued = peek();
      return fail({glued.at, fmt::format("the bulge name's closing double quote must be followed "
                                         "by a space, found {}",
                                         showText(glued.text))});
    }

    const Token code_keyword = peek();
    if (!code_keyword.is(kCodeKeyword))
      return fail(unexpected(code_keyword, "'code:' after the bulge name"));
    consume(code_keyword);
    Fault fault;
    Place code_at;
    const std::optional<std::int64_t> wide_code = readInteger("code", code_at, fault);
    if (!wide_code) return fail(std::move(fault));
    if (const Status broken = checkCode(*wide_code); !broken.ok())
      return fail({code_at, std::string(broken.message())});
    code = static_cast<std::int32_t>(*wide_code);
    max_code_read_ = std::max(max_code_read_, *code);

    sections_.clear();
    angles_.clear();
    Token next = peek();
    if (!next.is(kAngleKeyword)) {
      if (next.is(kBulgeKeyword)) {
        return fail(
            {start.at, "bulge has no section; it needs at least one 'angle:' with two keypoints"});
      }
      if (looksNumeric(next)) {
        return fail({next.at, "keypoint before any 'angle:'; a section starts with 'angle: N'"});
      }
      return fail(unexpected(next, "'angle:' to start a section"));
    }
    while (next.is(kAngleKeyword)) {
      const Place angle_keyword_at = next.at;
      consume(next);
      Place angle_at;
      const std::optional<std::int64_t> angle = readInteger("angle", angle_at, fault);
      if (!angle) return fail(std::move(fault));
      if (const Status broken = checkAngle(*angle); !broken.ok())
        return fail({angle_at, std::string(broken.message())});
      if (const Status broken = checkSectionAngle(static_cast<int>(*angle), angles_); !broken.ok())
        return fail({angle_at, std::string(broken.message())});
      angles_.push_back(static_cast<int>(*angle));

      if (auto section_fault = readKeypoints(next)) return fail(std::move(*section_fault));
      if (!next.atEnd() && !next.is(kAngleKeyword) && !next.is(kBulgeKeyword)) {
        return fail(unexpected(next, keypoints_.size() < 2 ? "a keypoint (p x y)"
                                                           : "a keypoint, 'angle:' or 'bulge:'"));
      }
      Section section;
      section.angle = static_cast<int>(*angle);
      section.keypoints.assign(keypoints_.begin(), keypoints_.end());
      if (section.keypoints.size() < 2) {
        if (const Status broken = checkSection(section); !broken.ok())
          return fail({angle_keyword_at, std::string(broken.message())});
      }
      sections_.push_back(std::move(section));
    }
    if (!next.atEnd() && !next.is(kBulgeKeyword)) {
      return fail(unexpected(next, "a keypoint, 'angle:' or 'bulge:'"));
    }

    Definition definition;
    definition.name = std::move(*name);
    definition.code = *code;
    definition.sections.assign(std::make_move_iterator(sections_.begin()),
                               std::make_move_iterator(sections_.end()));
    definition.source = spanFrom(start.at);
    accept(std::move(definition), name_token.at, code_at);
  }

  // The name's first faulty byte, or its opening quote when the fault is its length.
  static Place nameFaultPlace(const Token& name_token, std::string_view raw_name) {
    Place at = name_token.at;
    for (std::size_t i = 0; i < raw_name.size(); ++i) {
      const auto byte = static_cast<unsigned char>(raw_name[i]);
      if (byte < 32 || byte > 126) {
        if (raw_name.size() <= kMaxNameLength) at.offset += 1 + i;
        break;
      }
    }
    return at;
  }

  // Reads the keypoints of one section into keypoints_, up to the first token
  // that is not a number, which is left in `next`. Returns the fault of a bad keypoint.
  std::optional<Fault> readKeypoints(Token& next) {
    keypoints_.clear();
    readPlainKeypoints();
    // The exact path, from the first keypoint the plain path did not take:
    // it names the first fault or finds where the section ends.
    double previous_p = keypoints_.empty() ? 0 : keypoints_.back().p;  // 0: the first p's bound
    for (;;) {
      double values[3];
      skipWhitespace();
      const Place first_at = here();
      for (int i = 0; i < 3; ++i) {
        if (i > 0) skipWhitespace();
        if (readWholeNumber(text_, pos_, values[i])) {
          // p is checked before x and y are read, so that the first fault is named.
          if (i == 0 && !pFollows(values[0], previous_p)) {
            const std::optional<double> before =
                keypoints_.empty() ? std::nullopt : std::optional<double>(previous_p);
            if (const Status broken = checkKeypointP(values[0], before); !broken.ok())
              return Fault{first_at, std::string(broken.message())};
          }
          continue;
        }
        next = peek();
        // A section usually ends at a keyword; only other tokens need the
        // second look that tells a bad number from the end of the section.
        const bool keyword = next.is(kAngleKeyword) || next.is(kBulgeKeyword);
        if (!keyword && looksNumeric(next)) return badKeypointNumber(next);
        if (i == 0) return std::nullopt;  // the section ends here
        const std::size_t numbers = keypoints_.size() * 3 + static_cast<std::size_t>(i);
        return Fault{first_at, fmt::format("incomplete keypoint: found {} of its 3 numbers (p x y) "
                                           "before {}; the section holds {} numbers, not a "
                                           "multiple of 3",
                                           i, describeFound(next), numbers)};
      }
      previous_p = values[0];
      keypoints_.push_back(Keypoint{values[0], values[1], values[2]});
    }
  }

  // The keypoints of a section as nearly every file writes them: three whole,
  // finite numbers each, blanks and line breaks between, p rising within
  // [0, 1]. The scan state lives in locals, which the compiler keeps in
  // registers across the conversions, where members would go through memory
  // at every step. Stops at the start of the first keypoint that is anything
  // else, with the members back in step, for readKeypoints() to read again.
  void readPlainKeypoints() {
    std::size_t pos = pos_;
    std::size_t line_start = line_start_;
    std::int64_t line = line_;
    const auto skip = [&] { skipBlanks(text_, pos, line_start, line); };
    double previous_p = 0;
    for (;;) {
      skip();
      pos_ = pos;
      line_start_ = line_start;
      line_ = line;
      double values[3];
      int read = 0;
      for (; read < 3; ++read) {
        if (read > 0) skip();
        if (!readWholeNumber(text_, pos, values[read])) break;
      }
      if (read < 3 || !pFollows(values[0], previous_p)) return;
      previous_p = values[0];
      keypoints_.push_back(Keypoint{values[0], values[1], values[2]});
    }
  }

  void accept(Definition definition, const Place& name_at, const Place& code_at) {
    std::vector<Definition>& definitions = result_.catalogue.definitions;
    if (!definitions.empty() && definition.code <= definitions.back().code)
      codes_ascending_ = false;
    accepted_.push_back({name_at.offset, code_at.offset, name_at.line, code_at.line});
    // Hashed now, while the name is still in the cache.
    name_hashes_.push_back(std::hash<std::string_view>{}(definition.name));
    definitions.push_back(std::move(definition));
  }

  // Duplicate names are allowed, with a warning on each later one naming the
  // first. The first of each name goes into an open-addressing table keyed by
  // the hash taken in accept(); a table of twice the definitions, probed once
  // per definition while it stays in cache, costs less than sorting them.
  void warnDuplicateNames() {
    const std::vector<Definition>& definitions = result_.catalogue.definitions;
    const std::size_t count = definitions.size();
    if (count < 2) return;
    const std::size_t mask = std::bit_ceil(2 * count) - 1;
    std::vector<std::uint32_t> table(mask + 1, kEmptySlot);
    WarningCap cap;
    for (std::uint32_t i = 0; i < count; ++i) {
      const std::uint64_t hash = name_hashes_[i];
      for (std::size_t slot = hash & mask;; slot = (slot + 1) & mask) {
        const std::uint32_t first = table[slot];
        if (first == kEmptySlot) {
          table[slot] = i;
          break;
        }
        if (name_hashes_[first] != hash || definitions[first].name != definitions[i].name) {
          continue;
        }
        const Definition& later = definitions[i];
        const AcceptedDefinition& again = accepted_[i];
        if (cap.take(again.name_offset, again.name_line)) {
          result_.diagnostics.push_back(
              diagnosticAt(placeAt(again.name_offset, again.name_line), Severity::kWarning,
                           fmt::format("bulge name \"{}\" is also used by the bulge at line {}",
                                       shownName(later.name), accepted_[first].name_line),
                           later.name, later.code));
        }
        break;
      }
    }
    summarize(cap, "bulge names used more than once");
  }

  // Counts the warnings of one kind, so that only the first kWarningsOfAKind are made.
  struct WarningCap {
    std::size_t count = 0;
    std::size_t first_unreported_offset = 0;
    std::int64_t first_unreported_line = 0;

    // Whether the next warning is reported; if not, where the summary goes.
    bool take(std::size_t offset, std::int64_t line) {
      if (count++ < kWarningsOfAKind) return true;
      if (count == kWarningsOfAKind + 1) {
        first_unreported_offset = offset;
        first_unreported_line = line;
      }
      return false;
    }
  };

  // One warning for those a cap held back, where the first of them stands.
  void summarize(const WarningCap& cap, std::string_view what) {
    if (cap.count <= kWarningsOfAKind) return;
    result_.diagnostics.push_back(diagnosticAt(
        placeAt(cap.first_unreported_offset, cap.first_unreported_line), Severity::kWarning,
        fmt::format("{} more warnings of {} from here on are not shown (only the "
                    "first {} are)",
                    cap.count - kWarningsOfAKind, what, kWarningsOfAKind),
        std::nullopt, std::nullopt));
  }

  // docs/format.md, "Duplicates": a later duplicate keeps its place and takes the smallest code
  // above every code read in the file (skipped definitions included), so that
  // no later definition can clash with it; past 2^31 - 1, the smallest code no
  // definition of the file names. Only accepted definitions hold a code: a
  // skipped one is not in the Lister, so a joint naming its code meets the
  // accepted one.
  void reassignDuplicateCodes() {
    std::vector<Definition>& definitions = result_.catalogue.definitions;
    if (codes_ascending_) return;  // the common case: no two codes can be equal
    std::vector<KeyedIndex> keys(definitions.size());
    for (std::size_t i = 0; i < definitions.size(); ++i) {
      keys[i] = {static_cast<std::uint64_t>(definitions[i].code), static_cast<std::uint32_t>(i)};
    }
    std::sort(keys.begin(), keys.end());
    std::vector<std::pair<std::size_t, std::size_t>> duplicates;  // (later, first holder)
    for (std::size_t i = 1, first = 0; i < keys.size(); ++i) {
      if (keys[i].key != keys[first].key) {
        first = i;
      } else {
        duplicates.emplace_back(keys[i].index, keys[first].index);
      }
    }
    if (duplicates.empty()) return;
    // The new codes go out in file order.
    std::sort(duplicates.begin(), duplicates.end());
    std::int64_t next = static_cast<std::int64_t>(max_code_read_) + 1;
    std::vector<std::int32_t> used;  // sorted, built only when the codes above are gone
    std::size_t used_index = 0;
    std::int64_t candidate = 0;
    WarningCap cap;
    for (const auto& [i, holder] : duplicates) {
      Definition& definition = definitions[i];
      std::optional<std::int64_t> new_code;
      if (next <= kMaxCode) {
        new_code = next++;
      } else {
        if (used.empty()) {
          used = skipped_codes_;
          for (const Definition& d : definitions) used.push_back(d.code);
          std::sort(used.begin(), used.end());
          used.erase(std::unique(used.begin(), used.end()), used.end());
        }
        while (used_index < used.size() && used[used_index] < candidate) ++used_index;
        while (used_index < used.size() && used[used_index] == candidate) {
          ++candidate;
          ++used_index;
        }
        if (candidate <= kMaxCode) new_code = candidate++;
      }
      if (cap.take(accepted_[i].code_offset, accepted_[i].code_line)) {
        const std::string holder_text =
            fmt::format("bulge code {} is already used by \"{}\" (line {})", definition.code,
                        shownName(definitions[holder].name), accepted_[holder].name_line);
        result_.diagnostics.push_back(diagnosticAt(
            placeAt(accepted_[i].code_offset, accepted_[i].code_line), Severity::kWarning,
            new_code ? fmt::format("{}; \"{}\" gets the new code {}", holder_text,
                                   shownName(definition.name), *new_code)
                     : fmt::format("{}; no code is left for \"{}\"", holder_text,
                                   shownName(definition.name)),
            definition.name, definition.code));
      }
      if (new_code) definition.code = static_cast<std::int32_t>(*new_code);
    }
    summarize(cap, "bulge codes used more than once");
  }

  std::string_view text_;
  std::shared_ptr<const std::string> source_;
  std::size_t text_start_ = 0;  // after the BOM
  std::size_t pos_ = 0;
  std::size_t line_start_ = 0;
  std::int64_t line_ = 1;

  ReadResult result_;
  std::int32_t max_code_read_ = 0;            // of every definition whose code was read
  std::vector<std::int32_t> skipped_codes_;   // read in definitions that were then skipped
  std::vector<AcceptedDefinition> accepted_;  // one per definition, in step
  std::vector<std::uint64_t> name_hashes_;    // of each definition's name, in step
  bool codes_ascending_ = true;
  // Reused from one definition to the next, so that each section costs one exact allocation.
  std::vector<Keypoint> keypoints_;
  std::vector<Section> sections_;
  std::vector<int> angles_;
};

}  // namespace

ReadResult readCatalogue(std::string_view text) {
  return Reader(text, nullptr).run();
}

ReadResult readCatalogue(std::shared_ptr<const std::string> text) {
  if (!text) text = std::make_shared<const std::string>();
  const std::string_view view = *text;
  return Reader(view, std::move(text)).run();
}

std::string_view defaultCatalogueText() {
  const EmbeddedFile* file = findEmbedded(dataFiles(), "bulge_types");
  return file ? file->data : std::string_view();
}

}  // namespace bulgekit
