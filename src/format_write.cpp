// The catalogue writer: canonical numbers and definitions (bulgekit/format.h, docs/format.md).
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "bulgekit/format.h"
#include "format_reader.h"

namespace bulgekit {

namespace {

void appendInteger(std::string& out, std::int64_t value) {
  char buffer[24];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, result.ptr);
}

void appendNumber(std::string& out, double value) {
  // Large enough for the fixed form of the largest double: 309 digits, a sign and the fraction.
  char buffer[400];
  const auto fixed =
      std::to_chars(buffer, buffer + sizeof buffer, value, std::chars_format::fixed, 6);
  double back = 0;
  const auto [ptr, ec] = std::from_chars(buffer, fixed.ptr, back);
  if (fixed.ec == std::errc() && ec == std::errc() && back == value &&
      std::signbit(back) == std::signbit(value)) {
    out.append(buffer, fixed.ptr);
    return;
  }
  const auto shortest = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, shortest.ptr);
}

void appendDefinition(std::string& out, const Definition& definition) {
  out += "bulge: \"";
  out += definition.name;
  out += "\" code: ";
  appendInteger(out, definition.code);
  out += '\n';
  for (std::size_t s = 0; s < definition.sections.size(); ++s) {
    const Section& section = definition.sections[s];
    if (s > 0) out += '\n';
    out += "angle: ";
    appendInteger(out, section.angle);
    out += '\n';
    for (const Keypoint& k : section.keypoints) {
      appendNumber(out, k.p);
      out += ' ';
      appendNumber(out, k.x);
      out += ' ';
      appendNumber(out, k.y);
      out += '\n';
    }
  }
}

}  // namespace

std::string formatNumber(double value) {
  std::string out;
  appendNumber(out, value);
  return out;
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
  // A skipped text that begins with the bytes of a BOM would lose them as one
  // on the next read; a BOM in front keeps them.
  if (out.starts_with(kUtf8Bom)) out.insert(0, kUtf8Bom);
  return out;
}

}  // namespace bulgekit
