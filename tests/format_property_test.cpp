// Properties of the bulge_types reader and writer, over generated input:
// - every valid catalogue survives write then read unchanged, and its text is
//   canonical (written back byte for byte);
// - on any bytes at all, random or a valid file mutated, the reader returns,
//   and its result keeps every promise of checkReadInvariants() (diagnostics
//   inside the text at the right line and column, one error per skipped text,
//   accepted definitions valid, writing a fixed point).
#include <gtest/gtest.h>
#include <rapidcheck.h>
#include <rapidcheck/gtest.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include "bulgekit/catalogue.h"
#include "bulgekit/format.h"
#include "format_invariants.h"

namespace bulgekit {
namespace {

using testing::checkReadInvariants;

// ASCII 32..126 except the double quote: every character a name may hold.
rc::Gen<char> genNameChar() {
  return rc::gen::map(rc::gen::inRange(32, 126),
                      [](int c) { return static_cast<char>(c < '"' ? c : c + 1); });
}

// Mostly short names, sometimes up to the longest allowed.
rc::Gen<std::string> genName() {
  return rc::gen::mapcat(
      rc::gen::oneOf(rc::gen::inRange<std::size_t>(1, 16),
                     rc::gen::inRange<std::size_t>(1, kMaxNameLength + 1)),
      [](std::size_t size) { return rc::gen::container<std::string>(size, genNameChar()); });
}

// A fraction in [0, 1], most of them needing all 17 digits to be exact.
rc::Gen<double> genFraction() {
  return rc::gen::map(rc::gen::inRange<std::uint64_t>(0, (std::uint64_t{1} << 53) + 1),
                      [](std::uint64_t n) { return std::ldexp(static_cast<double>(n), -53); });
}

// What %.6f spells exactly: Alias's own numbers.
rc::Gen<double> genMicros(std::int64_t low, std::int64_t high) {
  return rc::gen::map(rc::gen::inRange<std::int64_t>(low, high + 1),
                      [](std::int64_t n) { return static_cast<double>(n) / 1e6; });
}

rc::Gen<double> genP() {
  return rc::gen::oneOf(genMicros(0, 1000000), genFraction(),
                        rc::gen::element(0.0, 1.0, -0.0, 0.5, 1e-7, 1 - 1e-16));
}

rc::Gen<double> genXY() {
  return rc::gen::oneOf(
      genMicros(-10000000, 10000000), genFraction(),
      rc::gen::suchThat(rc::gen::arbitrary<double>(), [](double v) { return std::isfinite(v); }),
      rc::gen::element(0.0, -0.0, 1e-7, -2.5e-9, 1e300, -1e-300,
                       std::numeric_limits<double>::denorm_min(),
                       std::numeric_limits<double>::max(), std::numeric_limits<double>::lowest(),
                       std::numeric_limits<double>::min()));
}

rc::Gen<Section> genSection(int angle) {
  return rc::gen::exec([angle] {
    Section section;
    section.angle = angle;
    std::vector<double> ps =
        *rc::gen::container<std::vector<double>>(*rc::gen::inRange<std::size_t>(2, 9), genP());
    std::sort(ps.begin(), ps.end());
    for (double p : ps) section.keypoints.push_back({p, *genXY(), *genXY()});
    return section;
  });
}

rc::Gen<Definition> genDefinition(std::int32_t code) {
  return rc::gen::exec([code] {
    Definition definition;
    definition.name = *genName();
    definition.code = code;
    std::vector<int> angles = *rc::gen::unique<std::vector<int>>(
        *rc::gen::inRange<std::size_t>(1, 6), rc::gen::inRange(0, 361));
    if (std::find(angles.begin(), angles.end(), 0) != angles.end()) {
      angles.erase(std::remove(angles.begin(), angles.end(), 360), angles.end());
    }
    for (int angle : angles) definition.sections.push_back(*genSection(angle));
    return definition;
  });
}

// Valid catalogues: unique codes (a duplicate would be given a new one), any names.
rc::Gen<Catalogue> genCatalogue() {
  return rc::gen::exec([] {
    const std::vector<std::int32_t> codes = *rc::gen::unique<std::vector<std::int32_t>>(
        *rc::gen::inRange<std::size_t>(0, 7),
        rc::gen::oneOf(rc::gen::inRange<std::int32_t>(0, 100),
                       rc::gen::inRange<std::int32_t>(0, std::numeric_limits<std::int32_t>::max()),
                       rc::gen::just<std::int32_t>(static_cast<std::int32_t>(kMaxCode))));
    Catalogue catalogue;
    for (std::int32_t code : codes) catalogue.definitions.push_back(*genDefinition(code));
    // Sometimes a name again, which is allowed.
    if (catalogue.definitions.size() >= 2 && *rc::gen::inRange(0, 4) == 0) {
      catalogue.definitions.back().name = catalogue.definitions.front().name;
    }
    return catalogue;
  });
}

RC_GTEST_PROP(FormatProperty, WriteThenReadGivesTheCatalogueBack, ()) {
  const Catalogue catalogue = *genCatalogue();
  RC_ASSERT(checkCatalogue(catalogue).ok());
  const std::string text = writeCatalogue(catalogue);
  const ReadResult result = readCatalogue(text);
  RC_ASSERT(result.ok());
  RC_ASSERT(result.catalogue == catalogue);
  for (const Diagnostic& d : result.diagnostics) {
    RC_ASSERT(d.message.find("is also used by the bulge at line") != std::string::npos);
  }
  // Canonical: the text is written back byte for byte.
  RC_ASSERT(writeCatalogue(result.catalogue) == text);
}

RC_GTEST_PROP(FormatProperty, NumbersRoundTripInTheirShortestExactForm, (double value)) {
  RC_PRE(std::isfinite(value));
  const std::string text = formatNumber(value);
  double back = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), back);
  RC_ASSERT(ec == std::errc());
  RC_ASSERT(ptr == text.data() + text.size());
  RC_ASSERT(back == value);
  RC_ASSERT(std::signbit(back) == std::signbit(value));
  // %.6f (printf's, as Alias wrote it) where that is exact, else the shortest exact form.
  char fixed[400];
  const int length = std::snprintf(fixed, sizeof fixed, "%.6f", value);
  const double fixed_back = std::strtod(fixed, nullptr);
  if (fixed_back == value && std::signbit(fixed_back) == std::signbit(value)) {
    RC_ASSERT(text == std::string(fixed, static_cast<std::size_t>(length)));
  } else {
    char shortest[64];
    const auto result = std::to_chars(shortest, shortest + sizeof shortest, value);
    RC_ASSERT(text == std::string(shortest, result.ptr));
  }
}

RC_GTEST_PROP(FormatProperty, RandomBytesKeepTheInvariants, ()) {
  const std::string text = *rc::gen::container<std::string>(rc::gen::arbitrary<char>());
  const ReadResult result = readCatalogue(text);
  RC_ASSERT(checkReadInvariants(text, result) == std::string());
}

// Pieces that the grammar cares about, so that random text gets deep into it.
rc::Gen<std::string> genToken() {
  return rc::gen::oneOf(
      rc::gen::element<std::string>("bulge:", "code:", "angle:", "Bulge:", "ANGLE:", "radius:",
                                    "\"", "\"Biceps\"", "\"\"", "\"a b\"", "bulge:\"x\"", "code:5"),
      rc::gen::element<std::string>(" ", "  ", "\t", "\n", "\r\n", "\r", "\xEF\xBB\xBF", "\x7F",
                                    "\v", std::string(1, '\0')),
      rc::gen::element<std::string>("0", "1", "-1", "5", "360", "361", "0.5", ".5", "5.", "-0",
                                    "1e-3", "1e400", "1e-400", "nan", "-inf", "infinity", "+1",
                                    "0x1p3", "2147483647", "2147483648", "99999999999999999999",
                                    "0.000000", "1.000000", "1.5", "-0.25", "1e", "0.5.5"),
      rc::gen::map(rc::gen::arbitrary<double>(), [](double v) { return formatNumber(v); }));
}

RC_GTEST_PROP(FormatProperty, RandomTokensKeepTheInvariants, ()) {
  const std::vector<std::string> tokens = *rc::gen::container<std::vector<std::string>>(genToken());
  std::string text;
  for (const std::string& token : tokens) text += token;
  const ReadResult result = readCatalogue(text);
  RC_ASSERT(checkReadInvariants(text, result) == std::string());
}

RC_GTEST_PROP(FormatProperty, MutatedValidFilesKeepTheInvariants, ()) {
  std::string text = writeCatalogue(*genCatalogue());
  const int mutations = *rc::gen::inRange(1, 6);
  for (int m = 0; m < mutations; ++m) {
    const std::size_t at = *rc::gen::inRange<std::size_t>(0, text.size() + 1);
    switch (*rc::gen::inRange(0, 5)) {
      case 0:  // insert a token
        text.insert(at, *genToken());
        break;
      case 1:  // delete a stretch
        text.erase(at, *rc::gen::inRange<std::size_t>(0, 40));
        break;
      case 2:  // replace a byte
        if (at < text.size()) text[at] = *rc::gen::arbitrary<char>();
        break;
      case 3: {  // copy a stretch elsewhere: duplicate codes, names, sections
        const std::size_t length = std::min<std::size_t>(text.size() - std::min(at, text.size()),
                                                         *rc::gen::inRange<std::size_t>(0, 200));
        const std::string piece = text.substr(std::min(at, text.size()), length);
        text.insert(*rc::gen::inRange<std::size_t>(0, text.size() + 1), piece);
        break;
      }
      default:  // cut the file short
        text.resize(at);
        break;
    }
  }
  const ReadResult result = readCatalogue(text);
  RC_ASSERT(checkReadInvariants(text, result) == std::string());
}

// The invariant checker itself must catch a misplaced diagnostic, or the
// properties above prove nothing.
TEST(FormatInvariants, CatchWrongPlaces) {
  const std::string text =
      "\xEF\xBB\xBF"
      "ab\ncd\r\nef";
  Diagnostic d;
  d.offset = 3;
  d.line = 1;
  d.column = 1;
  EXPECT_EQ(testing::checkPlace(text, d), "");
  d.offset = 7;  // 'd': after "ab\n" and "c"
  d.line = 2;
  d.column = 2;
  EXPECT_EQ(testing::checkPlace(text, d), "");
  d.offset = 9;  // '\n' of the CRLF; the CR is a byte of line 2
  d.column = 4;
  EXPECT_EQ(testing::checkPlace(text, d), "");
  d.offset = text.size();  // the end of the file
  d.line = 3;
  d.column = 3;
  EXPECT_EQ(testing::checkPlace(text, d), "");
  d.column = 2;
  EXPECT_NE(testing::checkPlace(text, d), "");
  d.offset = text.size() + 1;
  EXPECT_NE(testing::checkPlace(text, d), "");
  d.offset = 1;  // inside the BOM
  d.line = 1;
  d.column = 0;
  EXPECT_NE(testing::checkPlace(text, d), "");

  ReadResult result = readCatalogue("bulge: \"A\" code: 1 angle: 0 0 0 0");
  EXPECT_EQ(checkReadInvariants("bulge: \"A\" code: 1 angle: 0 0 0 0", result), "");
  result.catalogue.skipped.clear();
  EXPECT_NE(checkReadInvariants("bulge: \"A\" code: 1 angle: 0 0 0 0", result), "");
}

}  // namespace
}  // namespace bulgekit
