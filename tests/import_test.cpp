// The import library (bulgekit/import.h, docs/import.md) on Debian's
// assimp-testmodels and on files made here: units, weights, joints, textures
// and hostile input. tests/cli/import_cli_test.sh compares against assimp.
#include "bulgekit/import.h"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "bulgekit/scene.h"
#include "test_support.h"

namespace bulgekit {
namespace {

using testing::makeScratchDir;
using testing::readText;
using testing::writeText;

const std::filesystem::path kModels = "/usr/share/assimp/models";

bool mentions(const std::vector<Diagnostic>& diagnostics, const std::string& text,
              Severity severity) {
  for (const Diagnostic& d : diagnostics)
    if (d.severity == severity && d.message.find(text) != std::string::npos) return true;
  return false;
}

ImportResult importOrFail(const std::filesystem::path& path, const ImportOptions& options = {}) {
  ImportResult result = importModel(path, "out.glb", options);
  for (const Diagnostic& d : result.diagnostics)
    EXPECT_NE(d.severity, Severity::kError) << d.message;
  return result;
}

TEST(Import, ScalesEveryPositionAndTranslationAlike) {
  ImportOptions unit;
  unit.scale = 1;
  ImportOptions tenth;
  tenth.scale = 0.1;
  const ImportResult a = importOrFail(kModels / "FBX/huesitos.fbx", unit);
  const ImportResult b = importOrFail(kModels / "FBX/huesitos.fbx", tenth);
  ASSERT_TRUE(a.document && b.document);
  const auto& pa = skinnedPrimitives(*a.document);
  const auto& pb = skinnedPrimitives(*b.document);
  ASSERT_EQ(pa.size(), 1u);
  ASSERT_EQ(pb.size(), 1u);
  ASSERT_EQ(pa[0].geometry.positions.size(), pb[0].geometry.positions.size());
  for (std::size_t i = 0; i < pa[0].geometry.positions.size(); ++i)
    EXPECT_NEAR(pb[0].geometry.positions[i], 0.1f * pa[0].geometry.positions[i], 1e-6);
  // Mid-animation, every node's world translation scales and its rotation does not.
  const auto ga = nodeGlobalTransforms(*a.document, 0, 0.5);
  const auto gb = nodeGlobalTransforms(*b.document, 0, 0.5);
  ASSERT_EQ(ga.size(), gb.size());
  for (std::size_t n = 0; n < ga.size(); ++n) {
    for (int i = 0; i < 12; ++i) EXPECT_NEAR(gb[n][i], ga[n][i], 1e-5) << "node " << n;
    for (int i = 12; i < 15; ++i) EXPECT_NEAR(gb[n][i], 0.1 * ga[n][i], 1e-5) << "node " << n;
  }
}

TEST(Import, FbxUnitsBecomeMetres) {
  const ImportResult result = importOrFail(kModels / "FBX/huesitos.fbx");
  EXPECT_DOUBLE_EQ(result.scale, 0.01);  // the file says UnitScaleFactor 1: centimetres
  EXPECT_NE(result.inventory.unit_source.find("UnitScaleFactor"), std::string::npos);
  const ImportResult x = importOrFail(kModels / "X/anim_test.x");
  EXPECT_DOUBLE_EQ(x.scale, 1.0);  // .x has no units
}

TEST(Import, KeepsAtMostTheAskedInfluencesSummingToOne) {
  for (int influences : {4, 8}) {
    ImportOptions options;
    options.max_influences = influences;
    const ImportResult result = importOrFail(kModels / "FBX/animation_with_skeleton.fbx", options);
    ASSERT_TRUE(result.document);
    const SkinnedMesh& mesh = skinnedPrimitives(*result.document).at(0).geometry;
    EXPECT_EQ(mesh.influences, influences);
    for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
      double sum = 0;
      for (int i = 0; i < mesh.influences; ++i)
        sum += mesh.weights[v * static_cast<std::size_t>(mesh.influences) +
                            static_cast<std::size_t>(i)];
      ASSERT_NEAR(sum, 1.0, 1e-6) << "vertex " << v;
    }
    // This character has up to six influences: four lose some, eight none.
    EXPECT_EQ(result.vertices_lost_weight > 0, influences == 4);
    EXPECT_EQ(mentions(result.diagnostics, "joint influences", Severity::kWarning),
              influences == 4);
  }
}

TEST(Import, KeepsJointNamesAndEndJoints) {
  const ImportResult result = importOrFail(kModels / "FBX/huesitos.fbx");
  ASSERT_TRUE(result.document);
  const auto& skins = sceneSkins(*result.document);
  ASSERT_EQ(skins.size(), 1u);
  std::vector<std::string> names;
  for (int node : skins[0].joint_nodes) names.push_back(nodeName(*result.document, node));
  for (const char* name : {"Bone", "Bone.002", "Bone.006_end", "Bone.008_end"})
    EXPECT_NE(std::find(names.begin(), names.end(), name), names.end()) << name;
  // The end joint is what gives the last bone its length: it is that bone's child.
  const Skeleton& skeleton = skins[0].skeleton;
  const auto at = [&](const char* name) {
    return static_cast<int>(std::find(names.begin(), names.end(), name) - names.begin());
  };
  EXPECT_EQ(skeleton.joints.at(static_cast<std::size_t>(at("Bone.006_end"))).parent,
            at("Bone.006"));
  ASSERT_EQ(result.inventory.skeletons.size(), 1u);
  EXPECT_EQ(result.inventory.skeletons[0].joints, static_cast<int>(names.size()));
  EXPECT_EQ(result.inventory.not_imported, (std::vector<std::string>{"1 camera", "1 light"}));
}

TEST(Import, CopiesTexturesOnlyFromBesideTheSource) {
  const std::filesystem::path dir = makeScratchDir("import_textures");
  std::filesystem::create_directories(dir / "model" / "sub");
  const std::filesystem::path png =
      std::filesystem::path(BULGEKIT_SOURCE_DIR) / "docs" / "images" / "biceps_plot.png";
  std::filesystem::copy_file(png, dir / "secret.png");
  std::filesystem::copy_file(png, dir / "model" / "sub" / "ok.png");
  const std::string text = readText(std::filesystem::path(BULGEKIT_SOURCE_DIR) / "tests" / "data" /
                                    "import" / "textured.x");
  const auto withTexture = [&](const std::string& name, const std::string& texture) {
    std::string copy = text;
    copy.replace(copy.find("TEXTURE"), 7, texture);
    writeText(dir / "model" / name, copy);
    return dir / "model" / name;
  };
  const ImportResult good =
      importModel(withTexture("good.x", "sub\\\\ok.png"), dir / "out" / "good.glb");
  ASSERT_TRUE(good.document);
  ASSERT_EQ(good.textures.size(), 1u);
  EXPECT_EQ(good.textures[0].uri, "good_ok.png");
  ASSERT_TRUE(saveImport(good, dir / "out" / "good.glb").ok());
  EXPECT_EQ(readText(dir / "out" / "good_ok.png"), readText(png));
  EXPECT_TRUE(std::filesystem::is_regular_file(dir / "out" / "good.glb"));

  for (const char* evil : {"../secret.png", "/etc/hostname"}) {
    const ImportResult bad = importModel(withTexture("evil.x", evil), dir / "out" / "evil.glb");
    ASSERT_TRUE(bad.document) << evil;
    EXPECT_TRUE(bad.textures.empty()) << evil;
    EXPECT_TRUE(mentions(bad.diagnostics, "was not copied", Severity::kWarning)) << evil;
  }
  // Not PNG or JPEG: left out, with the reason.
  writeText(dir / "model" / "skin.bmp", "BM not really a bitmap");
  const ImportResult bmp = importModel(withTexture("bmp.x", "skin.bmp"), dir / "out" / "bmp.glb");
  ASSERT_TRUE(bmp.document);
  EXPECT_TRUE(bmp.textures.empty());
  EXPECT_TRUE(mentions(bmp.diagnostics, "PNG or JPEG", Severity::kWarning));
}

TEST(Import, RefusesWhatIsNotARegularModelFile) {
  const std::filesystem::path dir = makeScratchDir("import_hostile");
  const auto errorOf = [](const std::filesystem::path& path) {
    const ImportResult result = importModel(path, "out.glb");
    EXPECT_FALSE(result.document) << path;
    EXPECT_TRUE(hasErrors(result.diagnostics)) << path;
    return result.diagnostics.empty() ? std::string() : result.diagnostics.front().message;
  };
  const std::filesystem::path fifo = dir / "pipe.fbx";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_NE(errorOf(fifo).find("FIFO"), std::string::npos);  // and it did not block
  EXPECT_NE(errorOf(dir).find("directory"), std::string::npos);
  EXPECT_NE(errorOf(dir / "missing.fbx").find("missing.fbx"), std::string::npos);
  writeText(dir / "empty.fbx", "");
  EXPECT_NE(errorOf(dir / "empty.fbx").find("empty"), std::string::npos);
  writeText(dir / "junk.dae", "<COLLADA><library_geometries><geometry>");
  EXPECT_NE(errorOf(dir / "junk.dae").find("junk.dae"), std::string::npos);
  writeText(dir / "junk.x", "xof 0302txt 0064\nMesh { 3; 1;2;3;, 4;5;6;; 9; 0,1,7;; }");
  EXPECT_NE(errorOf(dir / "junk.x").find("junk.x"), std::string::npos);

  ImportOptions bad_scale;
  bad_scale.scale = std::nan("");
  EXPECT_FALSE(importModel(kModels / "FBX/huesitos.fbx", "out.glb", bad_scale).document);
  ImportOptions bad_influences;
  bad_influences.max_influences = 6;
  EXPECT_FALSE(importModel(kModels / "FBX/huesitos.fbx", "out.glb", bad_influences).document);
}

TEST(Import, ListsWhatTheFileHolds) {
  const InventoryResult listed = inspectModel(kModels / "X/Testwuson.X");
  ASSERT_TRUE(listed.inventory);
  EXPECT_EQ(listed.inventory->format, "x");
  ASSERT_EQ(listed.inventory->meshes.size(), 1u);
  EXPECT_EQ(listed.inventory->meshes[0].vertices, 3205u);  // `assimp info -tri -jiv`
  EXPECT_EQ(listed.inventory->meshes[0].bones, 37);
  ASSERT_EQ(listed.inventory->animations.size(), 3u);
  EXPECT_EQ(listed.inventory->animations[0].name, "Wuson_Run");
  EXPECT_GT(listed.inventory->animations[0].duration, 0);
}

}  // namespace
}  // namespace bulgekit
