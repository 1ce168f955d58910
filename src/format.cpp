#include "bulgekit/format.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <unordered_map>

#include <fmt/format.h>

#include "bulgekit/embedded.h"

namespace bulgekit {

namespace {

constexpr std::string_view kBulgeKeyword = "bulge:";
constexpr std::string_view kCodeKeyword = "code:";
constexpr std::string_view kAngleKeyword = "angle:";
constexpr std::string_view kUtf8Bom = "\xEF\xBB\xBF";

struct Token {
  std::string_view text;  // empty only at the end of the text
  std::size_t offset = 0;
  int line = 1;
  int column = 1;
  bool quoted = false;        // began with a double quote
  bool unterminated = false;  // a quote with no closing quote on its line

  [[nodiscard]] bool atEnd() const { return text.empty(); }
  [[nodiscard]] bool is(std::string_view keyword) const { return !quoted && text == keyword; }
};

// Splits the text into whitespace-separated tokens. A token that starts with a
// double quote runs to the next double quote on the same line, so that a name
// may hold spaces; line and column are tracked here and nowhere else.
class Lexer {
 public:
  explicit Lexer(std::string_view text) : text_(text) {
    if (text_.substr(0, kUtf8Bom.size()) == kUtf8Bom) {
      pos_ = kUtf8Bom.size();
      line_start_ = pos_;  // the BOM is not a column
    }
  }

  Token next() {
    skipWhitespace();
    Token token;
    token.offset = pos_;
    token.line = line_;
    token.column = static_cast<int>(pos_ - line_start_) + 1;
    if (pos_ == text_.size()) return token;
    const std::size_t start = pos_;
    if (text_[pos_] == '"') {
      token.quoted = true;
      std::size_t end = start + 1;
      while (end < text_.size() && text_[end] != '"' && text_[end] != '\n') ++end;
      if (end < text_.size() && text_[end] == '"') {
        pos_ = end + 1;
      } else {
        token.unterminated = true;
        pos_ = end;
      }
    } else {
      while (pos_ < text_.size() && !isSpace(text_[pos_])) ++pos_;
    }
    token.text = text_.substr(start, pos_ - start);
    return token;
  }

  [[nodiscard]] std::size_t size() const { return text_.size(); }

 private:
  static bool isSpace(char c) { return c == ' ' || c == '\n' || c == '\t' || c == '\r'; }

  void skipWhitespace() {
    while (pos_ < text_.size()) {
      const char c = text_[pos_];
      if (c == '\n') {
        ++line_;
        line_start_ = ++pos_;
      } else if (c == ' ' || c == '\t' || c == '\r') {
        ++pos_;
      } else {
        break;
      }
    }
  }

  std::string_view text_;
  std::size_t pos_ = 0;
  std::size_t line_start_ = 0;
  int line_ = 1;
};

// A token shown in a message: cut short so that a stray megabyte stays readable.
std::string quoteToken(const Token& token) {
  constexpr std::size_t kShown = 40;
  if (token.text.size() <= kShown) return fmt::format("'{}'", token.text);
  return fmt::format("'{}...'", token.text.substr(0, kShown));
}

std::string describeFound(const Token& token) {
  if (token.atEnd()) return "the end of the file";
  return quoteToken(token);
}

bool looksNumeric(std::string_view text) {
  if (text.empty()) return false;
  const char c = text.front();
  if ((c >= '0' && c <= '9') || c == '-' || c == '+' || c == '.') return true;
  // nan and inf are numbers to a C library; name them as such in the error.
  const auto lower = [](char ch) { return static_cast<char>(ch | 0x20); };
  return text.size() >= 3 && ((lower(text[0]) == 'n' && lower(text[1]) == 'a' && lower(text[2]) == 'n') ||
                              (lower(text[0]) == 'i' && lower(text[1]) == 'n' && lower(text[2]) == 'f'));
}

struct Fault {
  Token at;
  std::string message;
};

struct AcceptedDefinition {
  std::size_t index = 0;  // in the catalogue
  Token name_token;
  Token code_token;
};

class Reader {
 public:
  explicit Reader(std::string_view text) : text_(text), lexer_(text) { advance(); }

  ReadResult run() {
    if (!token_.atEnd() && !token_.is(kBulgeKeyword)) {
      const Token start = token_;
      skip(start, Fault{start, "text before the first 'bulge:' belongs to no bulge definition"},
           std::nullopt, std::nullopt);
    }
    while (!token_.atEnd()) readDefinition();
    reassignDuplicateCodes();
    std::stable_sort(result_.diagnostics.begin(), result_.diagnostics.end(),
                     [](const Diagnostic& a, const Diagnostic& b) { return a.offset < b.offset; });
    return std::move(result_);
  }

 private:
  void advance() { token_ = lexer_.next(); }

  Diagnostic diagnosticAt(const Token& at, Severity severity, std::string message,
                          const std::optional<std::string>& name,
                          std::optional<std::int32_t> code) const {
    Diagnostic d;
    d.severity = severity;
    d.line = at.line;
    d.column = at.column;
    d.offset = at.offset;
    d.message = std::move(message);
    d.bulge = name;
    d.code = code;
    return d;
  }

  // Drops the definition that began at `start`: one error for its first fault,
  // then on to the next `bulge:`, keeping the text so a save can write it back.
  void skip(const Token& start, Fault fault, const std::optional<std::string>& name,
            std::optional<std::int32_t> code) {
    Diagnostic reason = diagnosticAt(fault.at, Severity::kError, std::move(fault.message), name, code);
    result_.diagnostics.push_back(reason);
    while (!token_.atEnd() && !token_.is(kBulgeKeyword)) advance();
    std::size_t end = token_.atEnd() ? text_.size() : token_.offset;
    while (end > start.offset && (text_[end - 1] == ' ' || text_[end - 1] == '\n' ||
                                  text_[end - 1] == '\t' || text_[end - 1] == '\r')) {
      --end;
    }
    result_.catalogue.skipped.push_back(SkippedText{result_.catalogue.definitions.size(),
                                                    std::string(text_.substr(start.offset, end - start.offset)),
                                                    std::move(reason)});
  }

  // Reads an integer after `keyword`. The value is returned wide so that the
  // range check can name values beyond 32 bits.
  std::optional<std::int64_t> readInteger(std::string_view what, Fault& fault) {
    const std::string_view text = token_.text;
    std::int64_t value = 0;
    const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (token_.atEnd()) {
      fault = {token_, fmt::format("unexpected end of the file; expected an integer {}", what)};
    } else if (ec == std::errc::result_out_of_range && ptr == text.data() + text.size()) {
      fault = {token_, fmt::format("{} {} is far out of range", what, text)};
    } else if (token_.quoted || ec != std::errc() || ptr != text.data() + text.size()) {
      fault = {token_, fmt::format("expected an integer {}, found {}", what, quoteToken(token_))};
    } else {
      return value;
    }
    return std::nullopt;
  }

  std::optional<double> readNumber(Fault& fault) {
    const std::string_view text = token_.text;
    double value = 0;
    const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (ec == std::errc() && ptr == text.data() + text.size()) {
      if (std::isfinite(value)) return value;
      fault = {token_, fmt::format("{} is not a finite number", quoteToken(token_))};
    } else if (ec == std::errc::result_out_of_range) {
      fault = {token_, fmt::format("{} is out of the range of a double", quoteToken(token_))};
    } else {
      fault = {token_, fmt::format("{} is not a decimal number", quoteToken(token_))};
    }
    return std::nullopt;
  }

  // What to say when a definition's next token is none of the things that may follow.
  Fault unexpected(std::string_view expected) const {
    if (token_.atEnd()) return {token_, fmt::format("unexpected end of the file; expected {}", expected)};
    if (!token_.quoted && token_.text.back() == ':' && !token_.is(kBulgeKeyword) &&
        !token_.is(kCodeKeyword) && !token_.is(kAngleKeyword)) {
      return {token_, fmt::format("unknown keyword {}; the keywords are 'bulge:', 'code:' and "
                                  "'angle:', in lower case",
                                  quoteToken(token_))};
    }
    return {token_, fmt::format("expected {}, found {}", expected, quoteToken(token_))};
  }

  void readDefinition() {
    const Token start = token_;
    std::optional<std::string> name;
    std::optional<std::int32_t> code;
    auto fail = [&](Fault fault) { skip(start, std::move(fault), name, code); };
    advance();

    if (!token_.quoted) return fail(unexpected("a bulge name in double quotes after 'bulge:'"));
    if (token_.unterminated) return fail({token_, "bulge name has no closing double quote on its line"});
    const Token name_token = token_;
    const std::string_view raw_name = token_.text.substr(1, token_.text.size() - 2);
    if (auto error = checkName(raw_name)) return fail({token_, *error});
    name = std::string(raw_name);
    advance();

    if (!token_.is(kCodeKeyword)) return fail(unexpected("'code:' after the bulge name"));
    advance();
    const Token code_token = token_;
    Fault fault;
    const std::optional<std::int64_t> wide_code = readInteger("code", fault);
    if (!wide_code) return fail(std::move(fault));
    if (auto error = checkCode(*wide_code)) return fail({token_, *error});
    code = static_cast<std::int32_t>(*wide_code);
    codes_read_.push_back(*code);
    advance();

    Definition definition;
    definition.name = *name;
    definition.code = *code;
    std::vector<int> angles;
    if (!token_.is(kAngleKeyword)) {
      if (token_.atEnd() || token_.is(kBulgeKeyword)) {
        return fail({start, "bulge has no section; it needs at least one 'angle:' with two keypoints"});
      }
      if (looksNumeric(token_.text)) {
        return fail({token_, "keypoint before any 'angle:'; a section starts with 'angle: N'"});
      }
      return fail(unexpected("'angle:' to start a section"));
    }
    while (token_.is(kAngleKeyword)) {
      const Token angle_token = token_;
      advance();
      const std::optional<std::int64_t> angle = readInteger("angle", fault);
      if (!angle) return fail(std::move(fault));
      if (auto error = checkAngle(*angle)) return fail({token_, *error});
      if (auto error = checkSectionAngle(static_cast<int>(*angle), angles)) {
        return fail({token_, *error});
      }
      angles.push_back(static_cast<int>(*angle));
      advance();

      Section section;
      section.angle = static_cast<int>(*angle);
      std::optional<double> previous_p;
      while (!token_.atEnd() && !token_.quoted && looksNumeric(token_.text)) {
        const Token keypoint_token = token_;
        double values[3];
        for (int i = 0; i < 3; ++i) {
          if (token_.atEnd() || token_.quoted || !looksNumeric(token_.text)) {
            return fail({keypoint_token,
                         fmt::format("incomplete keypoint: found {} of its 3 numbers (p x y) before {}",
                                     i, describeFound(token_))});
          }
          const std::optional<double> value = readNumber(fault);
          if (!value) return fail(std::move(fault));
          values[i] = *value;
          advance();
        }
        if (auto error = checkKeypointP(values[0], previous_p)) return fail({keypoint_token, *error});
        previous_p = values[0];
        section.keypoints.push_back(Keypoint{values[0], values[1], values[2]});
      }
      if (section.keypoints.size() < 2) {
        if (auto error = checkSection(section)) return fail({angle_token, *error});
      }
      definition.sections.push_back(std::move(section));
    }
    if (!token_.atEnd() && !token_.is(kBulgeKeyword)) {
      return fail(unexpected("a keypoint, 'angle:' or 'bulge:'"));
    }
    accept(std::move(definition), name_token, code_token);
  }

  void accept(Definition definition, const Token& name_token, const Token& code_token) {
    const auto [it, inserted] = names_.try_emplace(definition.name, name_token.line);
    if (!inserted) {
      result_.diagnostics.push_back(diagnosticAt(
          name_token, Severity::kWarning,
          fmt::format("bulge name \"{}\" is also used by the bulge at line {}", definition.name,
                      it->second),
          definition.name, definition.code));
    }
    accepted_.push_back({result_.catalogue.definitions.size(), name_token, code_token});
    result_.catalogue.definitions.push_back(std::move(definition));
  }

  // DESIGN §2: a later duplicate keeps its place and takes the smallest code
  // above every code read in the file, so no later definition can clash with it.
  void reassignDuplicateCodes() {
    std::unordered_map<std::int32_t, std::size_t> owner;  // code -> index of the accepted holder
    owner.reserve(accepted_.size());
    std::vector<std::size_t> duplicates;
    for (std::size_t i = 0; i < accepted_.size(); ++i) {
      const Definition& definition = result_.catalogue.definitions[accepted_[i].index];
      if (!owner.try_emplace(definition.code, i).second) duplicates.push_back(i);
    }
    if (duplicates.empty()) return;
    std::int64_t next = static_cast<std::int64_t>(*std::max_element(codes_read_.begin(), codes_read_.end())) + 1;
    std::int64_t lowest_unused = 0;
    for (std::size_t i : duplicates) {
      Definition& definition = result_.catalogue.definitions[accepted_[i].index];
      std::int64_t new_code = 0;
      if (next <= kMaxCode) {
        new_code = next++;
      } else {
        while (lowest_unused <= kMaxCode && owner.count(static_cast<std::int32_t>(lowest_unused))) {
          ++lowest_unused;
        }
        if (lowest_unused > kMaxCode) continue;  // every code is taken: the duplicate stays
        new_code = lowest_unused;
      }
      const Definition& holder = result_.catalogue.definitions[accepted_[owner[definition.code]].index];
      result_.diagnostics.push_back(diagnosticAt(
          accepted_[i].code_token, Severity::kWarning,
          fmt::format("bulge code {} is already used by \"{}\" (line {}); \"{}\" gets the new code {}",
                      definition.code, holder.name, accepted_[owner[definition.code]].name_token.line,
                      definition.name, new_code),
          definition.name, definition.code));
      definition.code = static_cast<std::int32_t>(new_code);
      owner.emplace(definition.code, i);
    }
  }

  std::string_view text_;
  Lexer lexer_;
  Token token_;
  ReadResult result_;
  std::vector<std::int32_t> codes_read_;
  std::vector<AcceptedDefinition> accepted_;
  std::unordered_map<std::string, int> names_;  // name -> line of its first bulge
};

void appendDefinition(std::string& out, const Definition& definition) {
  out += "bulge: \"";
  out += definition.name;
  out += "\" code: ";
  out += std::to_string(definition.code);
  out += '\n';
  for (std::size_t s = 0; s < definition.sections.size(); ++s) {
    const Section& section = definition.sections[s];
    if (s > 0) out += '\n';
    out += "angle: ";
    out += std::to_string(section.angle);
    out += '\n';
    for (const Keypoint& k : section.keypoints) {
      out += formatNumber(k.p);
      out += ' ';
      out += formatNumber(k.x);
      out += ' ';
      out += formatNumber(k.y);
      out += '\n';
    }
  }
}

}  // namespace

ReadResult readCatalogue(std::string_view text) { return Reader(text).run(); }

std::string formatNumber(double value) {
  // Large enough for %.6f of the largest double (309 digits and the fraction).
  char buffer[400];
  const int length = std::snprintf(buffer, sizeof buffer, "%.6f", value);
  double back = 0;
  const auto [ptr, ec] = std::from_chars(buffer, buffer + length, back);
  if (ec == std::errc() && back == value && std::signbit(back) == std::signbit(value)) {
    return std::string(buffer, static_cast<std::size_t>(length));
  }
  const auto shortest = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, shortest.ptr);
}

std::string writeDefinition(const Definition& definition) {
  std::string out;
  appendDefinition(out, definition);
  return out;
}

std::string writeCatalogue(const Catalogue& catalogue) {
  std::string out;
  auto separate = [&out] {
    if (!out.empty()) out += '\n';
  };
  std::size_t next_skipped = 0;
  auto flushSkipped = [&](std::size_t up_to_index) {
    while (next_skipped < catalogue.skipped.size() &&
           catalogue.skipped[next_skipped].before <= up_to_index) {
      separate();
      out += catalogue.skipped[next_skipped].text;
      out += '\n';
      ++next_skipped;
    }
  };
  for (std::size_t i = 0; i < catalogue.definitions.size(); ++i) {
    flushSkipped(i);
    separate();
    appendDefinition(out, catalogue.definitions[i]);
  }
  flushSkipped(std::numeric_limits<std::size_t>::max());
  return out;
}

std::string_view defaultCatalogueText() {
  const EmbeddedFile* file = findEmbedded(dataFiles(), "bulge_types");
  return file ? file->data : std::string_view();
}

}  // namespace bulgekit
