// Catalogue edits (bulgekit/editing.h): every rule refused by name, nothing
// half done, skipped texts kept in place, and the keypoint parser's messages.
#include "bulgekit/editing.h"

#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <rapidcheck.h>
#include <rapidcheck/gtest.h>

#include "bulgekit/catalogue.h"
#include "bulgekit/format.h"

namespace bulgekit {
namespace {

// The result's error, empty when there is none.
template <typename Result>
std::string firstMessage(const Result& result) {
  const Diagnostic* error = firstError(result.diagnostics);
  return error ? error->message : std::string();
}

Definition flat(std::string name, std::int32_t code) {
  return Definition{std::move(name), code, flatSections()};
}

Catalogue catalogueOf(std::vector<Definition> definitions) {
  Catalogue catalogue;
  catalogue.definitions = std::move(definitions);
  return catalogue;
}

// Generic as the seed gives it, and a second bulge.
Catalogue sample() {
  Definition generic{"Generic",
                     5,
                     {Section{0, {{0, 0, 0.008335}, {0.5, 0.5, 0.25}, {1, 1, 0}}},
                      Section{180, {{0, 0, 0}, {1, 1, 0}}}}};
  return catalogueOf({generic, flat("Biceps", 9)});
}

// One good definition, one the reader skips, one good, one skipped at the end.
constexpr char kWithSkipped[] =
    "bulge: \"Good\" code: 1\nangle: 0\n0 0 0\n1 1 0\n\n"
    "bulge: \"Broken\" code: 7\nangle: 0\n0.5 0.5 0.1\n\n"
    "bulge: \"Also good\" code: 2\nangle: 90\n0 0 0\n1 1 0.25\n\n"
    "bulge: \"Broken at the end\" code: 8\nangle: 400\n0 0 0\n1 1 0\n";

void expectRefusedUnchanged(const Catalogue& before, const Catalogue& after,
                            const EditReport& report, const std::string& rule) {
  ASSERT_FALSE(report.ok());
  EXPECT_NE(firstMessage(report).find(rule), std::string::npos) << firstMessage(report);
  EXPECT_EQ(before, after);
}

TEST(EditingAdd, FlatWithTheNextFreeCode) {
  Catalogue catalogue = sample();
  const EditReport report = addDefinition(catalogue, "New one");
  ASSERT_TRUE(report.ok()) << firstMessage(report);
  EXPECT_EQ(report.code, 10);
  ASSERT_EQ(catalogue.definitions.size(), 3u);
  EXPECT_EQ(catalogue.definitions.back(), flat("New one", 10));
  EXPECT_EQ(writeDefinition(catalogue.definitions.back()),
            "bulge: \"New one\" code: 10\nangle: 0\n0.000000 0.000000 0.000000\n"
            "1.000000 1.000000 0.000000\n");
}

TEST(EditingAdd, IntoAnEmptyCatalogueTakesCodeZero) {
  Catalogue catalogue;
  const EditReport report = addDefinition(catalogue, "First");
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(report.code, 0);
}

TEST(EditingAdd, LikeCopiesTheSections) {
  Catalogue catalogue = sample();
  const EditReport report = addDefinition(catalogue, "Generic copy", 40, 5);
  ASSERT_TRUE(report.ok()) << firstMessage(report);
  EXPECT_EQ(report.code, 40);
  EXPECT_EQ(catalogue.definitions.back().sections, catalogue.definitions.front().sections);
}

TEST(EditingAdd, ReservedCodesAreNotHandedOut) {
  Catalogue catalogue = sample();
  const std::vector<std::int32_t> reserved{10, 11, 3};
  const EditReport report = addDefinition(catalogue, "New", std::nullopt, std::nullopt, reserved);
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(report.code, 12);
}

TEST(EditingAdd, RefusesEachRuleByName) {
  const Catalogue before = sample();
  Catalogue catalogue = before;
  expectRefusedUnchanged(before, catalogue, addDefinition(catalogue, "Again", 9),
                         "bulge code 9 is already used by \"Biceps\"");
  expectRefusedUnchanged(before, catalogue, addDefinition(catalogue, "Big", 2147483648LL),
                         "bulge code 2147483648 is out of range");
  expectRefusedUnchanged(before, catalogue, addDefinition(catalogue, "Neg", -1),
                         "bulge code -1 is out of range");
  expectRefusedUnchanged(before, catalogue, addDefinition(catalogue, ""), "bulge name is empty");
  expectRefusedUnchanged(before, catalogue, addDefinition(catalogue, "a\"b"), "double quote");
  expectRefusedUnchanged(before, catalogue, addDefinition(catalogue, std::string(256, 'x')),
                         "256 characters long");
  expectRefusedUnchanged(before, catalogue, addDefinition(catalogue, "tab\there"), "a tab");
  expectRefusedUnchanged(before, catalogue, addDefinition(catalogue, "Like", std::nullopt, 77),
                         "no bulge with code 77");
}

TEST(EditingAdd, WhenTheTopCodeIsTakenTheSmallestUnusedIsUsed) {
  Catalogue catalogue = catalogueOf({flat("Top", 2147483647), flat("Zero", 0)});
  const EditReport report = addDefinition(catalogue, "Next");
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(report.code, 1);
}

TEST(EditingAdd, DuplicateNameIsAWarning) {
  Catalogue catalogue = sample();
  const EditReport report = addDefinition(catalogue, "Biceps");
  ASSERT_TRUE(report.ok());
  const std::vector<std::string> warnings = warningMessages(report.diagnostics);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("also named \"Biceps\" (code 9)"), std::string::npos);
}

TEST(EditingRename, RenamesAndRefuses) {
  Catalogue catalogue = sample();
  ASSERT_TRUE(renameDefinition(catalogue, 9, "Biceps left").ok());
  EXPECT_EQ(catalogue.definitions[1].name, "Biceps left");
  const Catalogue before = catalogue;
  expectRefusedUnchanged(before, catalogue, renameDefinition(catalogue, 9, ""),
                         "bulge name is empty");
  expectRefusedUnchanged(before, catalogue, renameDefinition(catalogue, 3, "x"),
                         "no bulge with code 3");
}

TEST(EditingRecode, RecodesInPlace) {
  Catalogue catalogue = sample();
  const EditReport report = recodeDefinition(catalogue, 5, 100);
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(report.code, 100);
  EXPECT_EQ(catalogue.definitions[0].code, 100);
  EXPECT_EQ(catalogue.definitions[0].name, "Generic");
  EXPECT_TRUE(recodeDefinition(catalogue, 100, 100).ok());
  const Catalogue before = catalogue;
  expectRefusedUnchanged(before, catalogue, recodeDefinition(catalogue, 100, 9),
                         "bulge code 9 is already used by \"Biceps\"");
  expectRefusedUnchanged(before, catalogue, recodeDefinition(catalogue, 100, -4), "out of range");
  expectRefusedUnchanged(before, catalogue, recodeDefinition(catalogue, 5, 6),
                         "no bulge with code 5");
}

TEST(EditingReplace, ChecksTheWholeDefinition) {
  Catalogue catalogue = sample();
  Definition edited = catalogue.definitions[1];
  edited.sections[0].keypoints[1].y = 0.5;
  ASSERT_TRUE(replaceDefinition(catalogue, 9, edited).ok());
  EXPECT_EQ(catalogue.definitions[1], edited);
  const Catalogue before = catalogue;
  Definition bad = edited;
  bad.sections[0].keypoints[0].p = 1.5;
  expectRefusedUnchanged(before, catalogue, replaceDefinition(catalogue, 9, bad),
                         "keypoint p = 1.5 is outside [0, 1]");
  Definition clash = edited;
  clash.code = 5;
  expectRefusedUnchanged(before, catalogue, replaceDefinition(catalogue, 9, clash),
                         "already used by \"Generic\"");
}

TEST(EditingSetSection, ReplacesOrInsertsInAngleOrder) {
  Catalogue catalogue = sample();
  ASSERT_TRUE(setSection(catalogue, 5, 90, {{0, 0, 0}, {0.5, 0.5, 0.1}, {1, 1, 0}}).ok());
  const auto& sections = catalogue.definitions[0].sections;
  ASSERT_EQ(sections.size(), 3u);
  EXPECT_EQ(sections[0].angle, 0);
  EXPECT_EQ(sections[1].angle, 90);
  EXPECT_EQ(sections[1].keypoints.size(), 3u);
  EXPECT_EQ(sections[2].angle, 180);
  ASSERT_TRUE(setSection(catalogue, 5, 180, {{0, 0, 0.5}, {1, 1, 0.5}}).ok());
  EXPECT_EQ(catalogue.definitions[0].sections[2].keypoints[0].y, 0.5);
  ASSERT_TRUE(setSection(catalogue, 5, 270, {{0, 0, 0}, {1, 1, 0}}).ok());
  EXPECT_EQ(catalogue.definitions[0].sections.back().angle, 270);
}

TEST(EditingSetSection, RefusesEachRuleByName) {
  const Catalogue before = sample();
  Catalogue catalogue = before;
  const std::vector<Keypoint> two{{0, 0, 0}, {1, 1, 0}};
  expectRefusedUnchanged(before, catalogue, setSection(catalogue, 5, 361, two),
                         "angle 361 is out of range");
  expectRefusedUnchanged(before, catalogue, setSection(catalogue, 5, -1, two),
                         "angle -1 is out of range");
  expectRefusedUnchanged(before, catalogue, setSection(catalogue, 5, 360, two),
                         "angles 0 and 360 name the same place");
  expectRefusedUnchanged(before, catalogue, setSection(catalogue, 5, 90, {{0, 0, 0}}),
                         "section at angle 90 has 1 keypoint; a section needs at least 2");
  expectRefusedUnchanged(before, catalogue,
                         setSection(catalogue, 5, 90, {{0.5, 0, 0}, {0.2, 1, 0}}),
                         "keypoint p = 0.2 is less than the p = 0.5 before it");
  expectRefusedUnchanged(before, catalogue, setSection(catalogue, 5, 90, {{0, 0, 0}, {1.5, 1, 0}}),
                         "keypoint p = 1.5 is outside [0, 1]");
  expectRefusedUnchanged(before, catalogue,
                         setSection(catalogue, 5, 90, {{0, 0, 0}, {1, 1, std::nan("")}}),
                         "not a finite number");
  expectRefusedUnchanged(before, catalogue, setSection(catalogue, 6, 90, two),
                         "no bulge with code 6");
}

TEST(EditingRemoveSection, NeverTheLast) {
  Catalogue catalogue = sample();
  ASSERT_TRUE(removeSection(catalogue, 5, 180).ok());
  EXPECT_EQ(catalogue.definitions[0].sections.size(), 1u);
  const Catalogue before = catalogue;
  expectRefusedUnchanged(before, catalogue, removeSection(catalogue, 5, 0),
                         "it is the last one, and a bulge needs at least one section");
  expectRefusedUnchanged(before, catalogue, removeSection(catalogue, 5, 90),
                         "has no section at angle 90; its sections are at 0");
}

TEST(EditingKeypoints, SetAddRemove) {
  Catalogue catalogue = sample();
  ASSERT_TRUE(setKeypoint(catalogue, 5, 0, 1, {0.5, 0.5, 0.3}).ok());
  EXPECT_EQ(catalogue.definitions[0].sections[0].keypoints[1], (Keypoint{0.5, 0.5, 0.3}));
  ASSERT_TRUE(addKeypoint(catalogue, 5, 0, {0.75, 0.75, 0.1}).ok());
  auto keypoints = catalogue.definitions[0].sections[0].keypoints;
  ASSERT_EQ(keypoints.size(), 4u);
  EXPECT_EQ(keypoints[2], (Keypoint{0.75, 0.75, 0.1}));
  // Equal p goes after the existing one.
  ASSERT_TRUE(addKeypoint(catalogue, 5, 0, {0.5, 0.6, 0.2}).ok());
  EXPECT_EQ(catalogue.definitions[0].sections[0].keypoints[2], (Keypoint{0.5, 0.6, 0.2}));
  ASSERT_TRUE(addKeypoint(catalogue, 5, 0, {0, 0, 0.1}, 0).ok());
  EXPECT_EQ(catalogue.definitions[0].sections[0].keypoints[0], (Keypoint{0, 0, 0.1}));
  ASSERT_TRUE(removeKeypoint(catalogue, 5, 0, 0).ok());
  EXPECT_EQ(catalogue.definitions[0].sections[0].keypoints.size(), 5u);
}

TEST(EditingKeypoints, RefusesEachRuleByName) {
  const Catalogue before = sample();
  Catalogue catalogue = before;
  expectRefusedUnchanged(before, catalogue, setKeypoint(catalogue, 5, 0, 3, {1, 1, 0}),
                         "has 3 keypoints, numbered from 0; there is no keypoint 3");
  expectRefusedUnchanged(before, catalogue, setKeypoint(catalogue, 5, 0, 0, {0.9, 0, 0}),
                         "keypoint p = 0.5 is less than the p = 0.9 before it");
  expectRefusedUnchanged(before, catalogue, addKeypoint(catalogue, 5, 0, {0.2, 0, 0}, 3),
                         "keypoint p = 0.2 is less than the p = 1 before it");
  expectRefusedUnchanged(before, catalogue, addKeypoint(catalogue, 5, 0, {0.2, 0, 0}, 9),
                         "there is no keypoint 9");
  expectRefusedUnchanged(before, catalogue, removeKeypoint(catalogue, 5, 180, 0),
                         "section at angle 180 has 1 keypoint; a section needs at least 2");
  expectRefusedUnchanged(before, catalogue, removeKeypoint(catalogue, 5, 45, 0),
                         "has no section at angle 45");
  expectRefusedUnchanged(before, catalogue, addKeypoint(catalogue, 5, 0, {-0.1, 0, 0}),
                         "keypoint p = -0.1 is outside [0, 1]");
}

TEST(EditingRemove, RemovesAndRefusesAMissingCode) {
  Catalogue catalogue = sample();
  ASSERT_TRUE(removeDefinition(catalogue, 5).ok());
  ASSERT_EQ(catalogue.definitions.size(), 1u);
  EXPECT_EQ(catalogue.definitions[0].code, 9);
  const Catalogue before = catalogue;
  expectRefusedUnchanged(before, catalogue, removeDefinition(catalogue, 5), "no bulge with code 5");
}

TEST(EditingSkippedTexts, StayWhereTheyStoodThroughRemoveAndAdd) {
  const ReadResult read = readCatalogue(kWithSkipped);
  ASSERT_EQ(read.catalogue.definitions.size(), 2u);
  ASSERT_EQ(read.catalogue.skipped.size(), 2u);
  Catalogue catalogue = read.catalogue;

  // Removing "Good" leaves "Broken" first, then "Also good", then the broken tail.
  ASSERT_TRUE(removeDefinition(catalogue, 1).ok());
  std::string text = writeCatalogue(catalogue);
  const auto broken = text.find("\"Broken\"");
  const auto also = text.find("\"Also good\"");
  const auto tail = text.find("\"Broken at the end\"");
  ASSERT_NE(broken, std::string::npos);
  EXPECT_LT(broken, also);
  EXPECT_LT(also, tail);
  EXPECT_NE(text.find(read.catalogue.skipped[0].text), std::string::npos);
  EXPECT_NE(text.find(read.catalogue.skipped[1].text), std::string::npos);

  // A new definition goes at the very end of the file.
  ASSERT_TRUE(addDefinition(catalogue, "Last").ok());
  text = writeCatalogue(catalogue);
  EXPECT_LT(text.find("\"Broken at the end\""), text.find("\"Last\""));

  // Removing "Also good": "Broken" still comes before what follows it.
  ASSERT_TRUE(removeDefinition(catalogue, 2).ok());
  text = writeCatalogue(catalogue);
  EXPECT_LT(text.find("\"Broken\""), text.find("\"Broken at the end\""));
  EXPECT_LT(text.find("\"Broken at the end\""), text.find("\"Last\""));
  const ReadResult again = readCatalogue(text);
  EXPECT_EQ(again.catalogue.skipped.size(), 2u);
  EXPECT_EQ(again.catalogue.definitions, catalogue.definitions);
}

TEST(EditingSkippedTexts, InsertGoesAfterTheTextsStandingAtItsIndex) {
  Catalogue catalogue = readCatalogue(kWithSkipped).catalogue;
  // "Broken" stood before "Also good" (index 1).
  ASSERT_EQ(catalogue.skipped[0].before, 1u);
  ASSERT_TRUE(insertDefinition(catalogue, 1, flat("Inserted", 50)).ok());
  EXPECT_EQ(catalogue.definitions[1].name, "Inserted");
  EXPECT_EQ(catalogue.skipped[0].before, 1u);
  EXPECT_EQ(catalogue.skipped[1].before, 3u);
  ASSERT_TRUE(insertDefinition(catalogue, 0, flat("Front", 51)).ok());
  EXPECT_EQ(catalogue.skipped[0].before, 2u);
  const std::string text = writeCatalogue(catalogue);
  EXPECT_LT(text.find("\"Front\""), text.find("\"Good\""));
  EXPECT_LT(text.find("\"Good\""), text.find("\"Broken\""));
  EXPECT_LT(text.find("\"Broken\""), text.find("\"Inserted\""));
  EXPECT_LT(text.find("\"Inserted\""), text.find("\"Also good\""));
}

TEST(EditingNextFreeCode, CountsReservedCodes) {
  const Catalogue catalogue = sample();
  EXPECT_EQ(nextFreeCode(catalogue, std::vector<std::int32_t>{}), nextFreeCode(catalogue));
  EXPECT_EQ(nextFreeCode(catalogue, std::vector<std::int32_t>{20}), 21);
  EXPECT_EQ(nextFreeCode(Catalogue{}, std::vector<std::int32_t>{2147483647, 0, 1}), 2);
  EXPECT_EQ(nextFreeCode(Catalogue{}, std::vector<std::int32_t>{-5}), 0);
}

TEST(EditingParseKeypoints, ReadsItems) {
  const KeypointParse parse = parseKeypoints("0 0 0; 0.5 .5 1e-3;\t1 1 -0.25 ;");
  ASSERT_TRUE(parse.ok()) << firstMessage(parse);
  ASSERT_EQ(parse.keypoints.size(), 3u);
  EXPECT_EQ(parse.keypoints[1], (Keypoint{0.5, 0.5, 0.001}));
  EXPECT_EQ(parse.keypoints[2], (Keypoint{1, 1, -0.25}));
  EXPECT_EQ(parseKeypoints("0 0 0\n1 1 0").keypoints.size(), 2u);
}

TEST(EditingParseKeypoints, NamesTheItemAtFault) {
  auto errorOf = [](std::string_view text) {
    const KeypointParse parse = parseKeypoints(text);
    EXPECT_FALSE(parse.ok());
    EXPECT_TRUE(parse.keypoints.empty());
    return firstMessage(parse);
  };
  EXPECT_EQ(errorOf("0 0 0; 0.5 abc 1"),
            "keypoint 2 (\"0.5 abc 1\"): 'abc' is not a decimal number");
  EXPECT_EQ(errorOf("0 0 0; 1 1"), "keypoint 2 (\"1 1\"): expected three numbers p x y, found 2");
  EXPECT_EQ(errorOf("0 0 0 0"), "keypoint 1 (\"0 0 0 0\"): expected three numbers p x y, found 4");
  EXPECT_EQ(errorOf("nan 0 0"), "keypoint 1 (\"nan 0 0\"): 'nan' is not a finite number");
  EXPECT_EQ(errorOf("0 inf 0"), "keypoint 1 (\"0 inf 0\"): 'inf' is not a finite number");
  EXPECT_EQ(errorOf("0x1 0 0"), "keypoint 1 (\"0x1 0 0\"): '0x1' is not a decimal number");
  EXPECT_EQ(errorOf("0 0 1e999"),
            "keypoint 1 (\"0 0 1e999\"): '1e999' is out of the range of a double");
  EXPECT_NE(errorOf(" ; ;").find("no keypoints given"), std::string::npos);
  EXPECT_EQ(firstMessage(parseKeypoint("0.5 0.5")),
            "keypoint \"0.5 0.5\": expected three numbers p x y, found 2");
  EXPECT_EQ(parseKeypoint(" 0.5 0.5 0.1 ").keypoints.at(0), (Keypoint{0.5, 0.5, 0.1}));
}

// A generated edit: which function, and its arguments (drawn small, so that
// both accepted and refused edits are common).
RC_GTEST_PROP(EditingProperty, EveryEditLeavesAValidCatalogueOrChangesNothing, ()) {
  Catalogue catalogue = sample();
  const int steps = *rc::gen::inRange(1, 30);
  for (int step = 0; step < steps; ++step) {
    const Catalogue before = catalogue;
    const std::int32_t code = *rc::gen::element(0, 5, 9, 10, 11, 12);
    const std::int64_t angle = *rc::gen::element<std::int64_t>(0, 90, 180, 360, 400);
    const std::size_t index = *rc::gen::inRange<std::size_t>(0, 4);
    const Keypoint keypoint{*rc::gen::element(0.0, 0.25, 0.5, 1.0, 1.5),
                            *rc::gen::element(0.0, 0.5, 1.0), *rc::gen::element(0.0, 0.1)};
    EditReport report;
    switch (*rc::gen::inRange(0, 10)) {
      case 0:
        report = addDefinition(catalogue, *rc::gen::element<std::string>("A", "B", ""),
                               *rc::gen::element<std::optional<std::int64_t>>(std::nullopt, 9, 11),
                               *rc::gen::element<std::optional<std::int32_t>>(std::nullopt, 5, 7));
        break;
      case 1:
        report = renameDefinition(catalogue, code, *rc::gen::element<std::string>("R", "x\"y"));
        break;
      case 2:
        report = recodeDefinition(catalogue, code, *rc::gen::element<std::int64_t>(5, 9, 13, -1));
        break;
      case 3:
        report = setSection(catalogue, code, angle, {{0, 0, 0}, keypoint});
        break;
      case 4:
        report = removeSection(catalogue, code, angle);
        break;
      case 5:
        report = setKeypoint(catalogue, code, angle, index, keypoint);
        break;
      case 6:
        report = addKeypoint(catalogue, code, angle, keypoint);
        break;
      case 7:
        report = removeKeypoint(catalogue, code, angle, index);
        break;
      case 8:
        report = removeDefinition(catalogue, code);
        break;
      default:
        report = addKeypoint(catalogue, code, angle, keypoint, index);
        break;
    }
    if (report.ok()) {
      RC_ASSERT(checkCatalogue(catalogue).ok());
      // What was accepted is what the file will hold: it reads back the same.
      RC_ASSERT(readCatalogue(writeCatalogue(catalogue)).catalogue == catalogue);
    } else {
      RC_ASSERT(catalogue == before);
      RC_ASSERT(!firstMessage(report).empty());
    }
  }
}

}  // namespace
}  // namespace bulgekit
