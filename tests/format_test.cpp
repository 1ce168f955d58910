// The bulge_types reader and writer (docs/format.md): the corpus under
// tests/data/format, the writer's canonical form, and the JSON listing.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "bulgekit/catalogue.h"
#include "bulgekit/catalogue_json.h"
#include "bulgekit/format.h"
#include "format_invariants.h"
#include "test_support.h"

namespace bulgekit {
namespace {

namespace fs = std::filesystem;
using testing::checkPlace;
using testing::checkReadInvariants;
using testing::readText;

// --- the corpus ----------------------------------------------------------------
//
// Each case is NAME.bulge_types with NAME.expected beside it:
//
//   # comment lines, at the top
//   LINE:COL: SEVERITY: MESSAGE        one entry per diagnostic, in order
//     bulge "NAME" code N              what the diagnostic names ("-": nothing)
//   === catalogue
//   the canonical text of the accepted definitions, to the end of the file
//
// valid/ cases have no diagnostic at all; invalid/ cases have at least one.

struct ExpectedDiagnostic {
  int line = 0;
  int column = 0;
  std::string severity;
  std::string message;
  std::string bulge;  // `"NAME"` or `-`
  std::string code;   // a number or `-`
};

struct ExpectedCase {
  std::vector<ExpectedDiagnostic> diagnostics;
  std::string catalogue;
  std::string parse_error;  // when the .expected file itself is malformed
};

ExpectedCase parseExpected(const std::string& text) {
  ExpectedCase expected;
  constexpr std::string_view kMarker = "=== catalogue\n";
  const std::size_t marker = text.find(kMarker);
  if (marker == std::string::npos) {
    expected.parse_error = "no '=== catalogue' line";
    return expected;
  }
  expected.catalogue = text.substr(marker + kMarker.size());
  std::istringstream lines(text.substr(0, marker));
  std::string line;
  while (std::getline(lines, line)) {
    if (line.empty() || line[0] == '#') continue;
    ExpectedDiagnostic d;
    const std::size_t first = line.find(':');
    const std::size_t second = line.find(':', first + 1);
    const std::size_t third = line.find(": ", second + 1);
    if (first == std::string::npos || second == std::string::npos || third == std::string::npos) {
      expected.parse_error = "bad diagnostic line: " + line;
      return expected;
    }
    d.line = std::stoi(line.substr(0, first));
    d.column = std::stoi(line.substr(first + 1, second - first - 1));
    d.severity = line.substr(second + 2, third - second - 2);
    d.message = line.substr(third + 2);
    std::string names;
    if (!std::getline(lines, names) || names.rfind("  bulge ", 0) != 0) {
      expected.parse_error = "no '  bulge NAME code N' line after: " + line;
      return expected;
    }
    const std::size_t code_at = names.rfind(" code ");
    d.bulge = names.substr(8, code_at - 8);
    d.code = names.substr(code_at + 6);
    expected.diagnostics.push_back(std::move(d));
  }
  return expected;
}

ExpectedDiagnostic describe(const Diagnostic& d) {
  ExpectedDiagnostic out;
  out.line = d.line;
  out.column = d.column;
  out.severity = std::string(severityName(d.severity));
  out.message = d.message;
  out.bulge = d.bulge ? "\"" + *d.bulge + "\"" : "-";
  out.code = d.code ? std::to_string(*d.code) : "-";
  return out;
}

std::string show(const ExpectedDiagnostic& d) {
  return std::to_string(d.line) + ":" + std::to_string(d.column) + ": " + d.severity + ": " +
         d.message + "\n  bulge " + d.bulge + " code " + d.code + "\n";
}

struct CorpusCase {
  std::string kind;  // "valid" or "invalid"
  std::string name;
};

std::vector<CorpusCase> corpusCases(const std::string& kind) {
  std::vector<CorpusCase> cases;
  const fs::path folder = testing::testDataDir() / "format" / kind;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(folder, ec)) {
    if (entry.path().extension() == ".bulge_types") {
      cases.push_back({kind, entry.path().stem().string()});
    }
  }
  std::sort(cases.begin(), cases.end(),
            [](const CorpusCase& a, const CorpusCase& b) { return a.name < b.name; });
  return cases;
}

class FormatCorpus : public ::testing::TestWithParam<CorpusCase> {};

TEST_P(FormatCorpus, ReadsAsExpected) {
  const CorpusCase& c = GetParam();
  const fs::path base = testing::testDataDir() / "format" / c.kind / c.name;
  const std::string text = readText(base.string() + ".bulge_types");
  const ExpectedCase expected = parseExpected(readText(base.string() + ".expected"));
  ASSERT_EQ(expected.parse_error, "");

  const ReadResult result = readCatalogue(text);
  std::string want;
  for (const ExpectedDiagnostic& d : expected.diagnostics) want += show(d);
  std::string got;
  for (const Diagnostic& d : result.diagnostics) got += show(describe(d));
  EXPECT_EQ(got, want);

  Catalogue accepted;
  accepted.definitions = result.catalogue.definitions;
  EXPECT_EQ(writeCatalogue(accepted), expected.catalogue);
  EXPECT_EQ(checkReadInvariants(text, result), "");

  if (c.kind == "valid") {
    EXPECT_TRUE(result.diagnostics.empty());
    EXPECT_TRUE(result.catalogue.skipped.empty());
    EXPECT_EQ(writeCatalogue(result.catalogue), expected.catalogue);
  } else {
    EXPECT_FALSE(result.diagnostics.empty()) << "an invalid case must say something";
  }
  // The expected text is canonical: it reads to the same definitions and writes back byte for byte.
  const ReadResult canonical = readCatalogue(expected.catalogue);
  EXPECT_TRUE(canonical.ok());
  EXPECT_EQ(canonical.catalogue.definitions, result.catalogue.definitions);
  EXPECT_EQ(writeCatalogue(canonical.catalogue), expected.catalogue);
}

std::string caseName(const ::testing::TestParamInfo<CorpusCase>& info) {
  std::string name = info.param.name;
  for (char& ch : name) {
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  }
  return name;
}

INSTANTIATE_TEST_SUITE_P(Valid, FormatCorpus, ::testing::ValuesIn(corpusCases("valid")), caseName);
INSTANTIATE_TEST_SUITE_P(Invalid, FormatCorpus, ::testing::ValuesIn(corpusCases("invalid")),
                         caseName);

TEST(FormatCorpusSize, HasEnoughCases) {
  EXPECT_GE(corpusCases("invalid").size(), 40u);
  EXPECT_GE(corpusCases("valid").size(), 10u);
}

// --- the seed and the default catalogue -----------------------------------------

constexpr std::string_view kGeneric =
    "bulge: \"Generic\" code: 5\n"
    "angle: 0\n"
    "0.000000 0.000000 0.008335\n"
    "0.500000 0.500000 0.250000\n"
    "1.000000 1.000000 0.000000\n"
    "\n"
    "angle: 180\n"
    "0.000000 0.000000 0.000000\n"
    "1.000000 1.000000 0.000000\n";

TEST(FormatSeed, SampleDefinitionOneItemPerLine) {
  const ReadResult result = readCatalogue(kGeneric);
  ASSERT_TRUE(result.diagnostics.empty());
  ASSERT_EQ(result.catalogue.definitions.size(), 1u);
  const Definition& generic = result.catalogue.definitions[0];
  EXPECT_EQ(generic.name, "Generic");
  EXPECT_EQ(generic.code, 5);
  ASSERT_EQ(generic.sections.size(), 2u);
  EXPECT_EQ(generic.sections[0].angle, 0);
  EXPECT_EQ(generic.sections[1].angle, 180);
  EXPECT_EQ(generic.sections[0].keypoints,
            (std::vector<Keypoint>{{0, 0, 0.008335}, {0.5, 0.5, 0.25}, {1, 1, 0}}));
  EXPECT_EQ(generic.sections[1].keypoints, (std::vector<Keypoint>{{0, 0, 0}, {1, 1, 0}}));
  EXPECT_EQ(writeCatalogue(result.catalogue), kGeneric);
}

TEST(FormatSeed, SampleAsTheSeedPrintsItOnOneLine) {
  // The seed's page runs the sample together; tokens are what count.
  const ReadResult result = readCatalogue(
      "bulge: \"Generic\" code: 5 angle: 0 0.000000 0.000000 0.008335 0.500000 0.500000 "
      "0.250000 1.000000 1.000000 0.000000 angle: 180 0.000000 0.000000 0.000000 1.000000 "
      "1.000000 0.000000");
  ASSERT_TRUE(result.diagnostics.empty());
  EXPECT_EQ(writeCatalogue(result.catalogue), kGeneric);
}

TEST(FormatDefaultCatalogue, IsValidCanonicalAndCompiledIn) {
  const std::string file = readText(fs::path(BULGEKIT_SOURCE_DIR) / "data" / "bulge_types");
  ASSERT_FALSE(file.empty());
  EXPECT_EQ(defaultCatalogueText(), file);
  const ReadResult result = readCatalogue(file);
  EXPECT_TRUE(result.diagnostics.empty());
  EXPECT_GE(result.catalogue.definitions.size(), 8u);
  EXPECT_EQ(checkCatalogue(result.catalogue).message(), "");
  EXPECT_EQ(writeCatalogue(result.catalogue), file);
  const Definition* generic = findDefinition(result.catalogue, 5);
  ASSERT_NE(generic, nullptr);
  EXPECT_EQ(writeDefinition(*generic), kGeneric);
}

// --- edge cases too big or too generated for the corpus ---------------------------

TEST(FormatRead, TenMegabyteFile) {
  std::string text;
  std::string canonical;
  std::int32_t code = 0;
  while (text.size() < (10u << 20)) {
    // Three layouts in turn: canonical, all on one line, and CRLF with tabs.
    const std::string name = "Muscle " + std::to_string(code);
    Definition d{
        name,
        code,
        {{0, {{0, 0, 0.01}, {0.5, 0.45, 0.25}, {1, 1, 0}}}, {180, {{0, 0, 0}, {1, 1, 0}}}}};
    const std::string one = writeDefinition(d);
    std::string layout = one;
    if (code % 3 == 1) std::replace(layout.begin(), layout.end(), '\n', ' ');
    if (code % 3 == 2) {
      layout.clear();
      for (char ch : one) {
        if (ch == '\n') {
          layout += "\r\n";
        } else {
          layout += ch == ' ' ? '\t' : ch;
        }
      }
      // The name's space must stay a space: a tab is not allowed in a name.
      const std::string tabbed = "Muscle\t" + std::to_string(code);
      layout.replace(layout.find(tabbed), tabbed.size(), name);
    }
    if (!text.empty()) {
      text += '\n';
      canonical += '\n';
    }
    text += layout;
    canonical += one;
    ++code;
  }
  const ReadResult result = readCatalogue(text);
  EXPECT_TRUE(result.diagnostics.empty());
  ASSERT_EQ(result.catalogue.definitions.size(), static_cast<std::size_t>(code));
  EXPECT_EQ(result.catalogue.definitions.back().name, "Muscle " + std::to_string(code - 1));
  EXPECT_EQ(writeCatalogue(result.catalogue), canonical);
}

TEST(FormatRead, BytesThatAreNotText) {
  const std::string text("bulge: \"A\" code: 1\nangle: 0\n0 0 0\n1 1 \0\n\xff\xfe", 42);
  const ReadResult result = readCatalogue(text);
  ASSERT_EQ(result.diagnostics.size(), 1u);
  EXPECT_EQ(result.diagnostics[0].message,
            "incomplete keypoint: found 2 of its 3 numbers (p x y) before '\\x00'; the section "
            "holds 5 numbers, not a multiple of 3");
  EXPECT_EQ(checkReadInvariants(text, result), "");
}

TEST(FormatRead, LongTokensAreCutShortInMessages) {
  const std::string junk(100000, 'x');
  const ReadResult result = readCatalogue(junk);
  ASSERT_EQ(result.diagnostics.size(), 1u);
  EXPECT_EQ(result.catalogue.skipped.at(0).text, junk);
  const std::string code(1000, '9');
  const ReadResult big = readCatalogue("bulge: \"A\" code: " + code + " angle: 0 0 0 0 1 1 0");
  ASSERT_EQ(big.diagnostics.size(), 1u);
  EXPECT_EQ(big.diagnostics[0].message, "bulge code " + std::string(40, '9') +
                                            "... is out of range; a code is an integer from 0 to "
                                            "2147483647");
}

TEST(FormatRead, QuotedValuesStayShortWhateverTheyHold) {
  // A megabyte of bytes that are escaped: the quote stops at 80 characters, escapes included.
  const std::string junk =
      "bulge: \"A\" code: 1 angle: 0 0 0 0 1 1 0 " + std::string(1 << 20, '\xff');
  const ReadResult result = readCatalogue(junk);
  ASSERT_EQ(result.diagnostics.size(), 1u);
  const std::string& message = result.diagnostics[0].message;
  const std::size_t open = message.find("found '") + 6;
  const std::size_t close = message.rfind('\'');
  ASSERT_NE(open, std::string::npos);
  ASSERT_LT(open, close);
  const std::string quoted = message.substr(open + 1, close - open - 1);
  EXPECT_LE(quoted.size(), 80u + 3u) << message;
  EXPECT_EQ(quoted.substr(0, 8), "\\xFF\\xFF");
  EXPECT_TRUE(quoted.ends_with("...")) << message;
  EXPECT_LT(message.size(), 200u) << message;

  // The longest name a definition may have, used twice: the warning quotes 80 characters of it.
  const std::string name(kMaxNameLength, 'n');
  const std::string twice = "bulge: \"" + name + "\" code: 1 angle: 0 0 0 0 1 1 0\nbulge: \"" +
                            name + "\" code: 2 angle: 0 0 0 0 1 1 0\n";
  const ReadResult named = readCatalogue(twice);
  ASSERT_EQ(named.diagnostics.size(), 1u);
  EXPECT_EQ(named.diagnostics[0].message,
            "bulge name \"" + std::string(77, 'n') + "...\" is also used by the bulge at line 1");
  EXPECT_EQ(named.catalogue.definitions.at(1).name, name);  // only the message is cut
}

TEST(FormatRead, RepeatedWarningsOfAKindAreCapped) {
  // 200,000 definitions with one name: 100 warnings, then one that counts the rest.
  constexpr int kCount = 200000;
  std::string text;
  text.reserve(static_cast<std::size_t>(kCount) * 40);
  for (int i = 0; i < kCount; ++i) {
    text += "bulge: \"Same\" code: " + std::to_string(i) + " angle: 0 0 0 0 1 1 0\n";
  }
  const ReadResult result = readCatalogue(text);
  ASSERT_EQ(result.catalogue.definitions.size(), static_cast<std::size_t>(kCount));
  ASSERT_EQ(result.diagnostics.size(), 101u);
  for (std::size_t i = 0; i < 100; ++i) {
    EXPECT_EQ(result.diagnostics[i].line, static_cast<std::int64_t>(i) + 2);
    EXPECT_EQ(result.diagnostics[i].message,
              "bulge name \"Same\" is also used by the bulge at line 1");
  }
  const Diagnostic& summary = result.diagnostics[100];
  EXPECT_EQ(summary.severity, Severity::kWarning);
  EXPECT_EQ(summary.line, 102);  // where the first warning not shown would have been
  EXPECT_EQ(summary.column, 8);
  EXPECT_EQ(summary.message,
            "199899 more warnings of bulge names used more than once from here on are not shown "
            "(only the first 100 are)");
  EXPECT_FALSE(summary.bulge);
  EXPECT_EQ(checkReadInvariants(text, result), "");

  // Each kind has its own cap: 1,000 definitions with one code give 100 + 1 code warnings
  // beside their 100 + 1 name warnings; every duplicate still gets a new code.
  std::string codes;
  for (int i = 0; i < 1000; ++i) {
    codes += "bulge: \"B" + std::to_string(i % 500) + "\" code: 7 angle: 0 0 0 0 1 1 0\n";
  }
  const ReadResult coded = readCatalogue(codes);
  ASSERT_EQ(coded.catalogue.definitions.size(), 1000u);
  std::size_t code_warnings = 0;
  std::size_t name_warnings = 0;
  for (const Diagnostic& d : coded.diagnostics) {
    if (d.message.find("code") != std::string::npos) ++code_warnings;
    if (d.message.find("name") != std::string::npos) ++name_warnings;
  }
  EXPECT_EQ(code_warnings, 101u);
  EXPECT_EQ(name_warnings, 101u);
  EXPECT_EQ(checkCatalogue(coded.catalogue).message(), "");  // the codes are unique again
  EXPECT_NE(std::find_if(coded.diagnostics.begin(), coded.diagnostics.end(),
                         [](const Diagnostic& d) {
                           return d.message ==
                                  "899 more warnings of bulge codes used more than once from "
                                  "here on are not shown (only the first 100 are)";
                         }),
            coded.diagnostics.end());
}

// A line longer than 2^31 bytes needs a 2 GiB text, too big for a unit test:
// the column is computed by columnOf() from the byte offsets, tested here at
// the boundary with synthetic offsets, and carried as 64 bits to the printed
// and JSON forms.
TEST(FormatRead, LinesAndColumnsDoNotWrapPast2To31) {
  constexpr std::size_t kPast = (std::size_t{1} << 31) + 5;
  EXPECT_EQ(columnOf(kPast, 0), std::int64_t{2147483654});
  EXPECT_EQ(columnOf(kPast + 7, 7), std::int64_t{2147483654});
  EXPECT_EQ(columnOf(std::size_t{1} << 40, 0), (std::int64_t{1} << 40) + 1);
  EXPECT_EQ(columnOf(12, 12), 1);
  Diagnostic d;
  d.line = (std::int64_t{1} << 32) + 1;
  d.column = columnOf(kPast, 0);
  d.message = "m";
  EXPECT_EQ(formatDiagnostic("f", d), "f:4294967297:2147483654: error: m");
  const nlohmann::json json = nlohmann::json::parse(diagnosticsToJson({d}));
  EXPECT_EQ(json[0].at("line").get<std::int64_t>(), 4294967297);
  EXPECT_EQ(json[0].at("column").get<std::int64_t>(), 2147483654);
}

TEST(FormatRead, ErrorNamesTheDefinitionAndPlace) {
  const std::string text = "bulge: \"Biceps\" code: 12\nangle: 0\n0 0 0\n1.5 1 0\n";
  const ReadResult result = readCatalogue(text);
  ASSERT_EQ(result.diagnostics.size(), 1u);
  const Diagnostic& d = result.diagnostics[0];
  EXPECT_EQ(d.severity, Severity::kError);
  EXPECT_EQ(d.bulge, "Biceps");
  EXPECT_EQ(d.code, 12);
  EXPECT_EQ(d.line, 4);
  EXPECT_EQ(d.column, 1);
  EXPECT_EQ(d.offset, text.find("1.5"));
  EXPECT_EQ(formatDiagnostic("misc_data/bulge_types", d),
            "misc_data/bulge_types:4:1: error: keypoint p = 1.5 is outside [0, 1] (0 is the "
            "joint, 1 the child joint)");
  ASSERT_EQ(result.catalogue.skipped.size(), 1u);
  EXPECT_EQ(result.catalogue.skipped[0].reason, d);
  EXPECT_EQ(result.catalogue.skipped[0].text,
            "bulge: \"Biceps\" code: 12\nangle: 0\n0 0 0\n1.5 1 0");
}

TEST(FormatRead, DuplicateCodesTakeCodesAboveLaterOnes) {
  // "B" duplicates 5; the largest code read is the skipped "D"'s 40, after it.
  const std::string text =
      "bulge: \"A\" code: 5 angle: 0 0 0 0 1 1 0\n"
      "bulge: \"B\" code: 5 angle: 0 0 0 0 1 1 0\n"
      "bulge: \"C\" code: 7 angle: 0 0 0 0 1 1 0\n"
      "bulge: \"D\" code: 40 angle: 0 0 0 0\n"
      "bulge: \"E\" code: 7 angle: 0 0 0 0 1 1 0\n";
  const ReadResult result = readCatalogue(text);
  ASSERT_EQ(result.catalogue.definitions.size(), 4u);
  EXPECT_EQ(result.catalogue.definitions[1].code, 41);
  EXPECT_EQ(result.catalogue.definitions[3].code, 42);
  EXPECT_EQ(checkReadInvariants(text, result), "");
  // Saving writes the new codes, so the change is made once.
  const ReadResult again = readCatalogue(writeCatalogue(result.catalogue));
  EXPECT_EQ(again.catalogue.definitions, result.catalogue.definitions);
  EXPECT_EQ(again.diagnostics.size(), 1u);  // only the skipped "D" remains
}

TEST(FormatRead, ColumnsOfLaterLinesAreNotShiftedByTheBom) {
  const std::string text = "\xEF\xBB\xBF\nbulge: \"A\" code: x";
  const ReadResult result = readCatalogue(text);
  ASSERT_EQ(result.diagnostics.size(), 1u);
  EXPECT_EQ(result.diagnostics[0].line, 2);
  EXPECT_EQ(result.diagnostics[0].column, 18);
  EXPECT_EQ(checkPlace(text, result.diagnostics[0]), "");
}

// --- the writer ----------------------------------------------------------------

TEST(FormatWrite, NumbersAreFixedWhenExactOtherwiseShortest) {
  EXPECT_EQ(formatNumber(0), "0.000000");
  EXPECT_EQ(formatNumber(1), "1.000000");
  EXPECT_EQ(formatNumber(0.008335), "0.008335");
  EXPECT_EQ(formatNumber(-0.25), "-0.250000");
  EXPECT_EQ(formatNumber(0.1), "0.100000");
  EXPECT_EQ(formatNumber(1e-6), "0.000001");
  EXPECT_EQ(formatNumber(123456.75), "123456.750000");
  EXPECT_EQ(formatNumber(-0.0), "-0.000000");
  EXPECT_EQ(formatNumber(1e-7), "1e-07");
  EXPECT_EQ(formatNumber(5e-7), "5e-07");
  EXPECT_EQ(formatNumber(0.1234567), "0.1234567");
  EXPECT_EQ(formatNumber(1.0 / 3.0), "0.3333333333333333");
  EXPECT_EQ(formatNumber(-2.5e-9), "-2.5e-09");
  EXPECT_EQ(formatNumber(std::numeric_limits<double>::denorm_min()), "5e-324");
  // Large whole numbers are exact in %.6f, however long.
  const std::string large = formatNumber(1e300);
  EXPECT_EQ(large.size(), 301u + 7u);
  EXPECT_EQ(large.substr(large.size() - 7), ".000000");
  for (double value : {0.0, 1.0, 0.008335, 1e-7, 1.0 / 3.0, 1e300, -1e-300, 6.02214076e23,
                       std::numeric_limits<double>::max(), std::numeric_limits<double>::min()}) {
    const std::string text = "bulge: \"N\" code: 0 angle: 0 0 0 0 1 1 " + formatNumber(value);
    const ReadResult result = readCatalogue(text);
    ASSERT_TRUE(result.ok()) << formatNumber(value);
    EXPECT_EQ(result.catalogue.definitions[0].sections[0].keypoints[1].y, value);
  }
}

TEST(FormatWrite, CanonicalFormIsExact) {
  Catalogue catalogue;
  catalogue.definitions.push_back(
      {"Two words",
       3,
       {{90, {{0, 0, 0}, {1, 1, 1e-7}}}, {270, {{0, 0, 0.5}, {0.5, 0.5, 0}, {1, 1, 0}}}}});
  catalogue.definitions.push_back({"B", 4, {{0, {{0, 0, 0}, {1, 1, 0}}}}});
  EXPECT_EQ(writeCatalogue(catalogue),
            "bulge: \"Two words\" code: 3\n"
            "angle: 90\n"
            "0.000000 0.000000 0.000000\n"
            "1.000000 1.000000 1e-07\n"
            "\n"
            "angle: 270\n"
            "0.000000 0.000000 0.500000\n"
            "0.500000 0.500000 0.000000\n"
            "1.000000 1.000000 0.000000\n"
            "\n"
            "bulge: \"B\" code: 4\n"
            "angle: 0\n"
            "0.000000 0.000000 0.000000\n"
            "1.000000 1.000000 0.000000\n");
  EXPECT_EQ(writeCatalogue(Catalogue{}), "");
}

TEST(FormatWrite, SkippedTextsAreWrittenBackVerbatimInPlace) {
  const std::string text =
      "  # notes\tfrom 1998  \n"
      "bulge: \"A\" code: 1\n"
      "angle: 0\n"
      "0 0 0\n"
      "1 1 0\n"
      "\n\n"
      "bulge: \"Broken\"   code: 2\n"
      "angle: 0\n"
      "0 0 0   \n"
      "\n"
      "bulge:\t\"B\" code: 3 angle: 0 .5 .5 .5 1 1 0\n"
      "bulge: \"Also broken\" code: 4\r\n";
  const ReadResult result = readCatalogue(text);
  ASSERT_EQ(result.catalogue.skipped.size(), 3u);
  EXPECT_EQ(result.catalogue.skipped[0].before, 0u);
  EXPECT_EQ(result.catalogue.skipped[1].before, 1u);
  EXPECT_EQ(result.catalogue.skipped[2].before, 2u);
  EXPECT_EQ(writeCatalogue(result.catalogue),
            "# notes\tfrom 1998\n"
            "\n"
            "bulge: \"A\" code: 1\n"
            "angle: 0\n"
            "0.000000 0.000000 0.000000\n"
            "1.000000 1.000000 0.000000\n"
            "\n"
            "bulge: \"Broken\"   code: 2\n"
            "angle: 0\n"
            "0 0 0\n"
            "\n"
            "bulge: \"B\" code: 3\n"
            "angle: 0\n"
            "0.500000 0.500000 0.500000\n"
            "1.000000 1.000000 0.000000\n"
            "\n"
            "bulge: \"Also broken\" code: 4\n");
  EXPECT_EQ(checkReadInvariants(text, result), "");
  // An edit in between keeps them where they stood relative to their neighbours.
  Catalogue edited = result.catalogue;
  edited.definitions[0].name = "A2";
  const std::string rewritten = writeCatalogue(edited);
  EXPECT_NE(rewritten.find("bulge: \"A2\" code: 1\n"), std::string::npos);
  EXPECT_LT(rewritten.find("# notes"), rewritten.find("\"A2\""));
  EXPECT_LT(rewritten.find("\"A2\""), rewritten.find("\"Broken\""));
  EXPECT_LT(rewritten.find("\"Broken\""), rewritten.find("\"B\""));
}

TEST(FormatWrite, SkippedTextThatLooksLikeABomKeepsItsBytes) {
  // Found by the property tests: such a text, written first, would be read as a BOM.
  const std::string text = " \xEF\xBB\xBF junk\nbulge: \"A\" code: 1 angle: 0 0 0 0 1 1 0\n";
  const ReadResult result = readCatalogue(text);
  ASSERT_EQ(result.catalogue.skipped.size(), 1u);
  EXPECT_EQ(result.catalogue.skipped[0].text, "\xEF\xBB\xBF junk");
  const std::string written = writeCatalogue(result.catalogue);
  EXPECT_EQ(written.substr(0, 13), "\xEF\xBB\xBF\xEF\xBB\xBF junk\n\n");
  EXPECT_EQ(readCatalogue(written).catalogue.skipped.at(0).text, "\xEF\xBB\xBF junk");
  EXPECT_EQ(checkReadInvariants(text, result), "");
}

TEST(FormatWrite, CanonicalFileIsWrittenBackByteForByte) {
  const std::string file =
      readText(testing::testDataDir() / "format" / "valid" / "shortest_numbers.bulge_types");
  const ReadResult once = readCatalogue(file);
  const std::string canonical = writeCatalogue(once.catalogue);
  EXPECT_EQ(writeCatalogue(readCatalogue(canonical).catalogue), canonical);
  EXPECT_EQ(writeCatalogue(readCatalogue(defaultCatalogueText()).catalogue),
            defaultCatalogueText());
}

// --- JSON ----------------------------------------------------------------------

TEST(FormatJson, ListingShape) {
  const ReadResult result = readCatalogue(std::string(kGeneric) +
                                          "\nbulge: \"Bad\" code: 9 angle: 0 0 0 0\n"
                                          "bulge: \"Generic\" code: 6 angle: 0 0 0 0 1 1 0.125\n");
  const nlohmann::ordered_json listing =
      nlohmann::ordered_json::parse(listingToJson(result.catalogue, result.diagnostics));
  ASSERT_TRUE(listing.is_object());
  EXPECT_EQ(listing.size(), 2u);
  const nlohmann::ordered_json& bulges = listing.at("bulges");
  ASSERT_EQ(bulges.size(), 2u);
  EXPECT_EQ(bulges[0].dump(),
            R"({"name":"Generic","code":5,"sections":[{"angle":0,"keypoints":[[0,0,0.008335],)"
            R"([0.5,0.5,0.25],[1,1,0]]},{"angle":180,"keypoints":[[0,0,0],[1,1,0]]}]})");
  EXPECT_EQ(bulges[1].at("code"), 6);
  EXPECT_TRUE(bulges[1].at("sections")[0].at("keypoints")[1][0].is_number_integer());
  EXPECT_TRUE(bulges[1].at("sections")[0].at("keypoints")[1][2].is_number_float());

  const nlohmann::ordered_json& diagnostics = listing.at("diagnostics");
  ASSERT_EQ(diagnostics.size(), 2u);
  EXPECT_EQ(diagnostics[0].dump(),
            R"({"severity":"error","line":11,"column":22,"message":"section at angle 0 has 1 )"
            R"(keypoint; a section needs at least 2","bulge":"Bad","code":9})");
  EXPECT_EQ(diagnostics[1].at("severity"), "warning");
  EXPECT_EQ(diagnostics[1].at("line"), 12);
  EXPECT_EQ(diagnostics[1].at("bulge"), "Generic");

  const nlohmann::ordered_json with_skipped =
      nlohmann::ordered_json::parse(listingToJson(result.catalogue, result.diagnostics, true));
  ASSERT_EQ(with_skipped.at("skipped").size(), 1u);
  EXPECT_EQ(with_skipped.at("skipped")[0].at("text"), "bulge: \"Bad\" code: 9 angle: 0 0 0 0");
  EXPECT_EQ(with_skipped.at("skipped")[0].at("line"), 11);
}

TEST(FormatJson, NullsWhereNothingWasRead) {
  const ReadResult result = readCatalogue("junk\nbulge: \"A\" code: -3");
  const nlohmann::ordered_json d =
      nlohmann::ordered_json::parse(diagnosticsToJson(result.diagnostics));
  ASSERT_EQ(d.size(), 2u);
  EXPECT_TRUE(d[0].at("bulge").is_null());
  EXPECT_TRUE(d[0].at("code").is_null());
  EXPECT_EQ(d[1].at("bulge"), "A");
  EXPECT_TRUE(d[1].at("code").is_null());
  EXPECT_EQ(d[1].at("column"), 18);
}

TEST(FormatJson, SkippedBytesStayValidJson) {
  const ReadResult result = readCatalogue("\xff\xfe junk");
  const std::string json = listingToJson(result.catalogue, result.diagnostics, true);
  const nlohmann::ordered_json parsed = nlohmann::ordered_json::parse(json);
  EXPECT_EQ(parsed.at("diagnostics")[0].at("message"),
            "text before the first 'bulge:' belongs to no bulge definition");
  EXPECT_EQ(parsed.at("skipped").size(), 1u);
}

TEST(FormatJson, DefinitionRoundTrip) {
  const Definition definition{"Deltoid", 8, {{0, {{0, 0, 0.02}, {0.15, 0.16, 0.06}, {1, 1, 0}}}}};
  const std::string json = definitionToJson(definition);
  EXPECT_EQ(json, R"({"name":"Deltoid","code":8,"sections":[{"angle":0,"keypoints":[[0,0,0.02],)"
                  R"([0.15,0.16,0.06],[1,1,0]]}]})");
  const DefinitionParse parsed = definitionFromJson(json);
  ASSERT_TRUE(parsed.definition) << parsed.diagnostics.at(0).message;
  EXPECT_EQ(*parsed.definition, definition);
  EXPECT_FALSE(definitionFromJson("{").definition);
  EXPECT_FALSE(
      definitionFromJson(R"({"name":"A","sections":[{"angle":400,"keypoints":[]}]})").definition);
  EXPECT_EQ(definitionFromJson(R"({"name":"A","sections":[{"angle":0,"keypoints":[[0,1]]}]})")
                .diagnostics.at(0)
                .message,
            "field 'sections[0].keypoints[0]' must be an array of 3 numbers [p, x, y]");
}

}  // namespace
}  // namespace bulgekit
