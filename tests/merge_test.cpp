// Merging catalogues (bulgekit/merge.h): kept once, clashes recoded with a
// remap table, chosen codes, and scenes copied with the remap applied.
#include "bulgekit/merge.h"

#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <rapidcheck.h>
#include <rapidcheck/gtest.h>

#include "bulgekit/catalogue.h"
#include "bulgekit/editing.h"
#include "bulgekit/format.h"
#include "bulgekit/scene.h"
#include "test_support.h"

namespace bulgekit {
namespace {

namespace fs = std::filesystem;

// The merge's error, empty when there is none.
std::string errorOf(const MergeResult& merged) {
  const Diagnostic* error = firstError(merged.diagnostics);
  return error ? error->message : std::string();
}

Definition shaped(std::string name, std::int32_t code, double height) {
  return Definition{
      std::move(name), code, {Section{0, {{0, 0, 0}, {0.5, 0.5, height}, {1, 1, 0}}}}};
}

Catalogue catalogueOf(std::vector<Definition> definitions) {
  Catalogue catalogue;
  catalogue.definitions = std::move(definitions);
  return catalogue;
}

TEST(MergeCatalogues, AddsKeepsAndRecodes) {
  const Catalogue target = catalogueOf({shaped("Generic", 5, 0.25), shaped("Forearm", 2, 0.1)});
  const Catalogue incoming = catalogueOf({
      shaped("Generic", 5, 0.25),  // the same: kept once
      shaped("Biceps", 2, 0.3),    // code 2 is Forearm here: recoded
      shaped("Triceps", 7, 0.2),   // free: added as it is
      shaped("Forearm", 9, 0.1),   // the same shape under another code: matched
  });
  const MergeResult merged = mergeCatalogues(target, incoming);
  ASSERT_TRUE(merged.ok()) << errorOf(merged);
  ASSERT_EQ(merged.entries.size(), 4u);
  EXPECT_EQ(merged.entries[0].action, MergeAction::kKept);
  EXPECT_EQ(merged.entries[1].action, MergeAction::kRecoded);
  EXPECT_EQ(merged.entries[1].clash_with, "Forearm");
  // Greater than every code on both sides (target 5, 2; incoming up to 9).
  EXPECT_EQ(merged.entries[1].code, 10);
  EXPECT_EQ(merged.entries[2].action, MergeAction::kAdded);
  EXPECT_EQ(merged.entries[2].code, 7);
  EXPECT_EQ(merged.entries[3].action, MergeAction::kMatched);
  EXPECT_EQ(merged.entries[3].code, 2);
  EXPECT_EQ(merged.remap, (std::vector<CodeRemap>{{2, 10, "Biceps"}, {9, 2, "Forearm"}}));
  EXPECT_TRUE(merged.changed());
  ASSERT_EQ(merged.catalogue.definitions.size(), 4u);
  EXPECT_EQ(merged.catalogue.definitions[0], target.definitions[0]);
  EXPECT_EQ(merged.catalogue.definitions[1], target.definitions[1]);
  EXPECT_EQ(merged.catalogue.definitions[2], shaped("Biceps", 10, 0.3));
  EXPECT_EQ(merged.catalogue.definitions[3], shaped("Triceps", 7, 0.2));
  EXPECT_EQ(checkCatalogue(merged.catalogue).message(), "");
  EXPECT_EQ(formatRemap(merged.remap), "2 -> 10  \"Biceps\"\n9 -> 2  \"Forearm\"\n");
}

TEST(MergeCatalogues, SameNameOtherShapeIsADifferentBulge) {
  const Catalogue target = catalogueOf({shaped("Generic", 5, 0.25)});
  const MergeResult merged = mergeCatalogues(target, catalogueOf({shaped("Generic", 5, 0.5)}));
  ASSERT_TRUE(merged.ok());
  EXPECT_EQ(merged.entries[0].action, MergeAction::kRecoded);
  EXPECT_EQ(merged.entries[0].code, 6);
  EXPECT_EQ(merged.catalogue.definitions.size(), 2u);
}

TEST(MergeCatalogues, KeepsTheTargetsSkippedTextsInPlace) {
  const ReadResult read = readCatalogue(
      "bulge: \"A\" code: 1\nangle: 0\n0 0 0\n1 1 0\n\n"
      "bulge: \"Broken\" code: 3\nangle: 0\n0 0 0\n");
  ASSERT_EQ(read.catalogue.skipped.size(), 1u);
  const MergeResult merged = mergeCatalogues(read.catalogue, catalogueOf({shaped("B", 1, 0.1)}));
  ASSERT_TRUE(merged.ok());
  EXPECT_EQ(merged.catalogue.skipped, read.catalogue.skipped);
  const std::string text = writeCatalogue(merged.catalogue);
  EXPECT_LT(text.find("\"A\""), text.find("\"Broken\""));
  EXPECT_LT(text.find("\"Broken\""), text.find("\"B\""));
}

TEST(MergeCopyDefinitions, OnlyTheChosenCodes) {
  const Catalogue target = catalogueOf({shaped("Generic", 5, 0.25)});
  const Catalogue source =
      catalogueOf({shaped("One", 1, 0.1), shaped("Five", 5, 0.2), shaped("Nine", 9, 0.3)});
  const std::vector<std::int32_t> codes{5, 1, 5};
  const MergeResult copied = copyDefinitions(target, source, codes);
  ASSERT_TRUE(copied.ok()) << errorOf(copied);
  ASSERT_EQ(copied.entries.size(), 2u);
  EXPECT_EQ(copied.entries[0].name, "Five");
  EXPECT_EQ(copied.entries[0].code, 10);
  EXPECT_EQ(copied.entries[1].name, "One");
  EXPECT_EQ(copied.entries[1].code, 1);
  EXPECT_EQ(copied.remap, (std::vector<CodeRemap>{{5, 10, "Five"}}));

  const std::vector<std::int32_t> missing{1, 4};
  const MergeResult refused = copyDefinitions(target, source, missing);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(errorOf(refused), "no bulge with code 4 in the source catalogue");
  EXPECT_EQ(refused.catalogue, target);
}

TEST(MergeRemapCode, AppliesEveryEntryAtOnce) {
  const std::vector<CodeRemap> remap{{2, 7, "a"}, {7, 9, "b"}};
  EXPECT_EQ(remapCode(remap, 2), 7);
  EXPECT_EQ(remapCode(remap, 7), 9);
  EXPECT_EQ(remapCode(remap, 3), 3);
}

// Generated catalogues: a few definitions with small codes and shapes, so
// that names, shapes and codes collide often.
Catalogue generatedCatalogue() {
  const int count = *rc::gen::inRange(0, 8);
  Catalogue catalogue;
  for (int i = 0; i < count; ++i) {
    const std::int32_t code = *rc::gen::inRange(0, 12);
    if (findDefinition(catalogue, code)) continue;
    catalogue.definitions.push_back(shaped(*rc::gen::element<std::string>("A", "B", "C"), code,
                                           *rc::gen::element(0.0, 0.1, 0.2)));
  }
  return catalogue;
}

RC_GTEST_PROP(MergeProperty, MergingACatalogueIntoACopyOfItselfChangesNothing, ()) {
  const Catalogue catalogue = generatedCatalogue();
  const Catalogue copy = catalogue;
  const MergeResult merged = mergeCatalogues(copy, catalogue);
  RC_ASSERT(merged.ok());
  RC_ASSERT(merged.catalogue == catalogue);
  RC_ASSERT(merged.remap.empty());
  RC_ASSERT(!merged.changed());
  RC_ASSERT(writeCatalogue(merged.catalogue) == writeCatalogue(catalogue));
}

RC_GTEST_PROP(MergeProperty, EveryIncomingBulgeEndsUpUnderItsRemappedCode, ()) {
  const Catalogue target = generatedCatalogue();
  const Catalogue incoming = generatedCatalogue();
  const MergeResult merged = mergeCatalogues(target, incoming);
  RC_ASSERT(merged.ok());
  RC_ASSERT(checkCatalogue(merged.catalogue).ok());
  // The target is untouched, in place.
  RC_ASSERT(merged.catalogue.definitions.size() >= target.definitions.size());
  for (std::size_t i = 0; i < target.definitions.size(); ++i) {
    RC_ASSERT(merged.catalogue.definitions[i] == target.definitions[i]);
  }
  for (const Definition& definition : incoming.definitions) {
    const Definition* found =
        findDefinition(merged.catalogue, remapCode(merged.remap, definition.code));
    RC_ASSERT(found != nullptr);
    RC_ASSERT(found->name == definition.name);
    RC_ASSERT(found->sections == definition.sections);
  }
  // Merging the result again changes nothing more.
  const MergeResult again = mergeCatalogues(merged.catalogue, incoming);
  RC_ASSERT(again.catalogue == merged.catalogue);
}

// Two scenes of the demo arm: the elbow on code 2 and the shoulder on code 5.
void writeScenes(const fs::path& wire) {
  fs::create_directories(wire);
  for (const char* name : {"arm.gltf", "arm2.glb"}) {
    SceneDocument scene = makeDemoArmScene();
    BulgeAttributes elbow;
    elbow.code = 2;
    elbow.factor = 0.5;
    ASSERT_TRUE(assignBulge(scene, "elbow", elbow).ok());
    BulgeAttributes shoulder;
    shoulder.code = 5;
    ASSERT_TRUE(assignBulge(scene, "shoulder", shoulder).ok());
    ASSERT_TRUE(saveScene(scene, wire / name).ok());
  }
}

std::vector<BulgeReference> referencesOf(const fs::path& scene) {
  SceneLoadResult loaded = loadScene(scene);
  if (!loaded.document) return {};
  return bulgeReferences(*loaded.document);
}

TEST(MergeCopyScenes, AppliesTheRemapAndNeverOverwrites) {
  const fs::path dir = testing::makeScratchDir("merge_copy_scenes");
  writeScenes(dir / "from");
  const std::vector<CodeRemap> remap{{2, 10, "Biceps"}, {10, 11, "Other"}};

  const SceneCopyPlan plan = planSceneCopy(dir / "from", dir / "to", remap);
  ASSERT_TRUE(plan.ok());
  ASSERT_EQ(plan.scenes.size(), 2u);
  ASSERT_EQ(plan.joints.size(), 2u);
  EXPECT_EQ(plan.joints[0], (RemappedJoint{dir / "to" / "arm.gltf", "elbow", 2, 10}));
  EXPECT_FALSE(fs::exists(dir / "to"));

  const SceneCopyResult copied = copyScenes(dir / "from", dir / "to", remap);
  ASSERT_TRUE(copied.ok()) << copied.diagnostics.at(0).message;
  ASSERT_EQ(copied.written.size(), 2u);
  for (const char* name : {"arm.gltf", "arm2.glb"}) {
    const std::vector<BulgeReference> references = referencesOf(dir / "to" / name);
    ASSERT_EQ(references.size(), 2u) << name;
    for (const BulgeReference& reference : references) {
      // 2 went to 10 and stayed there: entries apply at once.
      EXPECT_EQ(reference.code, reference.joint == "elbow" ? 10 : 5) << name;
    }
    // The other attributes came along.
    SceneLoadResult loaded = loadScene(dir / "to" / name);
    for (const SceneSkin& skin : sceneSkins(*loaded.document)) {
      for (const RigJoint& joint : skin.skeleton.joints) {
        if (joint.name == "elbow") {
          ASSERT_TRUE(joint.bulge);
          EXPECT_EQ(joint.bulge->factor, 0.5);
        }
      }
    }
    EXPECT_EQ(
        referencesOf(dir / "from" / name).at(0).code + referencesOf(dir / "from" / name).at(1).code,
        7);
  }

  // Copying again: the scenes there are what the copy would write, so they
  // are identical and nothing is refused.
  const SceneCopyPlan again = planSceneCopy(dir / "from", dir / "to", remap);
  EXPECT_TRUE(again.ok());
  EXPECT_EQ(again.identical.size(), 2u);
  EXPECT_TRUE(again.scenes.empty());

  // A different scene of the same name is never overwritten.
  const std::string before = testing::readText(dir / "to" / "arm.gltf");
  const std::vector<CodeRemap> other{{2, 12, "Biceps"}};
  const SceneCopyResult refused = copyScenes(dir / "from", dir / "to", other);
  EXPECT_FALSE(refused.ok());
  EXPECT_TRUE(refused.written.empty());
  EXPECT_EQ(testing::readText(dir / "to" / "arm.gltf"), before);
}

TEST(MergeCopyScenes, AnUnreadableSceneStopsTheCopy) {
  const fs::path dir = testing::makeScratchDir("merge_copy_unreadable");
  writeScenes(dir / "from");
  testing::writeText(dir / "from" / "broken.gltf", "{ not json");
  const SceneCopyResult copied = copyScenes(dir / "from", dir / "to", {});
  EXPECT_FALSE(copied.ok());
  EXPECT_TRUE(copied.written.empty());
  EXPECT_FALSE(fs::exists(dir / "to" / "arm.gltf"));
}

}  // namespace
}  // namespace bulgekit
