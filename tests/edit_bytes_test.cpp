// Edits that keep bytes (docs/format.md, "Edits keep bytes"): each edit of
// bulgekit/editing.h and bulgekit/merge.h, saved by writeEditedCatalogue(),
// changes exactly the lines of the definition it edits in a catalogue written
// by hand (tests/support/hand_made_catalogue.h); every expected file below is
// the original's parts with that one definition written out by hand.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bulgekit/catalogue.h"
#include "bulgekit/editing.h"
#include "bulgekit/format.h"
#include "bulgekit/merge.h"
#include "hand_made_catalogue.h"
#include "test_support.h"

namespace bulgekit {
namespace {

using namespace testing::hand_made;

Catalogue handMade() {
  ReadResult read = readCatalogue(file());
  EXPECT_EQ(read.catalogue.definitions.size(), 3u);
  EXPECT_EQ(read.catalogue.skipped.size(), 1u);
  return read.catalogue;
}

// The same text, with the definitions in `parts` in place of the original's.
std::string expected(const std::string& a, const std::string& b, const std::string& c) {
  return a + kGapA + b + kGapB + kBroken + kGapBroken + c + kEnd;
}

// The same definitions and the same skipped texts in the same places (their
// diagnostics' lines may move).
void expectReadsAs(const std::string& text, const Catalogue& catalogue) {
  const Catalogue back = readCatalogue(text).catalogue;
  EXPECT_EQ(back.definitions, catalogue.definitions);
  ASSERT_EQ(back.skipped.size(), catalogue.skipped.size());
  for (std::size_t i = 0; i < back.skipped.size(); ++i) {
    EXPECT_EQ(back.skipped[i].text, catalogue.skipped[i].text);
    EXPECT_EQ(back.skipped[i].before, catalogue.skipped[i].before);
  }
}

void expectSaved(const Catalogue& edited, const std::string& want) {
  const std::string written = writeEditedCatalogue(edited);
  EXPECT_EQ(written, want);
  // The file reads as the edited catalogue: the edit and nothing else.
  expectReadsAs(written, edited);
}

TEST(EditBytes, NoEditWritesTheFileBackByteForByte) {
  const Catalogue catalogue = handMade();
  EXPECT_EQ(writeEditedCatalogue(catalogue), file());
  // The canonical writer is unchanged: the definitions canonical, LF.
  EXPECT_NE(writeCatalogue(catalogue), file());
  EXPECT_NE(writeCatalogue(catalogue).find("bulge: \"C\" code: 3\nangle: 0\n0.000000 "),
            std::string::npos);
}

TEST(EditBytes, SharedTextIsKeptAsTheSourceWithoutACopy) {
  auto text = std::make_shared<const std::string>(file());
  const std::string* const bytes = text.get();
  const ReadResult shared = readCatalogue(text);
  EXPECT_EQ(shared.catalogue.source.get(), bytes);
  // It reads exactly as the copying overload does, and edits keep its bytes the same way.
  const ReadResult copied = readCatalogue(std::string_view(file()));
  EXPECT_NE(copied.catalogue.source.get(), bytes);
  EXPECT_EQ(shared.catalogue.definitions, copied.catalogue.definitions);
  EXPECT_EQ(shared.diagnostics.size(), copied.diagnostics.size());
  EXPECT_EQ(writeEditedCatalogue(shared.catalogue), file());
  // A null text is an empty file.
  const ReadResult none = readCatalogue(std::shared_ptr<const std::string>());
  EXPECT_TRUE(none.catalogue.definitions.empty());
  ASSERT_TRUE(none.catalogue.source);
  EXPECT_TRUE(none.catalogue.source->empty());
}

TEST(EditBytes, RenameRewritesOnlyThatDefinition) {
  Catalogue catalogue = handMade();
  ASSERT_TRUE(renameDefinition(catalogue, 2, "Bee").ok());
  expectSaved(catalogue, expected(kA,
                                  "bulge: \"Bee\" code: 2\r\nangle: 0\r\n"
                                  "0.000000 0.000000 0.000000\r\n1.000000 1.000000 0.250000",
                                  kC));
}

TEST(EditBytes, RecodeRewritesOnlyThatDefinition) {
  Catalogue catalogue = handMade();
  ASSERT_TRUE(recodeDefinition(catalogue, 2, 20).ok());
  expectSaved(catalogue, expected(kA,
                                  "bulge: \"B\" code: 20\r\nangle: 0\r\n"
                                  "0.000000 0.000000 0.000000\r\n1.000000 1.000000 0.250000",
                                  kC));
}

TEST(EditBytes, SectionRewritesOnlyThatDefinition) {
  Catalogue catalogue = handMade();
  ASSERT_TRUE(setSection(catalogue, 3, 90, {{0, 0, 0}, {1, 1, 0.5}}).ok());
  expectSaved(catalogue, expected(kA, kB,
                                  "bulge: \"C\" code: 3\r\nangle: 0\r\n"
                                  "0.000000 0.000000 0.000000\r\n1.000000 1.000000 0.000000\r\n"
                                  "\r\nangle: 90\r\n"
                                  "0.000000 0.000000 0.000000\r\n1.000000 1.000000 0.500000"));
  Catalogue removed = handMade();
  ASSERT_TRUE(removeSection(removed, 3, 0).ok());
  expectSaved(removed, expected(kA, kB,
                                "bulge: \"C\" code: 3\r\nangle: 90\r\n"
                                "0.000000 0.000000 0.000000\r\n1.000000 1.000000 0.100000"));
}

TEST(EditBytes, KeypointEditsRewriteOnlyThatDefinition) {
  const std::string a_head = "bulge: \"A\" code: 1\r\nangle: 0\r\n0.000000 0.000000 0.000000\r\n";
  Catalogue set = handMade();
  ASSERT_TRUE(setKeypoint(set, 1, 0, 1, {0.5, 0.5, 0.2}).ok());
  expectSaved(
      set, expected(a_head + "0.500000 0.500000 0.200000\r\n1.000000 1.000000 0.000000", kB, kC));
  Catalogue added = handMade();
  ASSERT_TRUE(addKeypoint(added, 1, 0, {0.75, 0.75, 0}).ok());
  expectSaved(added,
              expected(a_head + "0.500000 0.500000 0.100000\r\n0.750000 0.750000 0.000000\r\n"
                                "1.000000 1.000000 0.000000",
                       kB, kC));
  Catalogue removed = handMade();
  ASSERT_TRUE(removeKeypoint(removed, 1, 0, 1).ok());
  expectSaved(removed, expected(a_head + "1.000000 1.000000 0.000000", kB, kC));
}

TEST(EditBytes, ReplaceRewritesOnlyThatDefinitionAndTheSameIsNoChange) {
  Catalogue catalogue = handMade();
  Definition b = *findDefinition(catalogue, 2);
  b.source.reset();  // as the browser sends it back: no place of its own
  ASSERT_TRUE(replaceDefinition(catalogue, 2, b).ok());
  EXPECT_EQ(writeEditedCatalogue(catalogue), file());
  b.sections[0].keypoints[1].y = 0.5;
  ASSERT_TRUE(replaceDefinition(catalogue, 2, b).ok());
  expectSaved(catalogue, expected(kA,
                                  "bulge: \"B\" code: 2\r\nangle: 0\r\n"
                                  "0.000000 0.000000 0.000000\r\n1.000000 1.000000 0.500000",
                                  kC));
}

TEST(EditBytes, ZeroToMinusZeroIsAChange) {
  Catalogue catalogue = handMade();
  ASSERT_TRUE(setKeypoint(catalogue, 2, 0, 0, {0, -0.0, 0}).ok());
  expectSaved(catalogue, expected(kA,
                                  "bulge: \"B\" code: 2\r\nangle: 0\r\n"
                                  "0.000000 -0.000000 0.000000\r\n1.000000 1.000000 0.250000",
                                  kC));
}

TEST(EditBytes, AddGoesAtTheEndAfterOneBlankLineWithANewCode) {
  Catalogue catalogue = handMade();
  const EditReport report = addDefinition(catalogue, "D");
  ASSERT_TRUE(report.ok());
  // 12 is the skipped definition's: the new one gets 13, not 4 nor 12.
  EXPECT_EQ(report.code, 13);
  expectSaved(catalogue, file() + kEnd + kFlatD + kEnd);
}

TEST(EditBytes, RemoveTakesItsTextAndTheBlankLinesBeforeIt) {
  // A, B, broken, C: removing A leaves B, broken, C, each as written.
  Catalogue first = handMade();
  ASSERT_TRUE(removeDefinition(first, 1).ok());
  expectSaved(first, kB + kGapB + kBroken + kGapBroken + kC + kEnd);
  Catalogue middle = handMade();
  ASSERT_TRUE(removeDefinition(middle, 2).ok());
  expectSaved(middle, kA + kGapB + kBroken + kGapBroken + kC + kEnd);
  Catalogue last = handMade();
  ASSERT_TRUE(removeDefinition(last, 3).ok());
  expectSaved(last, kA + kGapA + kB + kGapB + kBroken + kEnd);
}

TEST(EditBytes, MergeAndCopyAppendOnlyWhatTheyBring) {
  const Catalogue incoming =
      readCatalogue("bulge: \"E\" code: 2\nangle: 0\n0 0 0\n1 1 .5\n").catalogue;
  const std::string e13 =
      "bulge: \"E\" code: 13\r\nangle: 0\r\n0.000000 0.000000 0.000000\r\n"
      "1.000000 1.000000 0.500000";
  const MergeResult merged = mergeCatalogues(handMade(), incoming);
  ASSERT_TRUE(merged.ok()) << firstError(merged.diagnostics)->message;
  expectSaved(merged.catalogue, file() + kEnd + e13 + kEnd);
  const std::int32_t codes[] = {2};
  const MergeResult copied = copyDefinitions(handMade(), incoming, codes);
  ASSERT_TRUE(copied.ok()) << firstError(copied.diagnostics)->message;
  expectSaved(copied.catalogue, file() + kEnd + e13 + kEnd);
}

TEST(EditBytes, AnLfFileGetsLfAndNoFinalNewlineIsKept) {
  const std::string text = "bulge: \"A\" code: 1\nangle: 0\n0 0 0\n1 1 0";  // no final newline
  Catalogue catalogue = readCatalogue(text).catalogue;
  ASSERT_TRUE(addDefinition(catalogue, "N").ok());
  EXPECT_EQ(writeEditedCatalogue(catalogue),
            text +
                "\n\nbulge: \"N\" code: 2\nangle: 0\n0.000000 0.000000 0.000000\n"
                "1.000000 1.000000 0.000000\n");
  // A BOM and the leading blank lines stay where they are.
  const std::string bom = "\xEF\xBB\xBF\n\nbulge: \"A\" code: 1\nangle: 0\n0 0 0\n1 1 0\n";
  Catalogue with_bom = readCatalogue(bom).catalogue;
  ASSERT_TRUE(renameDefinition(with_bom, 1, "Z").ok());
  EXPECT_EQ(writeEditedCatalogue(with_bom),
            "\xEF\xBB\xBF\n\nbulge: \"Z\" code: 1\nangle: 0\n0.000000 0.000000 0.000000\n"
            "1.000000 1.000000 0.000000\n");
}

// Every file of the reader's corpus, valid or not, is written back byte for
// byte when nothing is edited, and renaming its first definition changes
// only that definition's bytes; except where the reader gave a duplicate a
// new code, which a save then writes (docs/format.md).
TEST(EditBytes, TheCorpusIsWrittenBackAsItIs) {
  namespace fs = std::filesystem;
  std::size_t files = 0;
  for (const char* kind : {"valid", "invalid"}) {
    const fs::path folder = fs::path(BULGEKIT_SOURCE_DIR) / "tests" / "data" / "format" / kind;
    for (const auto& entry : fs::directory_iterator(folder)) {
      if (entry.path().extension() != ".bulge_types") continue;
      ++files;
      const std::string text = testing::readText(entry.path());
      Catalogue catalogue = readCatalogue(text).catalogue;
      bool recoded = false;
      for (const Diagnostic& d : readCatalogue(text).diagnostics) {
        recoded = recoded || d.message.find("gets the new code") != std::string::npos;
      }
      if (recoded) continue;
      EXPECT_EQ(writeEditedCatalogue(catalogue), text) << entry.path();
      if (catalogue.definitions.empty()) continue;
      Definition& first = catalogue.definitions.front();
      ASSERT_TRUE(first.source.has_value());
      ASSERT_TRUE(renameDefinition(catalogue, first.code, "Renamed").ok());
      const std::string written = writeEditedCatalogue(catalogue);
      SCOPED_TRACE(entry.path().string());
      expectReadsAs(written, catalogue);
      const std::string canonical = writeDefinition(catalogue.definitions.front());
      std::string crlf;
      for (char c : canonical) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
      const bool has_crlf =
          text.find("\r\n") != std::string::npos && text.find("\r\n") + 1 == text.find('\n');
      const std::string& definition_text = has_crlf ? crlf : canonical;
      // Before the first definition and after it, the bytes are the original's.
      const SourceSpan& span = *catalogue.definitions.front().source;
      EXPECT_EQ(written.substr(0, span.offset), text.substr(0, span.offset)) << entry.path();
      const std::string rest = text.substr(span.offset + span.size);
      ASSERT_GE(written.size(), rest.size()) << entry.path();
      // (A file that ends right after it, or without a line break, gets one.)
      if (rest.find('\n') != std::string::npos) {
        EXPECT_EQ(written.substr(written.size() - rest.size()), rest) << entry.path();
        EXPECT_EQ(written.substr(span.offset, written.size() - rest.size() - span.offset),
                  definition_text.substr(0, definition_text.size() - (has_crlf ? 2 : 1)))
            << entry.path();
      }
    }
  }
  EXPECT_GT(files, 50u);
}

TEST(EditBytes, SkippedCodesAreReserved) {
  Catalogue catalogue = handMade();
  const Catalogue before = catalogue;
  const EditReport recode = recodeDefinition(catalogue, 2, 12);
  ASSERT_FALSE(recode.ok());
  EXPECT_NE(firstError(recode.diagnostics)->message.find("\"Broken\" at line 13"),
            std::string::npos)
      << firstError(recode.diagnostics)->message;
  EXPECT_NE(firstError(recode.diagnostics)->message.find("angle 400 is out of range"),
            std::string::npos)
      << firstError(recode.diagnostics)->message;
  EXPECT_FALSE(addDefinition(catalogue, "Twelve", 12).ok());
  EXPECT_EQ(catalogue, before);
  EXPECT_EQ(nextFreeCode(catalogue), 13);
  EXPECT_EQ(usedCodes(catalogue), (std::vector<std::int32_t>{1, 2, 3, 12}));
}

TEST(EditBytes, ADuplicateNameIsAWarning) {
  Catalogue catalogue = handMade();
  const EditReport added = addDefinition(catalogue, "B");
  ASSERT_TRUE(added.ok());
  ASSERT_EQ(warningMessages(added.diagnostics).size(), 1u);
  EXPECT_EQ(warningMessages(added.diagnostics)[0], "another bulge is also named \"B\" (code 2)");
  const EditReport renamed = renameDefinition(catalogue, 3, "A");
  ASSERT_TRUE(renamed.ok());
  ASSERT_EQ(warningMessages(renamed.diagnostics).size(), 1u);
  EXPECT_EQ(warningMessages(renamed.diagnostics)[0], "another bulge is also named \"A\" (code 1)");
}

}  // namespace
}  // namespace bulgekit
