// bulgekit/catalogue.h: the bulge catalogue as plain values, and its rules.
//
// A catalogue is what one `bulge_types` file holds: an ordered list of bulge
// definitions. A definition has a name, a unique code and one or more sections;
// a section is the profile of the bulge at one angle around the bone, made of
// two or more keypoints `p x y`. The rules (DESIGN.md §2) are checked here, in
// one place, by the reader and by every editing command alike.
#pragma once

#include <cstdint>
#include <optional>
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

struct Definition {
  std::string name;
  std::int32_t code = 0;
  std::vector<Section> sections;
  bool operator==(const Definition&) const = default;
};

// A definition the reader could not accept, kept as the user wrote it so that
// a later save writes it back verbatim instead of dropping it.
struct SkippedText {
  std::size_t before = 0;  // index in Catalogue::definitions that it stood before
  std::string text;        // from its `bulge:` (or the start of the file) to the next one
  Diagnostic reason;       // the one error that made the reader skip it
  bool operator==(const SkippedText&) const = default;
};

struct Catalogue {
  std::vector<Definition> definitions;
  std::vector<SkippedText> skipped;
  bool operator==(const Catalogue&) const = default;
};

// The rules a catalogue obeys. Each check returns the message of the first
// rule broken, or nothing when the value is valid; the reader uses the same
// messages, so a refused edit and a skipped definition say the same thing.
[[nodiscard]] std::optional<std::string> checkName(std::string_view name);
[[nodiscard]] std::optional<std::string> checkCode(std::int64_t code);
[[nodiscard]] std::optional<std::string> checkAngle(std::int64_t angle);
[[nodiscard]] std::optional<std::string> checkKeypointValue(double value);
// p in [0, 1]; `previous_p` is the p of the keypoint before it in the section.
[[nodiscard]] std::optional<std::string> checkKeypointP(double p, std::optional<double> previous_p);
[[nodiscard]] std::optional<std::string> checkSection(const Section& section);
// A section at `angle` may join sections at `earlier_angles`: no angle twice, not both 0 and 360.
[[nodiscard]] std::optional<std::string> checkSectionAngle(int angle,
                                                           const std::vector<int>& earlier_angles);
// Also checks that no two sections share an angle, counting 0 and 360 as one.
[[nodiscard]] std::optional<std::string> checkDefinition(const Definition& definition);
// Every definition valid, every code unique. Duplicate names are allowed.
[[nodiscard]] std::optional<std::string> checkCatalogue(const Catalogue& catalogue);

// Lookup by code, or by name when `key` is not a number (the first with that name).
[[nodiscard]] const Definition* findDefinition(const Catalogue& catalogue, std::int32_t code);
[[nodiscard]] const Definition* findDefinition(const Catalogue& catalogue,
                                               std::string_view code_or_name);

// The smallest code greater than every code in the catalogue, or, when none is
// left below 2^31, the smallest unused one. nullopt when every code is taken.
[[nodiscard]] std::optional<std::int32_t> nextFreeCode(const Catalogue& catalogue);

}  // namespace bulgekit
