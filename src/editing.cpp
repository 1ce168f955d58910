#include "bulgekit/editing.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <system_error>
#include <utility>

#include <fmt/format.h>

#include "status.h"

namespace bulgekit {

namespace {

std::optional<std::size_t> indexOf(const Catalogue& catalogue, std::int32_t code) {
  for (std::size_t i = 0; i < catalogue.definitions.size(); ++i) {
    if (catalogue.definitions[i].code == code) return i;
  }
  return std::nullopt;
}

std::string describe(const Definition& definition) {
  return fmt::format("bulge \"{}\" (code {})", definition.name, definition.code);
}

EditReport failure(Status status) {
  EditReport report;
  report.diagnostics = std::move(status.diagnostics);
  return report;
}

EditReport failure(std::string message) {
  return failure(errorStatus(std::move(message)));
}

EditReport notFound(std::int32_t code) {
  return failure(fmt::format("no bulge with code {} in the catalogue", code));
}

// Codes are unique in a catalogue; naming the holder tells the user which one to pick instead.
// A skipped definition holds its code too: once fixed, it would otherwise meet a second one.
Status codeInUse(const Catalogue& catalogue, std::int64_t code, std::optional<std::size_t> except) {
  for (std::size_t i = 0; i < catalogue.definitions.size(); ++i) {
    if (except && i == *except) continue;
    const Definition& other = catalogue.definitions[i];
    if (other.code == code) {
      return errorStatus(
          fmt::format("bulge code {} is already used by \"{}\"; codes are unique in a catalogue",
                      code, other.name));
    }
  }
  if (const SkippedText* skipped = findSkipped(catalogue, code)) {
    const std::int64_t line = skipped->source ? skipped->source->line : skipped->reason.line;
    return errorStatus(fmt::format(
        "bulge code {} is reserved by the definition{} at line {}, which could not be read ({}); "
        "fix or remove it first",
        code, skipped->reason.bulge ? fmt::format(" \"{}\"", *skipped->reason.bulge) : "", line,
        skipped->reason.message));
  }
  return {};
}

std::vector<Diagnostic> nameWarnings(const Catalogue& catalogue, std::string_view name,
                                     std::optional<std::size_t> except) {
  std::vector<Diagnostic> warnings;
  for (std::size_t i = 0; i < catalogue.definitions.size(); ++i) {
    if (except && i == *except) continue;
    const Definition& other = catalogue.definitions[i];
    if (other.name == name) {
      warnings.push_back(warningDiagnostic(
          fmt::format("another bulge is also named \"{}\" (code {})", name, other.code)));
    }
  }
  return warnings;
}

// Every edit runs on a copy and is committed only when the whole catalogue
// still passes checkCatalogue(), the reader's own rules, so a refused edit
// cannot leave half a change behind.
EditReport commit(Catalogue& catalogue, Catalogue edited, std::int32_t code,
                  std::vector<Diagnostic> warnings = {}) {
  if (Status why = checkCatalogue(edited); !why.ok()) return failure(std::move(why));
  catalogue = std::move(edited);
  EditReport report;
  report.code = code;
  report.diagnostics = std::move(warnings);
  return report;
}

struct SectionAt {
  Status status;
  std::size_t definition = 0;
  std::size_t section = 0;
};

SectionAt findSection(const Catalogue& catalogue, std::int32_t code, std::int64_t angle) {
  SectionAt at;
  at.status = checkAngle(angle);
  if (!at.status.ok()) return at;
  const std::optional<std::size_t> index = indexOf(catalogue, code);
  if (!index) {
    at.status.diagnostics = notFound(code).diagnostics;
    return at;
  }
  at.definition = *index;
  const Definition& definition = catalogue.definitions[*index];
  for (std::size_t i = 0; i < definition.sections.size(); ++i) {
    if (definition.sections[i].angle == angle) {
      at.section = i;
      return at;
    }
  }
  std::string angles;
  for (const Section& section : definition.sections) {
    angles += fmt::format("{}{}", angles.empty() ? "" : ", ", section.angle);
  }
  at.status = errorStatus(fmt::format("{} has no section at angle {}; its sections are at {}",
                                      describe(definition), angle, angles));
  return at;
}

std::string noKeypoint(const Definition& definition, const Section& section, std::size_t index) {
  return fmt::format(
      "the section at angle {} of {} has {} keypoints, numbered from 0; there is no keypoint {}",
      section.angle, describe(definition), section.keypoints.size(), index);
}

// The section at `angle` of definition `code`, which must have a keypoint `index`.
SectionAt findKeypoint(const Catalogue& catalogue, std::int32_t code, std::int64_t angle,
                       std::size_t index) {
  SectionAt at = findSection(catalogue, code, angle);
  if (!at.status.ok()) return at;
  const Definition& definition = catalogue.definitions[at.definition];
  const Section& section = definition.sections[at.section];
  if (index >= section.keypoints.size())
    at.status = errorStatus(noKeypoint(definition, section, index));
  return at;
}

bool isItemSeparator(char c) {
  return c == ';' || c == '\n';
}
bool isSpace(char c) {
  return c == ' ' || c == '\t' || c == '\r';
}

std::string_view trim(std::string_view text) {
  while (!text.empty() && isSpace(text.front())) text.remove_prefix(1);
  while (!text.empty() && isSpace(text.back())) text.remove_suffix(1);
  return text;
}

// The reader's messages for a bad number, so that a typed keypoint and a
// keypoint in a file are refused in the same words.
std::optional<std::string> parseNumber(std::string_view token, double& value) {
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (ec == std::errc() && ptr == token.data() + token.size()) {
    if (std::isfinite(value)) return std::nullopt;
    return fmt::format("'{}' is not a finite number", token);
  }
  if (ec == std::errc::result_out_of_range) {
    return fmt::format("'{}' is out of the range of a double", token);
  }
  return fmt::format("'{}' is not a decimal number", token);
}

// `where` is how the item is named in messages.
std::optional<std::string> parseItem(std::string_view item, const std::string& where,
                                     Keypoint& keypoint) {
  std::vector<std::string_view> tokens;
  std::string_view rest = item;
  while (true) {
    rest = trim(rest);
    if (rest.empty()) break;
    std::size_t end = 0;
    while (end < rest.size() && !isSpace(rest[end])) ++end;
    tokens.push_back(rest.substr(0, end));
    rest.remove_prefix(end);
  }
  if (tokens.size() != 3) {
    return fmt::format("{}: expected three numbers p x y, found {}", where, tokens.size());
  }
  double* values[] = {&keypoint.p, &keypoint.x, &keypoint.y};
  for (std::size_t i = 0; i < 3; ++i) {
    if (auto why = parseNumber(tokens[i], *values[i])) return fmt::format("{}: {}", where, *why);
  }
  return std::nullopt;
}

}  // namespace

std::vector<Section> flatSections() {
  return {Section{0, {Keypoint{0, 0, 0}, Keypoint{1, 1, 0}}}};
}

EditReport addDefinition(Catalogue& catalogue, std::string_view name,
                         std::optional<std::int64_t> code, std::optional<std::int32_t> like,
                         std::span<const std::int32_t> reserved) {
  if (Status why = checkName(name); !why.ok()) return failure(std::move(why));
  Definition definition;
  definition.name = std::string(name);
  if (like) {
    const Definition* model = findDefinition(catalogue, *like);
    if (!model) {
      return failure(
          fmt::format("--like {}: no bulge with code {} in the catalogue", *like, *like));
    }
    definition.sections = model->sections;
  } else {
    definition.sections = flatSections();
  }
  return appendDefinition(catalogue, std::move(definition), code, reserved);
}

EditReport appendDefinition(Catalogue& catalogue, Definition definition,
                            std::optional<std::int64_t> code,
                            std::span<const std::int32_t> reserved) {
  if (code) {
    if (Status why = checkCode(*code); !why.ok()) return failure(std::move(why));
    if (Status why = codeInUse(catalogue, *code, std::nullopt); !why.ok())
      return failure(std::move(why));
    definition.code = static_cast<std::int32_t>(*code);
  } else {
    const std::optional<std::int32_t> next = nextFreeCode(catalogue, reserved);
    if (!next) return failure("every bulge code from 0 to 2147483647 is in use");
    definition.code = *next;
  }
  return insertDefinition(catalogue, catalogue.definitions.size(), std::move(definition));
}

EditReport insertDefinition(Catalogue& catalogue, std::size_t index, Definition definition) {
  index = std::min(index, catalogue.definitions.size());
  if (Status why = codeInUse(catalogue, definition.code, std::nullopt); !why.ok())
    return failure(std::move(why));
  std::vector<Diagnostic> warnings = nameWarnings(catalogue, definition.name, std::nullopt);
  const std::int32_t code = definition.code;
  // New to this file, whatever it was copied from: its span, if any, is another text's.
  definition.source.reset();
  Catalogue edited = catalogue;
  edited.definitions.insert(edited.definitions.begin() + static_cast<std::ptrdiff_t>(index),
                            std::move(definition));
  // A skipped text standing before the definition now at `index` keeps
  // standing before it; the new definition goes after that text.
  for (SkippedText& skipped : edited.skipped) {
    if (skipped.before > index) ++skipped.before;
  }
  return commit(catalogue, std::move(edited), code, std::move(warnings));
}

EditReport renameDefinition(Catalogue& catalogue, std::int32_t code, std::string_view name) {
  const std::optional<std::size_t> index = indexOf(catalogue, code);
  if (!index) return notFound(code);
  if (Status why = checkName(name); !why.ok()) return failure(std::move(why));
  std::vector<Diagnostic> warnings = nameWarnings(catalogue, name, index);
  Catalogue edited = catalogue;
  edited.definitions[*index].name = std::string(name);
  return commit(catalogue, std::move(edited), code, std::move(warnings));
}

EditReport recodeDefinition(Catalogue& catalogue, std::int32_t code, std::int64_t new_code) {
  const std::optional<std::size_t> index = indexOf(catalogue, code);
  if (!index) return notFound(code);
  if (Status why = checkCode(new_code); !why.ok()) return failure(std::move(why));
  if (Status why = codeInUse(catalogue, new_code, index); !why.ok()) return failure(std::move(why));
  Catalogue edited = catalogue;
  edited.definitions[*index].code = static_cast<std::int32_t>(new_code);
  return commit(catalogue, std::move(edited), static_cast<std::int32_t>(new_code));
}

EditReport replaceDefinition(Catalogue& catalogue, std::int32_t code, Definition definition) {
  const std::optional<std::size_t> index = indexOf(catalogue, code);
  if (!index) return notFound(code);
  if (const Status why = checkDefinition(definition); !why.ok()) {
    return failure(
        fmt::format("bulge \"{}\" (code {}): {}", definition.name, definition.code, why.message()));
  }
  if (Status why = codeInUse(catalogue, definition.code, index); !why.ok())
    return failure(std::move(why));
  std::vector<Diagnostic> warnings = nameWarnings(catalogue, definition.name, index);
  const std::int32_t new_code = definition.code;
  Catalogue edited = catalogue;
  // It takes the place of the one it replaces, in the file too.
  definition.source = edited.definitions[*index].source;
  edited.definitions[*index] = std::move(definition);
  return commit(catalogue, std::move(edited), new_code, std::move(warnings));
}

EditReport setSection(Catalogue& catalogue, std::int32_t code, std::int64_t angle,
                      std::vector<Keypoint> keypoints) {
  if (Status why = checkAngle(angle); !why.ok()) return failure(std::move(why));
  const std::optional<std::size_t> index = indexOf(catalogue, code);
  if (!index) return notFound(code);
  Catalogue edited = catalogue;
  std::vector<Section>& sections = edited.definitions[*index].sections;
  const int at = static_cast<int>(angle);
  auto same = std::find_if(sections.begin(), sections.end(),
                           [at](const Section& s) { return s.angle == at; });
  if (same != sections.end()) {
    same->keypoints = std::move(keypoints);
  } else {
    auto after = std::find_if(sections.begin(), sections.end(),
                              [at](const Section& s) { return s.angle > at; });
    sections.insert(after, Section{at, std::move(keypoints)});
  }
  return commit(catalogue, std::move(edited), code);
}

EditReport removeSection(Catalogue& catalogue, std::int32_t code, std::int64_t angle) {
  const SectionAt at = findSection(catalogue, code, angle);
  if (!at.status.ok()) return failure(at.status);
  const Definition& definition = catalogue.definitions[at.definition];
  if (definition.sections.size() == 1) {
    return failure(fmt::format(
        "cannot remove the section at angle {} of {}: it is the last one, and a bulge needs at "
        "least one section",
        angle, describe(definition)));
  }
  Catalogue edited = catalogue;
  std::vector<Section>& sections = edited.definitions[at.definition].sections;
  sections.erase(sections.begin() + static_cast<std::ptrdiff_t>(at.section));
  return commit(catalogue, std::move(edited), code);
}

EditReport setKeypoint(Catalogue& catalogue, std::int32_t code, std::int64_t angle,
                       std::size_t index, Keypoint keypoint) {
  const SectionAt at = findKeypoint(catalogue, code, angle, index);
  if (!at.status.ok()) return failure(at.status);
  Catalogue edited = catalogue;
  edited.definitions[at.definition].sections[at.section].keypoints[index] = keypoint;
  return commit(catalogue, std::move(edited), code);
}

EditReport addKeypoint(Catalogue& catalogue, std::int32_t code, std::int64_t angle,
                       Keypoint keypoint, std::optional<std::size_t> index) {
  const SectionAt at = findSection(catalogue, code, angle);
  if (!at.status.ok()) return failure(at.status);
  const Definition& definition = catalogue.definitions[at.definition];
  const Section& section = definition.sections[at.section];
  if (index && *index > section.keypoints.size()) {
    return failure(noKeypoint(definition, section, *index));
  }
  Catalogue edited = catalogue;
  std::vector<Keypoint>& keypoints =
      edited.definitions[at.definition].sections[at.section].keypoints;
  auto where = index ? keypoints.begin() + static_cast<std::ptrdiff_t>(*index)
                     : std::upper_bound(keypoints.begin(), keypoints.end(), keypoint.p,
                                        [](double p, const Keypoint& k) { return p < k.p; });
  keypoints.insert(where, keypoint);
  return commit(catalogue, std::move(edited), code);
}

EditReport removeKeypoint(Catalogue& catalogue, std::int32_t code, std::int64_t angle,
                          std::size_t index) {
  const SectionAt at = findKeypoint(catalogue, code, angle, index);
  if (!at.status.ok()) return failure(at.status);
  Catalogue edited = catalogue;
  std::vector<Keypoint>& keypoints =
      edited.definitions[at.definition].sections[at.section].keypoints;
  keypoints.erase(keypoints.begin() + static_cast<std::ptrdiff_t>(index));
  return commit(catalogue, std::move(edited), code);
}

EditReport removeDefinition(Catalogue& catalogue, std::int32_t code) {
  const std::optional<std::size_t> index = indexOf(catalogue, code);
  if (!index) return notFound(code);
  Catalogue edited = catalogue;
  edited.definitions.erase(edited.definitions.begin() + static_cast<std::ptrdiff_t>(*index));
  // Texts that stood before a later definition still stand before it; those
  // that stood before the removed one now stand before its successor.
  for (SkippedText& skipped : edited.skipped) {
    if (skipped.before > *index) --skipped.before;
  }
  return commit(catalogue, std::move(edited), code);
}

KeypointParse parseKeypoints(std::string_view text) {
  KeypointParse parse;
  std::size_t number = 0;
  while (true) {
    std::size_t end = 0;
    while (end < text.size() && !isItemSeparator(text[end])) ++end;
    const std::string_view item = trim(text.substr(0, end));
    if (!item.empty()) {
      ++number;
      Keypoint keypoint;
      if (auto why = parseItem(item, fmt::format("keypoint {} (\"{}\")", number, item), keypoint)) {
        parse.diagnostics.push_back(errorDiagnostic(std::move(*why)));
        parse.keypoints.clear();
        return parse;
      }
      parse.keypoints.push_back(keypoint);
    }
    if (end == text.size()) break;
    text.remove_prefix(end + 1);
  }
  if (parse.keypoints.empty()) {
    parse.diagnostics.push_back(
        errorDiagnostic("no keypoints given; write them as \"p x y; p x y; ...\""));
  }
  return parse;
}

KeypointParse parseKeypoint(std::string_view text) {
  KeypointParse parse;
  Keypoint keypoint;
  const std::string_view item = trim(text);
  if (auto why = parseItem(item, fmt::format("keypoint \"{}\"", item), keypoint)) {
    parse.diagnostics.push_back(errorDiagnostic(std::move(*why)));
    return parse;
  }
  parse.keypoints.push_back(keypoint);
  return parse;
}

}  // namespace bulgekit
