// bulgekit/catalogue.h: the bulge catalogue as plain values, and its rules.
//
// A catalogue is what one `bulge_types` file holds: an ordered list of bulge
// definitions. A definition has a name, a unique code and one or more sections;
// a section is the profile of the bulge at one angle around the bone, made of
// two or more keypoints `p x y`. The rules (docs/format.md) are checked here, in
// one place, by the reader and by every editing command alike.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "bulgekit/diagnostic.h"

namespace bulgekit {

inline constexpr std::size_t kMaxNameLength = 255;
inline constexpr std::int64_t kMaxCode = 2147483647;
inline constexpr int kMaxAngle = 360;

struct Keypoint {
  double p = 0;  // where the cluster sits along the bone: 0 the joint, 1 the child joint
  double x = 0;  // the X icon: where the cluster moves to, along the bone ...
  double y = 0;  // ... and away from it
  bool operator==(const Keypoint&) const = default;
};

struct Section {
  int angle = 0;  // degrees around the bone, 0..360
  std::vector<Keypoint> keypoints;
  bool operator==(const Section&) const = default;
};

// Where a definition or a skipped text stood in the text it was read from:
// bytes [offset, offset + size) of Catalogue::source, from its first byte to
// its last one that is not a blank or a line break. docs/format.md says how
// saves use it to keep the bytes of what an edit did not change.
struct SourceSpan {
  std::size_t offset = 0;
  std::size_t size = 0;
  std::int64_t line = 1;  // the line it starts on, from 1 (64-bit, as Diagnostic::line)
  bool operator==(const SourceSpan&) const = default;
};

struct Definition {
  std::string name;
  std::int32_t code = 0;
  std::vector<Section> sections;
  // Where the reader found it, when it was read. Not part of its value: two
  // definitions are equal when their names, codes and sections are.
  std::optional<SourceSpan> source = std::nullopt;
  bool operator==(const Definition& other) const {
    return name == other.name && code == other.code && sections == other.sections;
  }
};

// A definition the reader could not accept, kept as the user wrote it so that
// a later save writes it back verbatim instead of dropping it.
// Its code is reserved: no edit hands it out (docs/editing.md), so that fixing
// the text later does not meet a second definition with the same code.
struct SkippedText {
  std::size_t before = 0;  // index in Catalogue::definitions that it stood before
  std::string text;        // from its `bulge:` (or the start of the file) to the next one
  Diagnostic reason;       // the one error that made the reader skip it
  // The code it names, when the reader got as far as a valid code.
  std::optional<std::int32_t> code = std::nullopt;
  // Where it stood in Catalogue::source; its line is `source->line`. Neither
  // is part of its value (text, place and reason are).
  std::optional<SourceSpan> source = std::nullopt;
  bool operator==(const SkippedText& other) const {
    return before == other.before && text == other.text && reason == other.reason;
  }
};

struct Catalogue {
  std::vector<Definition> definitions;
  std::vector<SkippedText> skipped;
  // The text the catalogue was read from, which the spans of its definitions
  // and skipped texts point into; null for a catalogue made in memory. Not
  // part of its value.
  std::shared_ptr<const std::string> source = nullptr;
  bool operator==(const Catalogue& other) const {
    return definitions == other.definitions && skipped == other.skipped;
  }
};

// The rules a catalogue obeys. Each check returns a Status holding the first
// rule broken as its one error, or an empty Status (which allocates nothing, as
// the reader checks every value) when the value is valid; the reader uses the
// same messages, so a refused edit and a skipped definition say the same thing.
[[nodiscard]] Status checkName(std::string_view name);
[[nodiscard]] Status checkCode(std::int64_t code);
[[nodiscard]] Status checkAngle(std::int64_t angle);
[[nodiscard]] Status checkKeypointValue(double value);
// p in [0, 1]; `previous_p` is the p of the keypoint before it in the section.
[[nodiscard]] Status checkKeypointP(double p, std::optional<double> previous_p);
[[nodiscard]] Status checkSection(const Section& section);
// A section at `angle` may join sections at `earlier_angles`: no angle twice, not both 0 and 360.
[[nodiscard]] Status checkSectionAngle(int angle, const std::vector<int>& earlier_angles);
// Also checks that no two sections share an angle, counting 0 and 360 as one.
[[nodiscard]] Status checkDefinition(const Definition& definition);
// Every definition valid, every code unique. Duplicate names are allowed.
[[nodiscard]] Status checkCatalogue(const Catalogue& catalogue);

// Lookup by code, or by name when `key` is not a number (the first with that name).
[[nodiscard]] const Definition* findDefinition(const Catalogue& catalogue, std::int32_t code);
[[nodiscard]] const Definition* findDefinition(const Catalogue& catalogue,
                                               std::string_view code_or_name);

// The codes a new definition must not take: every definition's and every
// skipped definition's (those whose code was read), sorted, each once.
[[nodiscard]] std::vector<std::int32_t> usedCodes(const Catalogue& catalogue);

// The skipped definition that names `code`, or null.
[[nodiscard]] const SkippedText* findSkipped(const Catalogue& catalogue, std::int64_t code);

// The code a new definition gets: the smallest code greater than every code
// of usedCodes(catalogue) and of `reserved`, or, when none is left below
// 2^31, the smallest code used by neither. nullopt when every code is taken.
// Negative reserved values are ignored. The CLI and the server reserve the
// codes that scenes still reference, so that a new definition never silently
// takes over the joints of a deleted one.
[[nodiscard]] std::optional<std::int32_t> nextFreeCode(const Catalogue& catalogue,
                                                       std::span<const std::int32_t> reserved = {});

}  // namespace bulgekit
