// The bake's runtime record, mesh.extras.bulgekit (docs/runtime.md), on the
// demo arm: every field checked against the scene by hand. The arm's nodes are
// 0 "arm" (the mesh), 1 shoulder (x = 0), 2 elbow (x = 0.30), 3 wrist
// (x = 0.56), 4 hand (x = 0.64), one chain along +X, skin 0 = nodes 1..4.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "bulgekit/character.h"
#include "bulgekit/format.h"
#include "bulgekit/scene.h"
#include "test_support.h"

namespace bulgekit {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;
using bulgekit::testing::defaultCatalogue;
using bulgekit::testing::makeScratchDir;
using bulgekit::testing::runCommand;

Json readJson(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), {});
  if (bytes.size() >= 20 && std::memcmp(bytes.data(), "glTF", 4) == 0) {
    std::uint32_t length;
    std::memcpy(&length, bytes.data() + 12, 4);
    return Json::parse(bytes.begin() + 20, bytes.begin() + 20 + length);
  }
  return Json::parse(bytes.begin(), bytes.end());
}

// A translation by (x, 0, 0), column-major.
std::vector<double> translationX(double x) {
  return {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, x, 0, 0, 1};
}

void expectMatrixNear(const Json& json, const std::vector<double>& expected) {
  ASSERT_TRUE(json.is_array()) << json;
  ASSERT_EQ(json.size(), 16u);
  for (std::size_t i = 0; i < 16; ++i) EXPECT_NEAR(json[i].get<double>(), expected[i], 1e-6) << i;
}

void expectAxisX(const Json& axis) {
  ASSERT_TRUE(axis.is_array()) << axis;
  ASSERT_EQ(axis.size(), 3u);
  EXPECT_NEAR(axis[0].get<double>(), 1, 1e-9);
  EXPECT_NEAR(axis[1].get<double>(), 0, 1e-9);
  EXPECT_NEAR(axis[2].get<double>(), 0, 1e-9);
}

// Bakes the arm with one bulge on the shoulder, as `bulge bake` does (from a file),
// and returns the saved file's JSON.
Json bakedArm(const std::string& name, const BulgeAttributes& attributes, bool quantize = false,
              SceneDocument* keep = nullptr) {
  const fs::path dir = makeScratchDir("runtime_" + name);
  EXPECT_TRUE(saveScene(makeDemoArmScene(), dir / "arm.glb").ok());
  SceneLoadResult loaded = loadScene(dir / "arm.glb");
  EXPECT_TRUE(loaded.document.has_value());
  if (!loaded.document) return Json();
  SceneDocument scene = std::move(*loaded.document);
  EXPECT_TRUE(assignBulge(scene, "shoulder", attributes).ok());
  BakeOptions options;
  options.quantize = quantize;
  BakeResult bake = bakeCharacter(scene, defaultCatalogue(), options);
  EXPECT_TRUE(bake.ok());
  const fs::path file = dir / "baked.glb";
  EXPECT_TRUE(saveScene(scene, file).ok());
  if (keep) *keep = std::move(scene);
  return readJson(file);
}

TEST(RuntimeRecord, DemoBakeHasTheRecordAndPassesTheValidator) {
  const fs::path dir = makeScratchDir("runtime_demo");
  const auto demo = runCommand(
      fmt::format("'{}' demo '{}'", bulgekit::testing::bulgeExecutable(), (dir / "demo").string()));
  ASSERT_EQ(demo.exit_code, 0) << demo.out << demo.err;
  const fs::path baked = dir / "demo" / "out" / "arm_bulged.glb";
  const auto validation = runCommand(fmt::format(
      "node '{}' '{}' --warnings-are-errors",
      (fs::path(BULGEKIT_SOURCE_DIR) / "tests/tools/validate_gltf.mjs").string(), baked.string()));
  EXPECT_EQ(validation.exit_code, 0) << validation.out << validation.err;

  const Json json = readJson(baked);
  ASSERT_EQ(json["nodes"][0]["name"], "arm");
  ASSERT_EQ(json["nodes"][1]["name"], "shoulder");
  ASSERT_EQ(json["nodes"][2]["name"], "elbow");
  ASSERT_EQ(json["skins"][0]["joints"], (Json{1, 2, 3, 4}));
  const Json& extras = json["meshes"][0]["extras"];
  ASSERT_TRUE(extras.contains("bulgekit")) << extras;
  const Json& record = extras["bulgekit"];
  EXPECT_EQ(record["version"], 1);
  ASSERT_EQ(record["targets"].size(), 1u);
  const Json& t = record["targets"][0];
  EXPECT_EQ(t["target"], 0);
  EXPECT_EQ(t["name"], "bulge_shoulder_2");
  EXPECT_EQ(extras["targetNames"][0], t["name"]);
  EXPECT_EQ(t["code"], 2);
  EXPECT_EQ(t["definition"], "Biceps");
  EXPECT_EQ(t["joint"], 1);          // the shoulder
  EXPECT_EQ(t["driver"], 2);         // its first child, the elbow
  EXPECT_EQ(t["driver_parent"], 1);  // the elbow's parent joint, the shoulder
  EXPECT_EQ(t["skin"], 0);
  expectMatrixNear(t["driver_inverse_bind"], translationX(-0.30));
  expectMatrixNear(t["parent_inverse_bind"], translationX(0));
  expectAxisX(t["axis"]);  // elbow (0.30) to wrist (0.56)
  EXPECT_EQ(t["factor"], 1.0);
  EXPECT_EQ(t["angle"], 90.0);
  EXPECT_EQ(t["scale"], 1.0);
  // The demo's two clips, both with a weights channel.
  ASSERT_EQ(json["animations"].size(), 2u);
  EXPECT_EQ(json["animations"][0]["name"], "elbow_bend");
  EXPECT_EQ(json["animations"][1]["name"], "elbow_wave");
}

TEST(RuntimeRecord, NamedDriverItsParentAndFactor) {
  const Json json = bakedArm("wrist", {2, 1.5, 60, false, "wrist"});
  const Json& t = json["meshes"][0]["extras"]["bulgekit"]["targets"][0];
  EXPECT_EQ(t["joint"], 1);
  EXPECT_EQ(t["driver"], 3);         // the wrist
  EXPECT_EQ(t["driver_parent"], 2);  // the elbow
  expectMatrixNear(t["driver_inverse_bind"], translationX(-0.56));
  expectMatrixNear(t["parent_inverse_bind"], translationX(-0.30));
  expectAxisX(t["axis"]);  // wrist (0.56) to hand (0.64)
  EXPECT_EQ(t["factor"], 1.5);
  EXPECT_EQ(t["angle"], 60.0);
}

TEST(RuntimeRecord, DriverWithoutChildHasNoAxis) {
  const Json json = bakedArm("hand", {2, 1.0, 90, false, "hand"});
  const Json& t = json["meshes"][0]["extras"]["bulgekit"]["targets"][0];
  EXPECT_EQ(t["driver"], 4);
  EXPECT_EQ(t["driver_parent"], 3);
  expectMatrixNear(t["driver_inverse_bind"], translationX(-0.64));
  EXPECT_TRUE(t["axis"].is_null()) << t["axis"];
}

TEST(RuntimeRecord, RootDriverHasNoParent) {
  const Json json = bakedArm("root", {2, 1.0, 90, false, "shoulder"});
  const Json& t = json["meshes"][0]["extras"]["bulgekit"]["targets"][0];
  EXPECT_EQ(t["driver"], 1);
  EXPECT_TRUE(t["driver_parent"].is_null()) << t["driver_parent"];
  EXPECT_TRUE(t["parent_inverse_bind"].is_null()) << t["parent_inverse_bind"];
  expectAxisX(t["axis"]);  // shoulder (0) to elbow (0.30)
}

// Quantized: the weight written is A · scale, so at full bend (t = 1 s,
// 120 degrees, A = 1) the baked weight is the record's scale, within the bake's
// tolerance (0.1 % of the factor, docs/baking.md).
TEST(RuntimeRecord, QuantizedScaleIsTheWeightAtFullAmount) {
  SceneDocument baked;
  const Json json = bakedArm("quantized", {2, 1.0, 90, false, ""}, true, &baked);
  const Json& t = json["meshes"][0]["extras"]["bulgekit"]["targets"][0];
  const double scale = t["scale"].get<double>();
  EXPECT_NE(scale, 1.0);
  EXPECT_GT(scale, 0);
  const auto weights = morphWeightsAt(baked, 0, 0, 1.0);
  ASSERT_EQ(weights.size(), 1u);
  EXPECT_NEAR(weights[0], scale, 1e-3 * scale);
}

}  // namespace
}  // namespace bulgekit
