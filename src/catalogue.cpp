#include "bulgekit/catalogue.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <set>

#include <fmt/format.h>

#include "status.h"

namespace bulgekit {

namespace {

std::string describeByte(unsigned char byte) {
  switch (byte) {
    case '\t':
      return "a tab";
    case 127:
      return "byte 127 (DEL)";
    default:
      return fmt::format("byte {}", static_cast<int>(byte));
  }
}

// The way numbers appear in messages: short, but exact enough to find in the file.
std::string showNumber(double value) {
  return fmt::format("{}", value);
}

}  // namespace

Status checkName(std::string_view name) {
  if (name.empty()) return errorStatus("bulge name is empty; a name needs 1 to 255 characters");
  if (name.size() > kMaxNameLength) {
    return errorStatus(fmt::format("bulge name is {} characters long; at most {} are allowed",
                                   name.size(), kMaxNameLength));
  }
  for (char c : name) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte == '"')
      return errorStatus("bulge name contains a double quote, which cannot be written");
    if (byte < 32 || byte > 126) {
      return errorStatus(
          fmt::format("bulge name contains {}; names use ASCII 32 to 126", describeByte(byte)));
    }
  }
  return {};
}

Status checkCode(std::int64_t code) {
  if (code < 0 || code > kMaxCode) {
    return errorStatus(fmt::format(
        "bulge code {} is out of range; a code is an integer from 0 to {}", code, kMaxCode));
  }
  return {};
}

Status checkAngle(std::int64_t angle) {
  if (angle < 0 || angle > kMaxAngle) {
    return errorStatus(
        fmt::format("angle {} is out of range; an angle is an integer from 0 to 360", angle));
  }
  return {};
}

Status checkKeypointValue(double value) {
  if (!std::isfinite(value)) return errorStatus("keypoint value is not a finite number");
  return {};
}

Status checkKeypointP(double p, std::optional<double> previous_p) {
  if (!(p >= 0.0 && p <= 1.0)) {
    return errorStatus(fmt::format(
        "keypoint p = {} is outside [0, 1] (0 is the joint, 1 the child joint)", showNumber(p)));
  }
  if (previous_p && p < *previous_p) {
    return errorStatus(
        fmt::format("keypoint p = {} is less than the p = {} before it; p must not decrease",
                    showNumber(p), showNumber(*previous_p)));
  }
  return {};
}

Status checkSection(const Section& section) {
  if (Status broken = checkAngle(section.angle); !broken.ok()) return broken;
  if (section.keypoints.size() < 2) {
    return errorStatus(fmt::format(
        "section at angle {} has {} keypoint{}; a section needs at least 2", section.angle,
        section.keypoints.size(), section.keypoints.size() == 1 ? "" : "s"));
  }
  std::optional<double> previous;
  for (const Keypoint& k : section.keypoints) {
    for (double value : {k.p, k.x, k.y}) {
      if (Status broken = checkKeypointValue(value); !broken.ok()) return broken;
    }
    if (Status broken = checkKeypointP(k.p, previous); !broken.ok()) return broken;
    previous = k.p;
  }
  return {};
}

Status checkSectionAngle(int angle, const std::vector<int>& earlier) {
  for (int seen : earlier) {
    if (seen == angle)
      return errorStatus(fmt::format("angle {} appears twice in one bulge", angle));
    if ((seen == 0 && angle == 360) || (seen == 360 && angle == 0)) {
      return errorStatus(
          "angles 0 and 360 name the same place around the bone; a bulge may hold only one");
    }
  }
  return {};
}

Status checkDefinition(const Definition& definition) {
  if (Status broken = checkName(definition.name); !broken.ok()) return broken;
  if (Status broken = checkCode(definition.code); !broken.ok()) return broken;
  if (definition.sections.empty()) {
    return errorStatus("bulge has no section; it needs at least one 'angle:' with two keypoints");
  }
  std::vector<int> angles;
  for (const Section& section : definition.sections) {
    if (Status broken = checkSection(section); !broken.ok()) return broken;
    if (Status broken = checkSectionAngle(section.angle, angles); !broken.ok()) return broken;
    angles.push_back(section.angle);
  }
  return {};
}

Status checkCatalogue(const Catalogue& catalogue) {
  std::set<std::int32_t> codes;
  for (const Definition& definition : catalogue.definitions) {
    if (const Status broken = checkDefinition(definition); !broken.ok()) {
      return errorStatus(fmt::format("bulge \"{}\" (code {}): {}", definition.name, definition.code,
                                     broken.message()));
    }
    if (!codes.insert(definition.code).second) {
      return errorStatus(
          fmt::format("bulge code {} is used by more than one definition", definition.code));
    }
  }
  return {};
}

const Definition* findDefinition(const Catalogue& catalogue, std::int32_t code) {
  for (const Definition& definition : catalogue.definitions) {
    if (definition.code == code) return &definition;
  }
  return nullptr;
}

const Definition* findDefinition(const Catalogue& catalogue, std::string_view code_or_name) {
  std::int32_t code = 0;
  const char* end = code_or_name.data() + code_or_name.size();
  auto [ptr, ec] = std::from_chars(code_or_name.data(), end, code);
  if (ec == std::errc() && ptr == end) {
    if (const Definition* found = findDefinition(catalogue, code)) return found;
  }
  for (const Definition& definition : catalogue.definitions) {
    if (definition.name == code_or_name) return &definition;
  }
  return nullptr;
}

std::vector<std::int32_t> usedCodes(const Catalogue& catalogue) {
  std::vector<std::int32_t> codes;
  codes.reserve(catalogue.definitions.size() + catalogue.skipped.size());
  for (const Definition& definition : catalogue.definitions) codes.push_back(definition.code);
  for (const SkippedText& skipped : catalogue.skipped) {
    if (skipped.code) codes.push_back(*skipped.code);
  }
  std::sort(codes.begin(), codes.end());
  codes.erase(std::unique(codes.begin(), codes.end()), codes.end());
  return codes;
}

const SkippedText* findSkipped(const Catalogue& catalogue, std::int64_t code) {
  for (const SkippedText& skipped : catalogue.skipped) {
    if (skipped.code && *skipped.code == code) return &skipped;
  }
  return nullptr;
}

std::optional<std::int32_t> nextFreeCode(const Catalogue& catalogue,
                                         std::span<const std::int32_t> reserved) {
  std::set<std::int64_t> used(reserved.begin(), reserved.end());
  for (std::int32_t code : usedCodes(catalogue)) used.insert(code);
  // Negative reserved codes cannot be codes; they must not stop the count at 0.
  used.erase(used.begin(), used.lower_bound(0));
  if (used.empty()) return 0;
  if (*used.rbegin() < kMaxCode) return static_cast<std::int32_t>(*used.rbegin() + 1);
  std::int64_t candidate = 0;
  for (std::int64_t code : used) {
    if (code != candidate) break;
    ++candidate;
  }
  if (candidate > kMaxCode) return std::nullopt;
  return static_cast<std::int32_t>(candidate);
}

}  // namespace bulgekit
