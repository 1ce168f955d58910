// Tests of the scene layer (bulgekit/scene.h): reading, animation sampling,
// joint attributes, saving and the written results, on small glTF files built
// here and on the built-in demo arm.
#include "bulgekit/scene.h"

#include <gtest/gtest.h>
#include <rapidcheck/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <numbers>
#include <sstream>

#include <nlohmann/json.hpp>

#include "test_support.h"

namespace bulgekit {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::json;

constexpr int kUByte = 5121;
constexpr int kShort = 5122;
constexpr int kUShort = 5123;
constexpr int kUInt = 5125;
constexpr int kFloat = 5126;

// --- building small glTF files ---------------------------------------------------

std::string base64(const std::vector<std::uint8_t>& data) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (std::size_t i = 0; i < data.size(); i += 3) {
    std::uint32_t v = static_cast<std::uint32_t>(data[i]) << 16;
    if (i + 1 < data.size()) v |= static_cast<std::uint32_t>(data[i + 1]) << 8;
    if (i + 2 < data.size()) v |= data[i + 2];
    out += kAlphabet[v >> 18 & 63];
    out += kAlphabet[v >> 12 & 63];
    out += i + 1 < data.size() ? kAlphabet[v >> 6 & 63] : '=';
    out += i + 2 < data.size() ? kAlphabet[v & 63] : '=';
  }
  return out;
}

std::vector<std::uint8_t> base64Decode(const std::string& text) {
  std::vector<std::uint8_t> out;
  std::uint32_t buffer = 0;
  int bits = 0;
  for (char c : text) {
    int v;
    if (c >= 'A' && c <= 'Z')
      v = c - 'A';
    else if (c >= 'a' && c <= 'z')
      v = c - 'a' + 26;
    else if (c >= '0' && c <= '9')
      v = c - '0' + 52;
    else if (c == '+')
      v = 62;
    else if (c == '/')
      v = 63;
    else
      continue;
    buffer = buffer << 6 | static_cast<std::uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out.push_back(static_cast<std::uint8_t>(buffer >> bits));
    }
  }
  return out;
}

// A glTF document under construction: JSON plus one binary buffer.
struct Gltf {
  Json json = {{"asset", {{"version", "2.0"}}}};
  std::vector<std::uint8_t> bin;

  int view(const void* data, std::size_t size, int stride = 0) {
    bin.resize((bin.size() + 3) / 4 * 4, 0);
    Json v = {{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", size}};
    if (stride) v["byteStride"] = stride;
    const auto* p = static_cast<const std::uint8_t*>(data);
    bin.insert(bin.end(), p, p + size);
    json["bufferViews"].push_back(v);
    return static_cast<int>(json["bufferViews"].size() - 1);
  }

  int accessor(Json a) {
    json["accessors"].push_back(std::move(a));
    return static_cast<int>(json["accessors"].size() - 1);
  }

  template <class T>
  int add(const std::vector<T>& values, int component_type, const std::string& type,
          bool normalized = false) {
    const int v = view(values.data(), values.size() * sizeof(T));
    const int width = type == "SCALAR" ? 1
                      : type == "VEC2" ? 2
                      : type == "VEC3" ? 3
                      : type == "VEC4" ? 4
                                       : 16;
    Json a = {{"bufferView", v},
              {"componentType", component_type},
              {"count", values.size() / width},
              {"type", type}};
    if (normalized) a["normalized"] = true;
    if (type == "VEC3" && component_type == kFloat) {
      Json mn = Json::array(), mx = Json::array();
      for (int c = 0; c < 3; ++c) {
        double lo = 1e300, hi = -1e300;
        for (std::size_t i = c; i < values.size(); i += 3) {
          lo = std::min<double>(lo, values[i]);
          hi = std::max<double>(hi, values[i]);
        }
        mn.push_back(lo);
        mx.push_back(hi);
      }
      a["min"] = mn;
      a["max"] = mx;
    }
    if (type == "SCALAR" && component_type == kFloat && !values.empty()) {
      a["min"] = {*std::min_element(values.begin(), values.end())};
      a["max"] = {*std::max_element(values.begin(), values.end())};
    }
    return accessor(a);
  }

  Json withBuffer() const {
    Json j = json;
    j["buffers"] = Json::array({{{"byteLength", bin.size()},
                                 {"uri", "data:application/octet-stream;base64," + base64(bin)}}});
    return j;
  }
  std::string text() const { return withBuffer().dump(); }
  std::vector<std::uint8_t> bytes() const {
    const std::string t = text();
    return {t.begin(), t.end()};
  }

  std::vector<std::uint8_t> glb() const {
    Json j = json;
    j["buffers"] = Json::array({{{"byteLength", bin.size()}}});
    std::string text = j.dump();
    while (text.size() % 4) text += ' ';
    std::vector<std::uint8_t> b = bin;
    while (b.size() % 4) b.push_back(0);
    std::vector<std::uint8_t> out = {'g', 'l', 'T', 'F'};
    out.reserve(28 + text.size() + b.size());
    const auto put = [&](std::uint32_t v) {
      for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
    };
    put(2);
    put(static_cast<std::uint32_t>(12 + 8 + text.size() + 8 + b.size()));
    put(static_cast<std::uint32_t>(text.size()));
    put(0x4E4F534A);
    out.insert(out.end(), text.begin(), text.end());
    put(static_cast<std::uint32_t>(b.size()));
    put(0x004E4942);
    out.insert(out.end(), b.begin(), b.end());
    return out;
  }
};

// A skinned triangle: node 0 "body" (mesh 0, skin 0), joints "root" (node 1)
// and its child "tip" (node 2, at x = 1). Attributes are added by the caller.
Gltf skinnedTriangleBase() {
  Gltf g;
  g.json["nodes"] = Json::array({
      {{"name", "body"}, {"mesh", 0}, {"skin", 0}},
      {{"name", "root"}, {"children", {2}}},
      {{"name", "tip"}, {"translation", {1.0, 0.0, 0.0}}},
  });
  g.json["scenes"] = Json::array({{{"nodes", {0, 1}}}});
  g.json["scene"] = 0;
  g.json["skins"] = Json::array({{{"joints", {1, 2}}}});
  return g;
}

const std::vector<float> kTrianglePositions = {0, 0, 0, 1, 0, 0, 0, 1, 0};

Gltf skinnedTriangle() {
  Gltf g = skinnedTriangleBase();
  const int position = g.add(kTrianglePositions, kFloat, "VEC3");
  const int joints =
      g.add(std::vector<std::uint8_t>{0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0}, kUByte, "VEC4");
  const int weights =
      g.add(std::vector<float>{1, 0, 0, 0, 0.5f, 0.5f, 0, 0, 0.25f, 0.75f, 0, 0}, kFloat, "VEC4");
  g.json["meshes"] = Json::array(
      {{{"name", "tri"},
        {"primitives",
         {{{"attributes",
            {{"POSITION", position}, {"JOINTS_0", joints}, {"WEIGHTS_0", weights}}}}}}}});
  return g;
}

SceneLoadResult load(const Gltf& g, const std::string& name = "test.gltf") {
  return loadSceneFromMemory(g.bytes(), name);
}
SceneLoadResult loadText(const std::string& text, const std::string& name = "test.gltf") {
  return loadSceneFromMemory(std::vector<std::uint8_t>(text.begin(), text.end()), name);
}

std::string allMessages(const std::vector<Diagnostic>& diagnostics) {
  std::string out;
  for (const auto& d : diagnostics) out += formatDiagnostic("", d) + "\n";
  return out;
}

// Expects loading to fail with an error naming the scene and containing `text`.
void expectLoadError(const SceneLoadResult& result, const std::string& text,
                     const std::string& name = "test.gltf") {
  EXPECT_FALSE(result.document.has_value()) << allMessages(result.diagnostics);
  bool found = false;
  for (const auto& d : result.diagnostics) {
    if (d.severity == Severity::kError && d.message.find(text) != std::string::npos) {
      found = true;
      EXPECT_EQ(d.message.rfind(name, 0), 0u) << d.message;
      EXPECT_EQ(d.line, 0);
    }
  }
  EXPECT_TRUE(found) << "no error containing '" << text << "' in:\n"
                     << allMessages(result.diagnostics);
}

std::vector<std::uint8_t> readBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

Json readJson(const fs::path& path) {
  const auto bytes = readBytes(path);
  if (bytes.size() >= 20 && std::memcmp(bytes.data(), "glTF", 4) == 0) {
    std::uint32_t length;
    std::memcpy(&length, bytes.data() + 12, 4);
    return Json::parse(bytes.begin() + 20, bytes.begin() + 20 + length);
  }
  return Json::parse(bytes.begin(), bytes.end());
}

std::vector<std::uint8_t> glbBin(const fs::path& path) {
  const auto bytes = readBytes(path);
  std::uint32_t json_length, bin_length;
  std::memcpy(&json_length, bytes.data() + 12, 4);
  std::memcpy(&bin_length, bytes.data() + 20 + json_length, 4);
  const auto begin = bytes.begin() + 28 + json_length;
  return {begin, begin + bin_length};
}

BulgeAttributes bulge(std::int32_t code, double factor = 1.0, double angle = 90.0,
                      bool mirror = false, std::string driver = "") {
  return BulgeAttributes{code, factor, angle, mirror, std::move(driver)};
}

fs::path scratch(const std::string& name) {
  return bulgekit::testing::makeScratchDir("scene_" + name);
}

bool validatorAvailable() {
  static const bool available =
      fs::exists(fs::path(BULGEKIT_SOURCE_DIR) / "node_modules" / "gltf-validator") &&
      std::system("node --version > /dev/null 2>&1") == 0;
  return available;
}

// Runs the Khronos validator; returns its exit status and output.
bulgekit::testing::CommandResult validate(const fs::path& file) {
  const fs::path script = fs::path(BULGEKIT_SOURCE_DIR) / "tests" / "tools" / "validate_gltf.mjs";
  return bulgekit::testing::runCommand("node '" + script.string() + "' '" + file.string() + "'");
}

#define EXPECT_VALID_GLTF(file)                                                              \
  do {                                                                                       \
    if (validatorAvailable()) {                                                              \
      const auto validation = validate(file);                                                \
      EXPECT_EQ(validation.exit_code, 0) << validation.out << validation.err;                \
    } else {                                                                                 \
      ADD_FAILURE() << "node or node_modules/gltf-validator missing (run scripts/setup.sh)"; \
    }                                                                                        \
  } while (0)

std::array<double, 3> apply(const Mat4& m, const std::array<double, 3>& p) {
  std::array<double, 3> out;
  for (int r = 0; r < 3; ++r) out[r] = m[r] * p[0] + m[4 + r] * p[1] + m[8 + r] * p[2] + m[12 + r];
  return out;
}

void expectMatrixNear(const Mat4& a, const Mat4& b, double tolerance) {
  for (int i = 0; i < 16; ++i) EXPECT_NEAR(a[i], b[i], tolerance) << "element " << i;
}

// Linear blend skinning of one primitive, the reference for the writers.
std::vector<float> skin(const SkinnedMesh& mesh, const Pose& pose) {
  std::vector<float> out(mesh.positions.size());
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    std::array<double, 3> sum{0, 0, 0};
    for (int k = 0; k < mesh.influences; ++k) {
      const std::size_t at = v * mesh.influences + k;
      const auto p =
          apply(pose.skinning[mesh.joints[at]],
                {mesh.positions[v * 3], mesh.positions[v * 3 + 1], mesh.positions[v * 3 + 2]});
      for (int c = 0; c < 3; ++c) sum[c] += mesh.weights[at] * p[c];
    }
    for (int c = 0; c < 3; ++c) out[v * 3 + c] = static_cast<float>(sum[c]);
  }
  return out;
}

// --- the demo arm ---------------------------------------------------------------------

TEST(DemoArm, HasTheDocumentedRig) {
  const SceneDocument arm = makeDemoArmScene();
  EXPECT_EQ(arm.name(), "demo_arm");
  const auto& primitives = skinnedPrimitives(arm);
  ASSERT_EQ(primitives.size(), 1u);
  const auto& geometry = primitives[0].geometry;
  EXPECT_EQ(geometry.vertexCount(), 97u * 48u + 2u * 49u);
  EXPECT_EQ(geometry.normals.size(), geometry.positions.size());
  EXPECT_EQ(geometry.influences, 4);
  EXPECT_EQ(geometry.indices.size(), (96u * 48u * 2u + 2u * 48u) * 3u);
  for (std::size_t v = 0; v < geometry.vertexCount(); ++v) {
    float sum = 0;
    for (int k = 0; k < 4; ++k) {
      EXPECT_GE(geometry.weights[v * 4 + k], 0.0f);
      sum += geometry.weights[v * 4 + k];
    }
    ASSERT_NEAR(sum, 1.0f, 1e-6f) << "vertex " << v;
  }
  ASSERT_EQ(sceneSkins(arm).size(), 1u);
  const auto& joints = sceneSkins(arm)[0].skeleton.joints;
  ASSERT_EQ(joints.size(), 4u);
  const char* names[] = {"shoulder", "elbow", "wrist", "hand"};
  for (int j = 0; j < 4; ++j) {
    EXPECT_EQ(joints[j].name, names[j]);
    EXPECT_EQ(joints[j].parent, j - 1);
    EXPECT_EQ(joints[j].children, j < 3 ? std::vector<int>{j + 1} : std::vector<int>{});
    EXPECT_FALSE(joints[j].bulge.has_value());
  }
  EXPECT_FLOAT_EQ(static_cast<float>(joints[1].inverse_bind[12]), -0.30f);
  EXPECT_FLOAT_EQ(static_cast<float>(joints[2].inverse_bind[12]), -0.56f);
  const auto infos = animations(arm);
  ASSERT_EQ(infos.size(), 1u);
  EXPECT_EQ(infos[0].name, "elbow_bend");
  EXPECT_NEAR(infos[0].duration, 2.0, 1e-6);
  EXPECT_EQ(infos[0].times.size(), 21u);
  EXPECT_EQ(findAnimation(arm, "elbow_bend"), 0);
  EXPECT_EQ(findAnimation(arm, "0"), 0);
  EXPECT_EQ(findAnimation(arm, "1"), std::nullopt);
  EXPECT_EQ(findAnimation(arm, "nope"), std::nullopt);
}

TEST(DemoArm, BindPoseIsIdentityAndTheElbowFoldsForward) {
  const SceneDocument arm = makeDemoArmScene();
  for (const Pose& pose : {poseAt(arm, 0, -1, 0), poseAt(arm, 0, 0, 0.0), poseAt(arm, 0, 0, 2.0)}) {
    ASSERT_EQ(pose.skinning.size(), 4u);
    for (const Mat4& m : pose.skinning) expectMatrixNear(m, kIdentity, 1e-6);
  }
  // At t = 1 s the elbow is bent 120 degrees; the wrist (0.56, 0, 0) swings
  // about the elbow towards +Z, the front of the arm.
  const Pose bent = poseAt(arm, 0, 0, 1.0);
  const auto wrist = apply(bent.skinning[1], {0.56, 0, 0});
  const double a = 120.0 * std::numbers::pi / 180.0;
  EXPECT_NEAR(wrist[0], 0.30 + 0.26 * std::cos(a), 1e-5);
  EXPECT_NEAR(wrist[1], 0.0, 1e-6);
  EXPECT_NEAR(wrist[2], 0.26 * std::sin(a), 1e-5);
  expectMatrixNear(bent.skinning[0], kIdentity, 1e-9);  // the shoulder does not move
  // Halfway up the bend: 60 degrees at t = 0.5 (eased 60 (1 - cos(pi t))).
  const auto half = apply(poseAt(arm, 0, 0, 0.5).skinning[1], {0.56, 0, 0});
  EXPECT_NEAR(half[0], 0.30 + 0.26 * std::cos(std::numbers::pi / 3), 1e-5);
  EXPECT_NEAR(half[2], 0.26 * std::sin(std::numbers::pi / 3), 1e-5);
}

TEST(DemoArm, PassesTheValidatorAsGltfAndGlb) {
  const fs::path dir = scratch("demo_valid");
  const SceneDocument arm = makeDemoArmScene();
  ASSERT_TRUE(saveScene(arm, dir / "arm.glb").ok());
  ASSERT_TRUE(saveScene(arm, dir / "arm.gltf").ok());
  EXPECT_VALID_GLTF(dir / "arm.glb");
  EXPECT_VALID_GLTF(dir / "arm.gltf");
}

TEST(DemoArm, SurvivesSaveAndLoadAsGltfAndGlb) {
  const fs::path dir = scratch("demo_roundtrip");
  const SceneDocument arm = makeDemoArmScene();
  for (const char* file : {"arm.gltf", "arm.glb"}) {
    SCOPED_TRACE(file);
    ASSERT_TRUE(saveScene(arm, dir / file).ok());
    const auto loaded = loadScene(dir / file);
    ASSERT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
    EXPECT_TRUE(loaded.diagnostics.empty()) << allMessages(loaded.diagnostics);
    const auto& a = skinnedPrimitives(arm)[0].geometry;
    const auto& b = skinnedPrimitives(*loaded.document)[0].geometry;
    EXPECT_EQ(a.positions, b.positions);
    EXPECT_EQ(a.normals, b.normals);
    EXPECT_EQ(a.indices, b.indices);
    EXPECT_EQ(a.joints, b.joints);
    EXPECT_EQ(a.weights, b.weights);
    ASSERT_EQ(sceneSkins(*loaded.document).size(), 1u);
    for (std::size_t j = 0; j < 4; ++j) {
      const auto& ja = sceneSkins(arm)[0].skeleton.joints[j];
      const auto& jb = sceneSkins(*loaded.document)[0].skeleton.joints[j];
      EXPECT_EQ(ja.name, jb.name);
      EXPECT_EQ(ja.parent, jb.parent);
      EXPECT_EQ(ja.children, jb.children);
      for (int i = 0; i < 16; ++i) EXPECT_FLOAT_EQ(ja.inverse_bind[i], jb.inverse_bind[i]);
    }
    for (double t : {0.0, 0.33, 1.0, 1.5}) {
      const Pose pa = poseAt(arm, 0, 0, t);
      const Pose pb = poseAt(*loaded.document, 0, 0, t);
      for (std::size_t j = 0; j < 4; ++j) expectMatrixNear(pa.skinning[j], pb.skinning[j], 1e-6);
    }
    // Saving what was read again gives the same file.
    const std::string again = std::string("again_") + file;
    ASSERT_TRUE(saveScene(*loaded.document, dir / again).ok());
    EXPECT_EQ(readBytes(dir / file), readBytes(dir / again));
  }
}

// --- animation sampling -------------------------------------------------------------

// One node "n" animated by one sampler; returns the scene.
SceneDocument animated(const std::string& path, const std::string& interpolation,
                       const std::vector<float>& times, const std::vector<float>& values,
                       const std::string& type, int component_type = kFloat,
                       bool normalized = false) {
  Gltf g;
  g.json["nodes"] = Json::array({{{"name", "n"}}});
  g.json["scenes"] = Json::array({{{"nodes", {0}}}});
  const int input = g.add(times, kFloat, "SCALAR");
  int output;
  if (component_type == kShort) {
    std::vector<std::int16_t> shorts(values.size());
    for (std::size_t i = 0; i < values.size(); ++i)
      shorts[i] = static_cast<std::int16_t>(std::lround(values[i] * 32767));
    output = g.add(shorts, kShort, type, normalized);
  } else {
    output = g.add(values, kFloat, type);
  }
  g.json["animations"] = Json::array(
      {{{"name", "a"},
        {"samplers", {{{"input", input}, {"output", output}, {"interpolation", interpolation}}}},
        {"channels", {{{"sampler", 0}, {"target", {{"node", 0}, {"path", path}}}}}}}});
  auto loaded = load(g);
  EXPECT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
  return loaded.document ? std::move(*loaded.document) : SceneDocument();
}

std::array<double, 3> translationAt(const SceneDocument& document, double t) {
  const Mat4 m = nodeLocalTransforms(document, 0, t)[0];
  return {m[12], m[13], m[14]};
}

TEST(Animation, LinearTranslationInterpolatesAndHoldsTheEnds) {
  const auto doc = animated("translation", "LINEAR", {1, 3}, {0, 0, 0, 2, 4, -6}, "VEC3");
  const auto at = [&](double t) { return translationAt(doc, t); };
  EXPECT_EQ(at(2.0), (std::array<double, 3>{1, 2, -3}));
  const auto quarter = at(1.5);
  EXPECT_DOUBLE_EQ(quarter[0], 0.5);
  EXPECT_DOUBLE_EQ(quarter[1], 1.0);
  EXPECT_DOUBLE_EQ(quarter[2], -1.5);
  EXPECT_EQ(at(0.0), (std::array<double, 3>{0, 0, 0}));
  EXPECT_EQ(at(9.0), (std::array<double, 3>{2, 4, -6}));
  const auto infos = animations(doc);
  ASSERT_EQ(infos.size(), 1u);
  EXPECT_EQ(infos[0].times, (std::vector<double>{1, 3}));
  EXPECT_DOUBLE_EQ(infos[0].start, 1.0);
  EXPECT_DOUBLE_EQ(infos[0].duration, 3.0);
  // No animation: the rest pose.
  EXPECT_EQ(nodeLocalTransforms(doc, -1, 2.0)[0], kIdentity);
}

TEST(Animation, StepHoldsThePreviousKey) {
  const auto doc = animated("translation", "STEP", {0, 1, 2}, {0, 0, 0, 1, 1, 1, 5, 5, 5}, "VEC3");
  EXPECT_EQ(translationAt(doc, 0.99), (std::array<double, 3>{0, 0, 0}));
  EXPECT_EQ(translationAt(doc, 1.0), (std::array<double, 3>{1, 1, 1}));
  EXPECT_EQ(translationAt(doc, 1.7), (std::array<double, 3>{1, 1, 1}));
  EXPECT_EQ(translationAt(doc, 2.5), (std::array<double, 3>{5, 5, 5}));
}

TEST(Animation, CubicSplineIsTheHermiteOfTheSpec) {
  // Per key: in-tangent, value, out-tangent. Keys at t = 0 and t = 2.
  const auto doc = animated("translation", "CUBICSPLINE", {0, 2},
                            {9, 9, 9, 0, 0, 0, 1, 0, 0,   // key 0: a0 (unused), v0, b0
                             0, 3, 0, 4, 0, 0, 9, 9, 9},  // key 1: a1, v1, b1 (unused)
                            "VEC3");
  // s = 0.5, dt = 2: 0.5 v0 + 0.125 dt b0 + 0.5 v1 - 0.125 dt a1.
  const auto mid = translationAt(doc, 1.0);
  EXPECT_NEAR(mid[0], 2.25, 1e-12);
  EXPECT_NEAR(mid[1], -0.75, 1e-12);
  EXPECT_NEAR(mid[2], 0.0, 1e-12);
  // s = 0.25: h00 = 0.84375, h10 = 0.140625, h01 = 0.15625, h11 = -0.046875.
  const auto quarter = translationAt(doc, 0.5);
  EXPECT_NEAR(quarter[0], 0.140625 * 2 * 1 + 0.15625 * 4, 1e-12);
  EXPECT_NEAR(quarter[1], -0.046875 * 2 * 3, 1e-12);
  EXPECT_EQ(translationAt(doc, 2.0), (std::array<double, 3>{4, 0, 0}));  // the value, not a tangent
  EXPECT_EQ(translationAt(doc, -1.0), (std::array<double, 3>{0, 0, 0}));
}

Mat4 rotationZ(double degrees) {
  const double a = degrees * std::numbers::pi / 180;
  Mat4 m = kIdentity;
  m[0] = std::cos(a);
  m[1] = std::sin(a);
  m[4] = -std::sin(a);
  m[5] = std::cos(a);
  return m;
}

TEST(Animation, LinearRotationIsSlerpAlongTheShorterArc) {
  const double s = std::sin(std::numbers::pi / 4), c = std::cos(std::numbers::pi / 4);
  const auto doc =
      animated("rotation", "LINEAR", {0, 1}, {0, 0, 0, 1, 0, 0, float(s), float(c)}, "VEC4");
  expectMatrixNear(nodeLocalTransforms(doc, 0, 0.5)[0], rotationZ(45), 1e-6);
  expectMatrixNear(nodeLocalTransforms(doc, 0, 0.25)[0], rotationZ(22.5),
                   1e-6);  // slerp: uniform in angle
  expectMatrixNear(nodeLocalTransforms(doc, 0, 1.0)[0], rotationZ(90), 1e-6);
  // The same end rotation written as -q takes the same (short) path.
  const auto negated =
      animated("rotation", "LINEAR", {0, 1}, {0, 0, 0, 1, 0, 0, -float(s), -float(c)}, "VEC4");
  expectMatrixNear(nodeLocalTransforms(negated, 0, 0.5)[0], rotationZ(45), 1e-6);
}

TEST(Animation, CubicSplineRotationIsNormalised) {
  const double s = std::sin(std::numbers::pi / 4), c = std::cos(std::numbers::pi / 4);
  // Zero tangents: halfway, the Hermite gives (q0 + q1) / 2, which is not a
  // unit quaternion until normalised; normalised it is 45 degrees.
  const auto doc = animated("rotation", "CUBICSPLINE", {0, 1},
                            {0, 0, 0, 0, 0, 0, 0,        1,        0, 0, 0, 0,  //
                             0, 0, 0, 0, 0, 0, float(s), float(c), 0, 0, 0, 0},
                            "VEC4");
  expectMatrixNear(nodeLocalTransforms(doc, 0, 0.5)[0], rotationZ(45), 1e-6);
}

TEST(Animation, NormalizedShortRotationsAreRead) {
  const double s = std::sin(std::numbers::pi / 4), c = std::cos(std::numbers::pi / 4);
  const auto doc = animated("rotation", "LINEAR", {0, 1}, {0, 0, 0, 1, 0, 0, float(s), float(c)},
                            "VEC4", kShort, true);
  expectMatrixNear(nodeLocalTransforms(doc, 0, 1.0)[0], rotationZ(90), 1e-4);
}

TEST(Animation, LinearScale) {
  const auto doc = animated("scale", "LINEAR", {0, 1}, {1, 1, 1, 3, 1, 0.5f}, "VEC3");
  const Mat4 m = nodeLocalTransforms(doc, 0, 0.5)[0];
  EXPECT_DOUBLE_EQ(m[0], 2.0);
  EXPECT_DOUBLE_EQ(m[5], 1.0);
  EXPECT_DOUBLE_EQ(m[10], 0.75);
}

TEST(Animation, GlobalsAndPoseFollowTheHierarchy) {
  Gltf g = skinnedTriangle();
  g.json["nodes"][1]["translation"] = {0.0, 2.0, 0.0};
  g.json["nodes"][0]["translation"] = {0.0, 0.0, 5.0};  // the mesh node: skinning is relative to it
  const int input = g.add(std::vector<float>{0, 1}, kFloat, "SCALAR");
  const double s = std::sin(std::numbers::pi / 4), c = std::cos(std::numbers::pi / 4);
  const int output =
      g.add(std::vector<float>{0, 0, 0, 1, 0, 0, float(s), float(c)}, kFloat, "VEC4");
  g.json["animations"] = Json::array(
      {{{"samplers", {{{"input", input}, {"output", output}}}},
        {"channels", {{{"sampler", 0}, {"target", {{"node", 1}, {"path", "rotation"}}}}}}}});
  // Inverse bind matrices: the inverse of each joint's global bind transform.
  std::vector<float> ibm = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0,  -2, 0, 1,
                            1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -1, -2, 0, 1};
  g.json["skins"][0]["inverseBindMatrices"] = g.add(ibm, kFloat, "MAT4");
  const auto loaded = load(g);
  ASSERT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
  const auto& doc = *loaded.document;
  EXPECT_EQ(animations(doc)[0].name, "animation0");
  const auto globals = nodeGlobalTransforms(doc, 0, 1.0);
  // tip: root (rotated 90 degrees about Z, at y = 2) then x = 1 -> (0, 3, 0).
  EXPECT_NEAR(globals[2][12], 0.0, 1e-6);
  EXPECT_NEAR(globals[2][13], 3.0, 1e-6);
  const Pose rest = poseAt(doc, 0, -1, 0);
  for (const Mat4& m : rest.skinning) {
    // inverse(mesh global) only: a translation by -5 in z.
    Mat4 expected = kIdentity;
    expected[14] = -5;
    expectMatrixNear(m, expected, 1e-6);
  }
  const Pose bent = poseAt(doc, 0, 0, 1.0);
  // The bind-space point (1, 2, 0) (the tip) goes to (0, 3, 0) in the world, (0, 3, -5) in mesh
  // space.
  const auto p = apply(bent.skinning[1], {1, 2, 0});
  EXPECT_NEAR(p[0], 0, 1e-6);
  EXPECT_NEAR(p[1], 3, 1e-6);
  EXPECT_NEAR(p[2], -5, 1e-6);
  EXPECT_TRUE(skinPose(doc, 7, 0, 0, 0).skinning.empty());
}

// --- attributes and component types ----------------------------------------------------

TEST(Reading, SkinnedTriangleWithFloatWeightsAndUnsignedByteJoints) {
  const auto loaded = load(skinnedTriangle());
  ASSERT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
  EXPECT_TRUE(loaded.diagnostics.empty()) << allMessages(loaded.diagnostics);
  const auto& primitives = skinnedPrimitives(*loaded.document);
  ASSERT_EQ(primitives.size(), 1u);
  EXPECT_EQ(primitives[0].node, 0);
  EXPECT_EQ(primitives[0].mesh, 0);
  EXPECT_EQ(primitives[0].primitive, 0);
  EXPECT_EQ(primitives[0].skin, 0);
  EXPECT_EQ(primitives[0].name, "tri[0]");
  const auto& g = primitives[0].geometry;
  EXPECT_EQ(g.positions, kTrianglePositions);
  EXPECT_TRUE(g.normals.empty());
  EXPECT_TRUE(g.indices.empty());
  EXPECT_EQ(g.joints, (std::vector<std::uint16_t>{0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0}));
  EXPECT_EQ(g.weights, (std::vector<float>{1, 0, 0, 0, 0.5f, 0.5f, 0, 0, 0.25f, 0.75f, 0, 0}));
  const auto& joints = sceneSkins(*loaded.document)[0].skeleton.joints;
  EXPECT_EQ(joints[0].name, "root");
  EXPECT_EQ(joints[0].inverse_bind, kIdentity);  // no inverseBindMatrices: identity
  EXPECT_EQ(joints[1].parent, 0);
  EXPECT_EQ(nodeName(*loaded.document, 1), "root");
  EXPECT_EQ(nodeCount(*loaded.document), 3);
}

struct ComponentCase {
  int joint_type;
  int weight_type;
  int index_type;
};

class ComponentTypes : public ::testing::TestWithParam<ComponentCase> {};

TEST_P(ComponentTypes, AreDecoded) {
  const ComponentCase c = GetParam();
  Gltf g = skinnedTriangleBase();
  const int position = g.add(kTrianglePositions, kFloat, "VEC3");
  const std::vector<int> joints = {1, 0, 0, 0, 0, 1, 0, 0, 1, 0, 0, 0};
  int joints_accessor;
  if (c.joint_type == kUByte) {
    joints_accessor =
        g.add(std::vector<std::uint8_t>(joints.begin(), joints.end()), kUByte, "VEC4");
  } else {
    joints_accessor =
        g.add(std::vector<std::uint16_t>(joints.begin(), joints.end()), kUShort, "VEC4");
  }
  // 0.2 / 0.8 splits that sum to exactly one in each type.
  std::vector<float> expected = {1, 0, 0, 0, 0.2f, 0.8f, 0, 0, 0.8f, 0.2f, 0, 0};
  int weights_accessor;
  if (c.weight_type == kFloat) {
    weights_accessor = g.add(expected, kFloat, "VEC4");
  } else if (c.weight_type == kUByte) {
    weights_accessor = g.add(std::vector<std::uint8_t>{255, 0, 0, 0, 51, 204, 0, 0, 204, 51, 0, 0},
                             kUByte, "VEC4", true);
  } else {
    weights_accessor =
        g.add(std::vector<std::uint16_t>{65535, 0, 0, 0, 13107, 52428, 0, 0, 52428, 13107, 0, 0},
              kUShort, "VEC4", true);
  }
  int indices;
  if (c.index_type == kUByte)
    indices = g.add(std::vector<std::uint8_t>{2, 1, 0}, kUByte, "SCALAR");
  else if (c.index_type == kUShort)
    indices = g.add(std::vector<std::uint16_t>{2, 1, 0}, kUShort, "SCALAR");
  else
    indices = g.add(std::vector<std::uint32_t>{2, 1, 0}, kUInt, "SCALAR");
  g.json["meshes"] = Json::array({{{"primitives",
                                    {{{"attributes",
                                       {{"POSITION", position},
                                        {"JOINTS_0", joints_accessor},
                                        {"WEIGHTS_0", weights_accessor}}},
                                      {"indices", indices}}}}}});
  const auto loaded = load(g);
  ASSERT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
  EXPECT_TRUE(loaded.diagnostics.empty()) << allMessages(loaded.diagnostics);
  const auto& geometry = skinnedPrimitives(*loaded.document)[0].geometry;
  EXPECT_EQ(geometry.indices, (std::vector<std::uint32_t>{2, 1, 0}));
  EXPECT_EQ(geometry.joints, std::vector<std::uint16_t>(joints.begin(), joints.end()));
  for (std::size_t i = 0; i < expected.size(); ++i)
    EXPECT_NEAR(geometry.weights[i], expected[i], 1e-6) << i;
  EXPECT_EQ(skinnedPrimitives(*loaded.document)[0].name, "mesh0[0]");
}

INSTANTIATE_TEST_SUITE_P(AllowedTypes, ComponentTypes,
                         ::testing::Values(ComponentCase{kUByte, kFloat, kUByte},
                                           ComponentCase{kUShort, kFloat, kUShort},
                                           ComponentCase{kUByte, kUByte, kUInt},
                                           ComponentCase{kUShort, kUShort, kUShort},
                                           ComponentCase{kUShort, kUByte, kUByte},
                                           ComponentCase{kUByte, kUShort, kUInt}));

TEST(Reading, InterleavedAttributesHonourByteStride) {
  Gltf g = skinnedTriangleBase();
  // position and normal of each vertex side by side: stride 24.
  std::vector<float> interleaved;
  for (int v = 0; v < 3; ++v) {
    interleaved.insert(interleaved.end(), kTrianglePositions.begin() + v * 3,
                       kTrianglePositions.begin() + v * 3 + 3);
    interleaved.insert(interleaved.end(), {0, 0, 1});
  }
  const int view = g.view(interleaved.data(), interleaved.size() * 4, 24);
  const int position = g.accessor({{"bufferView", view},
                                   {"componentType", kFloat},
                                   {"count", 3},
                                   {"type", "VEC3"},
                                   {"min", {0, 0, 0}},
                                   {"max", {1, 1, 0}}});
  const int normal = g.accessor({{"bufferView", view},
                                 {"byteOffset", 12},
                                 {"componentType", kFloat},
                                 {"count", 3},
                                 {"type", "VEC3"}});
  const int joints = g.add(std::vector<std::uint8_t>(12, 0), kUByte, "VEC4");
  const int weights = g.add(std::vector<float>{1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0}, kFloat, "VEC4");
  g.json["meshes"] = Json::array({{{"primitives",
                                    {{{"attributes",
                                       {{"POSITION", position},
                                        {"NORMAL", normal},
                                        {"JOINTS_0", joints},
                                        {"WEIGHTS_0", weights}}}}}}}});
  const auto loaded = load(g);
  ASSERT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
  const auto& geometry = skinnedPrimitives(*loaded.document)[0].geometry;
  EXPECT_EQ(geometry.positions, kTrianglePositions);
  EXPECT_EQ(geometry.normals, (std::vector<float>{0, 0, 1, 0, 0, 1, 0, 0, 1}));
}

TEST(Reading, SparseAccessorsSubstituteValues) {
  Gltf g = skinnedTriangle();
  // Replace vertex 1 of POSITION by (5, 5, 5), and read NORMAL from a sparse
  // accessor without a bufferView (zeros but for vertex 2).
  const std::vector<std::uint8_t> index1 = {1, 0, 0, 0};
  const std::vector<float> value1 = {5, 5, 5};
  const int iv = g.view(index1.data(), 1);
  const int vv = g.view(value1.data(), 12);
  Json& position =
      g.json["accessors"]
            [g.json["meshes"][0]["primitives"][0]["attributes"]["POSITION"].get<int>()];
  position["sparse"] = {{"count", 1},
                        {"indices", {{"bufferView", iv}, {"componentType", kUByte}}},
                        {"values", {{"bufferView", vv}}}};
  position["max"] = {5, 5, 5};
  const std::vector<std::uint16_t> index2 = {2, 0};
  const std::vector<float> normal2 = {0, 0, 1};
  const int iv2 = g.view(index2.data(), 2);
  const int vv2 = g.view(normal2.data(), 12);
  const int normal = g.accessor({{"componentType", kFloat},
                                 {"count", 3},
                                 {"type", "VEC3"},
                                 {"sparse",
                                  {{"count", 1},
                                   {"indices", {{"bufferView", iv2}, {"componentType", kUShort}}},
                                   {"values", {{"bufferView", vv2}}}}}});
  g.json["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = normal;
  const auto loaded = load(g);
  ASSERT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
  const auto& geometry = skinnedPrimitives(*loaded.document)[0].geometry;
  EXPECT_EQ(geometry.positions, (std::vector<float>{0, 0, 0, 5, 5, 5, 0, 1, 0}));
  EXPECT_EQ(geometry.normals, (std::vector<float>{0, 0, 0, 0, 0, 0, 0, 0, 1}));
}

TEST(Reading, EightInfluencesFromJoints1AndWeights1) {
  Gltf g = skinnedTriangle();
  auto& attributes = g.json["meshes"][0]["primitives"][0]["attributes"];
  attributes["WEIGHTS_0"] = g.add(std::vector<float>(12, 0.125f), kFloat, "VEC4");
  attributes["JOINTS_1"] = g.add(std::vector<std::uint16_t>(12, 1), kUShort, "VEC4");
  attributes["WEIGHTS_1"] = g.add(std::vector<float>(12, 0.125f), kFloat, "VEC4");
  const auto loaded = load(g);
  ASSERT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
  EXPECT_TRUE(loaded.diagnostics.empty()) << allMessages(loaded.diagnostics);
  const auto& geometry = skinnedPrimitives(*loaded.document)[0].geometry;
  EXPECT_EQ(geometry.influences, 8);
  EXPECT_EQ(geometry.joints, (std::vector<std::uint16_t>{0, 1, 0, 0, 1, 1, 1, 1, 0, 1, 0, 0,
                                                         1, 1, 1, 1, 0, 1, 0, 0, 1, 1, 1, 1}));
  EXPECT_EQ(geometry.weights, std::vector<float>(24, 0.125f));
}

TEST(Reading, QuantizedPositionsWithKhrMeshQuantization) {
  Gltf g = skinnedTriangle();
  g.json["extensionsUsed"] = {"KHR_mesh_quantization"};
  g.json["extensionsRequired"] = {"KHR_mesh_quantization"};
  g.json["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = g.add(
      std::vector<std::int16_t>{0, 0, 0, 32767, 0, 0, 0, 32767, 0, 0, 0, 0}, kShort, "VEC3", true);
  // count is 4 shorts-triples above; use 3.
  g.json["accessors"].back()["count"] = 3;
  const auto loaded = load(g);
  ASSERT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
  EXPECT_EQ(skinnedPrimitives(*loaded.document)[0].geometry.positions, kTrianglePositions);
}

TEST(Reading, WeightsThatDoNotSumToOneAreRenormalisedWithOneWarning) {
  Gltf g = skinnedTriangle();
  auto& attributes = g.json["meshes"][0]["primitives"][0]["attributes"];
  attributes["WEIGHTS_0"] = g.add(
      std::vector<float>{0.5f, 0, 0, 0, 0.25f, 0.25f, 0, 0, 0.25f, 0.75f, 0, 0}, kFloat, "VEC4");
  // A second mesh node using the same mesh adds three more vertices, two of them off.
  g.json["nodes"].push_back({{"name", "body2"}, {"mesh", 0}, {"skin", 0}});
  g.json["scenes"][0]["nodes"].push_back(3);
  const auto loaded = load(g);
  ASSERT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
  ASSERT_EQ(loaded.diagnostics.size(), 1u) << allMessages(loaded.diagnostics);
  EXPECT_EQ(loaded.diagnostics[0].severity, Severity::kWarning);
  EXPECT_EQ(loaded.diagnostics[0].message,
            "test.gltf: skin weights of 4 vertices do not sum to 1 and were renormalised");
  const auto& geometry = skinnedPrimitives(*loaded.document)[0].geometry;
  EXPECT_EQ(geometry.weights,
            (std::vector<float>{1, 0, 0, 0, 0.5f, 0.5f, 0, 0, 0.25f, 0.75f, 0, 0}));
}

TEST(Reading, UnweightedVerticesAreBoundToTheFirstJoint) {
  Gltf g = skinnedTriangle();
  g.json["meshes"][0]["primitives"][0]["attributes"]["WEIGHTS_0"] =
      g.add(std::vector<float>{0, 0, 0, 0, 0.5f, 0.5f, 0, 0, 0.25f, 0.75f, 0, 0}, kFloat, "VEC4");
  const auto loaded = load(g);
  ASSERT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
  ASSERT_EQ(loaded.diagnostics.size(), 1u) << allMessages(loaded.diagnostics);
  EXPECT_NE(loaded.diagnostics[0].message.find("1 vertex has no skin weight"), std::string::npos);
  const auto& geometry = skinnedPrimitives(*loaded.document)[0].geometry;
  EXPECT_EQ(geometry.weights[0], 1.0f);
  EXPECT_EQ(geometry.joints[0], 0);
}

TEST(Reading, OtherModesAreSkippedWithAWarning) {
  Gltf g = skinnedTriangle();
  Json primitive = g.json["meshes"][0]["primitives"][0];
  primitive["mode"] = 1;
  g.json["meshes"][0]["primitives"].push_back(primitive);
  const auto loaded = load(g);
  ASSERT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
  ASSERT_EQ(loaded.diagnostics.size(), 1u);
  EXPECT_EQ(loaded.diagnostics[0].severity, Severity::kWarning);
  EXPECT_NE(loaded.diagnostics[0].message.find("mode LINES is not supported"), std::string::npos);
  ASSERT_EQ(skinnedPrimitives(*loaded.document).size(), 1u);
}

TEST(Reading, JointHierarchySkipsNodesThatAreNotJoints) {
  Gltf g = skinnedTriangle();
  // root -> helper (not a joint) -> {a, tip}; the skin lists root, tip, a:
  // tip's and a's parent is root; root's children in node order: a first.
  g.json["nodes"][1]["children"] = {3};
  g.json["nodes"].push_back({{"name", ""}, {"children", {4, 2}}});
  g.json["nodes"].push_back({{"name", "a"}});
  g.json["skins"][0]["joints"] = {1, 2, 4};
  const auto loaded = load(g);
  ASSERT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
  const auto& joints = sceneSkins(*loaded.document)[0].skeleton.joints;
  EXPECT_EQ(joints[1].parent, 0);
  EXPECT_EQ(joints[2].parent, 0);
  EXPECT_EQ(joints[0].children, (std::vector<int>{2, 1}));
  EXPECT_EQ(nodeName(*loaded.document, 3), "node3");
}

// --- bad input -------------------------------------------------------------------------------

TEST(BadInput, JsonAndContainerProblems) {
  expectLoadError(loadText(""), "the file is empty");
  expectLoadError(loadText("{\"asset\": "), "not valid JSON");
  expectLoadError(loadText("[1, 2]"), "the JSON is not an object");
  expectLoadError(loadText("{\"nodes\": []}"), "no \"asset\" object");
  expectLoadError(loadText("{\"asset\": {\"version\": \"1.0\"}}"),
                  "glTF version 1.0 is not supported");
  expectLoadError(loadText(std::string(10000, '[') + std::string(10000, ']')), "nested more than");
  std::string deep_extras =
      "{\"asset\": {\"version\": \"2.0\"}, \"extras\": " + std::string(500, '[') +
      std::string(500, ']') + "}";
  expectLoadError(loadText(deep_extras), "nested more than");
}

TEST(BadInput, TruncatedGlbAtEveryLength) {
  const SceneDocument arm = makeDemoArmScene();
  const auto glb = encodeScene(arm, true);
  ASSERT_TRUE(glb.ok());
  const auto whole = loadSceneFromMemory(glb.bytes, "arm.glb");
  ASSERT_TRUE(whole.document) << allMessages(whole.diagnostics);
  std::size_t step = 1;
  for (std::size_t length = 0; length < glb.bytes.size(); length += step) {
    if (length > 64) step = 97;  // every header byte, then a sample of the rest
    const std::vector<std::uint8_t> cut(glb.bytes.begin(),
                                        glb.bytes.begin() + static_cast<std::ptrdiff_t>(length));
    const auto loaded = loadSceneFromMemory(cut, "arm.glb");
    EXPECT_FALSE(loaded.document) << "length " << length;
    EXPECT_TRUE(hasErrors(loaded.diagnostics)) << "length " << length;
    if (length >= 4 && !loaded.diagnostics.empty()) {
      EXPECT_NE(loaded.diagnostics[0].message.find("truncated .glb"), std::string::npos)
          << length << ": " << loaded.diagnostics[0].message;
    }
  }
}

TEST(BadInput, OutOfRangeIndices) {
  {
    Gltf g = skinnedTriangle();
    g.json["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = 99;
    expectLoadError(load(g), "attribute NORMAL refers to accessor 99, but there are 3");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["accessors"][0]["bufferView"] = 42;
    expectLoadError(load(g), "accessor 0 refers to bufferView 42");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["bufferViews"][1]["buffer"] = 3;
    expectLoadError(load(g), "bufferView 1 refers to buffer 3");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["nodes"][1]["children"] = {7};
    expectLoadError(load(g), "has child 7, but there are 3 nodes");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["nodes"][0]["mesh"] = 5;
    expectLoadError(load(g), "refers to mesh 5, but there are 1");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["nodes"][0]["skin"] = 2;
    expectLoadError(load(g), "refers to skin 2, but there are 1");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["skins"][0]["joints"] = {1, 9};
    expectLoadError(load(g), "skin 0 has joint 9, but there are 3 nodes");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["skins"][0]["inverseBindMatrices"] = 12;
    expectLoadError(load(g), "inverseBindMatrices refers to accessor 12");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["meshes"][0]["primitives"][0]["indices"] = 8;
    expectLoadError(load(g), "indices refer to accessor 8, but there are 3");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["scenes"][0]["nodes"] = {0, 4};
    expectLoadError(load(g), "scene 0 refers to node 4");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["meshes"][0]["primitives"][0]["indices"] =
        g.add(std::vector<std::uint16_t>{0, 1, 3}, kUShort, "SCALAR");
    expectLoadError(load(g), "index 3 at position 2 is out of range (3 vertices)");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["meshes"][0]["primitives"][0]["attributes"]["JOINTS_0"] =
        g.add(std::vector<std::uint8_t>{0, 0, 0, 0, 0, 0, 0, 0, 0, 5, 0, 0}, kUByte, "VEC4");
    expectLoadError(load(g), "vertex 2 refers to joint 5 but skin 'skin0' has 2 joints");
  }
  {
    Gltf g = skinnedTriangle();
    const int input = g.add(std::vector<float>{0, 1}, kFloat, "SCALAR");
    g.json["animations"] = Json::array(
        {{{"samplers", {{{"input", input}, {"output", 40}}}},
          {"channels", {{{"sampler", 0}, {"target", {{"node", 1}, {"path", "rotation"}}}}}}}});
    expectLoadError(load(g), "output refers to accessor 40");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["animations"] = Json::array(
        {{{"samplers", Json::array()},
          {"channels", {{{"sampler", 3}, {"target", {{"node", 1}, {"path", "rotation"}}}}}}}});
    expectLoadError(load(g), "channel 0 refers to sampler 3");
  }
}

// tinygltf keeps most indices in an int: before the 64-bit checks, 2^32 + 3 was read as 3.
TEST(BadInput, IndexFieldsAreCheckedAs64BitValuesBeforeTinygltfNarrowsThem) {
  const std::string too_large = ", more than the largest value bulgekit reads (2147483647)";
  {
    Gltf g = skinnedTriangle();
    g.json["skins"][0]["joints"] = {1, 4294967298ull};  // 2 once truncated: a valid joint
    expectLoadError(load(g), "test.gltf: skin 0: 'joints[1]' is 4294967298" + too_large);
  }
  {
    Gltf g = skinnedTriangle();
    g.json["nodes"][0]["mesh"] = 4294967296ull;  // 0 once truncated
    expectLoadError(load(g), "test.gltf: node 0: 'mesh' is 4294967296" + too_large);
  }
  {
    Gltf g = skinnedTriangle();
    g.json["accessors"][0]["sparse"] = {{"count", 4294967299ull},  // 3 once truncated
                                        {"indices", {{"bufferView", 1}, {"componentType", kUByte}}},
                                        {"values", {{"bufferView", 0}}}};
    expectLoadError(load(g), "test.gltf: accessor 0 sparse: 'count' is 4294967299" + too_large);
  }
  {
    Gltf g = skinnedTriangle();
    g.json["accessors"][0]["componentType"] = 4294967296ull + kFloat;
    expectLoadError(load(g), "accessor 0: 'componentType' is 4294972422" + too_large);
  }
  {
    Gltf g = skinnedTriangle();
    g.json["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 4294967296ull;
    expectLoadError(load(g), "mesh 0 primitive 0: 'attributes.POSITION' is 4294967296" + too_large);
  }
  {
    Gltf g = skinnedTriangle();
    g.json["nodes"][0]["mesh"] = 0.5;  // tinygltf dropped it: the node had no mesh
    expectLoadError(load(g), "node 0: 'mesh' must be a whole number, not 0.5");
    g.json["nodes"][0]["mesh"] = "0";
    expectLoadError(load(g), "node 0: 'mesh' must be a whole number, not the string '0'");
    g.json["nodes"][0]["mesh"] = -1;
    expectLoadError(load(g), "node 0: 'mesh' is -1, but it must not be negative");
  }
  {
    // A hundred thousand bad fields give a few errors, not 100000.
    Gltf g = skinnedTriangle();
    g.json["scenes"][0]["nodes"] = Json::array();
    for (int i = 0; i < 100000; ++i) g.json["scenes"][0]["nodes"].push_back(-1);
    const SceneLoadResult loaded = load(g);
    EXPECT_FALSE(loaded.document);
    ASSERT_EQ(loaded.diagnostics.size(), 21u);
    EXPECT_EQ(loaded.diagnostics.back().message, "test.gltf: and 99980 more fields like these");
  }
}

TEST(BadInput, DataUrisAreCheckedBeforeTheyAreDecodedAndNeverEchoedWhole) {
  {
    Gltf g = skinnedTriangle();
    Json j = g.withBuffer();
    j["buffers"][0]["byteLength"] = g.bin.size() + 4;
    expectLoadError(loadText(j.dump()),
                    "buffer 0: its data: URI holds " + std::to_string(g.bin.size()) +
                        " bytes, but its byteLength is " + std::to_string(g.bin.size() + 4));
  }
  {
    // 10 MB of something that is not base64: one short line, not a 10 MB one.
    Gltf g = skinnedTriangle();
    Json j = g.withBuffer();
    j["buffers"][0]["uri"] = "data:application/octet-stream;base64," + std::string(10000000, '!');
    const SceneLoadResult loaded = loadText(j.dump());
    expectLoadError(loaded, "buffer 0: its data: URI 'data:application/octet-stream;base64,!!!");
    for (const Diagnostic& d : loaded.diagnostics) EXPECT_LT(d.message.size(), 200u) << d.message;
    j["buffers"][0]["uri"] = "data:application/x-unknown;base64," + std::string(10000000, 'A');
    const SceneLoadResult unknown = loadText(j.dump());
    expectLoadError(unknown, "is not a data: URI glTF allows for a buffer");
    for (const Diagnostic& d : unknown.diagnostics) EXPECT_LT(d.message.size(), 250u) << d.message;
  }
}

TEST(BadInput, StructuralProblems) {
  {
    Gltf g = skinnedTriangle();
    g.json["skins"][0]["joints"] = Json::array();
    expectLoadError(load(g), "skin 0 has no joints");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["meshes"][0]["primitives"][0]["attributes"].erase("POSITION");
    expectLoadError(load(g), "mesh 'tri' primitive 0: has no POSITION attribute");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["meshes"][0]["primitives"][0]["attributes"].erase("WEIGHTS_0");
    expectLoadError(load(g), "has no WEIGHTS_0 attribute");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["meshes"][0]["primitives"] = Json::array();
    expectLoadError(load(g), "mesh 0 has no primitives");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["nodes"][2]["children"] = {1};
    expectLoadError(load(g), "is part of a cycle");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["nodes"][0]["children"] = {2};
    expectLoadError(load(g), "node 2 has two parents");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["accessors"][2]["componentType"] = kShort;
    expectLoadError(load(g), "WEIGHTS_0 (accessor 2) has component type SHORT");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["accessors"][0]["type"] = "VEC2";
    expectLoadError(load(g), "POSITION (accessor 0) is VEC2, not VEC3");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["extensionsRequired"] = {"KHR_draco_mesh_compression"};
    expectLoadError(load(g), "requires the extension KHR_draco_mesh_compression");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["nodes"][1]["rotation"] = {0, 0, 1};
    expectLoadError(load(g), "rotation has 3 numbers, not 4");
  }
}

TEST(BadInput, AccessorDataRunningPastItsBufferView) {
  {
    Gltf g = skinnedTriangle();
    g.json["accessors"][0]["count"] = 4;
    expectLoadError(load(g),
                    "accessor 0: its data runs past the end of bufferView 0 (4 elements from byte "
                    "0 need 48 bytes; the view has 36)");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["accessors"][1]["byteOffset"] = 4;
    expectLoadError(load(g), "accessor 1: its data runs past the end of bufferView 1");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["accessors"][0]["count"] = 1ull << 62;
    expectLoadError(load(g), "accessor 0: its data runs past the end of bufferView 0");
  }
  {
    Gltf g = skinnedTriangle();
    g.accessor({{"componentType", kFloat}, {"count", 1ull << 40}, {"type", "VEC3"}});
    expectLoadError(load(g), "accessor 3 has no data and a count of 1099511627776");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["bufferViews"][0]["byteLength"] = 100000;
    expectLoadError(load(g), "bufferView 0 runs past the end of buffer 0");
  }
}

// NaN cannot be written in JSON: it comes in the binary data.
TEST(BadInput, NaNInPositionsWeightsMatricesAndAnimation) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  {
    Gltf g = skinnedTriangleBase();
    const int p = g.add(std::vector<float>{0, 0, 0, nan, 0, 0, 0, 1, 0}, kFloat, "VEC3");
    g.json["accessors"][p]["min"] = {0, 0, 0};
    g.json["accessors"][p]["max"] = {1, 1, 0};
    const int j = g.add(std::vector<std::uint8_t>(12, 0), kUByte, "VEC4");
    const int w = g.add(std::vector<float>{1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0}, kFloat, "VEC4");
    g.json["meshes"] =
        Json::array({{{"primitives",
                       {{{"attributes", {{"POSITION", p}, {"JOINTS_0", j}, {"WEIGHTS_0", w}}}}}}}});
    expectLoadError(load(g), "POSITION (accessor 0) holds NaN or infinity");
  }
  {
    Gltf g = skinnedTriangle();
    g.json["meshes"][0]["primitives"][0]["attributes"]["WEIGHTS_0"] =
        g.add(std::vector<float>{nan, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0}, kFloat, "VEC4");
    expectLoadError(load(g), "WEIGHTS_0 (accessor 3) holds NaN or infinity");
  }
  {
    Gltf g = skinnedTriangle();
    std::vector<float> ibm(32, 0);
    ibm[5] = nan;
    g.json["skins"][0]["inverseBindMatrices"] = g.add(ibm, kFloat, "MAT4");
    expectLoadError(load(g), "inverseBindMatrices (accessor 3) holds NaN or infinity");
  }
  {
    Gltf g = skinnedTriangle();
    const int input = g.add(std::vector<float>{0, 1}, kFloat, "SCALAR");
    const int output = g.add(std::vector<float>{0, 0, 0, 1, 0, nan, 0, 1}, kFloat, "VEC4");
    g.json["animations"] = Json::array(
        {{{"name", "wave"},
          {"samplers", {{{"input", input}, {"output", output}}}},
          {"channels", {{{"sampler", 0}, {"target", {{"node", 1}, {"path", "rotation"}}}}}}}});
    expectLoadError(load(g), "animation 'wave' channel 0: its values hold NaN or infinity");
  }
  {
    Gltf g = skinnedTriangle();
    const int input = g.add(std::vector<float>{0, nan}, kFloat, "SCALAR");
    const int output = g.add(std::vector<float>{0, 0, 0, 0, 0, 0}, kFloat, "VEC3");
    g.json["animations"] = Json::array(
        {{{"samplers", {{{"input", input}, {"output", output}}}},
          {"channels", {{{"sampler", 0}, {"target", {{"node", 1}, {"path", "translation"}}}}}}}});
    expectLoadError(load(g), "its keyframe times hold NaN or infinity");
  }
  {
    Gltf g = skinnedTriangle();
    const int input = g.add(std::vector<float>{1, 0}, kFloat, "SCALAR");
    const int output = g.add(std::vector<float>{0, 0, 0, 0, 0, 0}, kFloat, "VEC3");
    g.json["animations"] = Json::array(
        {{{"samplers", {{{"input", input}, {"output", output}}}},
          {"channels", {{{"sampler", 0}, {"target", {{"node", 1}, {"path", "translation"}}}}}}}});
    expectLoadError(load(g), "keyframe times do not strictly increase");
  }
}

TEST(BadInput, FilesAndExternalBuffers) {
  const fs::path dir = scratch("bad_files");
  expectLoadError(loadScene(dir / "missing.gltf"), "cannot open", (dir / "missing.gltf").string());
  expectLoadError(loadScene(dir), "is a directory", dir.string());
  Gltf g = skinnedTriangle();
  Json j = g.json;
  j["buffers"] = Json::array({{{"byteLength", g.bin.size()}, {"uri", "tri.bin"}}});
  bulgekit::testing::writeText(dir / "tri.gltf", j.dump());
  expectLoadError(loadScene(dir / "tri.gltf"), "tri.bin",
                  (dir / "tri.gltf").string());  // the .bin is missing
  const std::string text = j.dump();
  expectLoadError(
      loadSceneFromMemory(std::vector<std::uint8_t>(text.begin(), text.end()), "mem.gltf"),
      "cannot be read for a scene held in memory", "mem.gltf");
  // With the .bin beside it, it reads.
  std::ofstream(dir / "tri.bin", std::ios::binary)
      .write(reinterpret_cast<const char*>(g.bin.data()),
             static_cast<std::streamsize>(g.bin.size()));
  const auto loaded = loadScene(dir / "tri.gltf");
  ASSERT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
  EXPECT_EQ(skinnedPrimitives(*loaded.document)[0].geometry.positions, kTrianglePositions);
  // A .glb read from a file.
  const auto glb = g.glb();
  std::ofstream(dir / "tri.glb", std::ios::binary)
      .write(reinterpret_cast<const char*>(glb.data()), static_cast<std::streamsize>(glb.size()));
  const auto from_glb = loadScene(dir / "tri.glb");
  ASSERT_TRUE(from_glb.document) << allMessages(from_glb.diagnostics);
  EXPECT_EQ(skinnedPrimitives(*from_glb.document)[0].geometry.positions, kTrianglePositions);
}

// The rules of docs/scenes.md "Files a scene names", through loadScene (the resolver itself:
// tests/scene_uri_test.cpp).
TEST(BadInput, ExternalFilesAreReadOnlyUnderTheResolverRules) {
  const fs::path dir = scratch("resolver_rules");
  fs::create_directories(dir / "wire");
  fs::create_directories(dir / "outside");
  Gltf g = skinnedTriangle();
  const std::string bin(g.bin.begin(), g.bin.end());
  const auto scene_with = [&](const Json& buffers, const Json& images = Json()) {
    Json j = g.json;
    j["buffers"] = buffers;
    if (!images.is_null()) j["images"] = images;
    bulgekit::testing::writeText(dir / "wire" / "scene.gltf", j.dump());
    return loadScene(dir / "wire" / "scene.gltf");
  };
  const std::string name = (dir / "wire" / "scene.gltf").string();
  bulgekit::testing::writeText(dir / "outside" / "tri.bin", bin);
  expectLoadError(
      scene_with(Json::array({{{"byteLength", bin.size()}, {"uri", "../outside/tri.bin"}}})),
      "buffer 0: uri '../outside/tri.bin' is refused: it leads outside the scene's folder", name);
  // Percent-decoded as RFC 3986 says: '+' is a '+', %20 a space.
  bulgekit::testing::writeText(dir / "wire" / "a+b.bin", bin);
  bulgekit::testing::writeText(dir / "wire" / "a b.bin", bin);
  const auto plus = scene_with(Json::array({{{"byteLength", bin.size()}, {"uri", "a+b.bin"}}}));
  ASSERT_TRUE(plus.document) << allMessages(plus.diagnostics);
  const auto space = scene_with(Json::array({{{"byteLength", bin.size()}, {"uri", "a%20b.bin"}}}));
  ASSERT_TRUE(space.document) << allMessages(space.diagnostics);
  // tinygltf would read both as "a b.bin": two different files under one name are an error.
  expectLoadError(scene_with(Json::array({{{"byteLength", bin.size()}, {"uri", "a+b.bin"}},
                                          {{"byteLength", bin.size()}, {"uri", "a%20b.bin"}}})),
                  "buffer 1: uri 'a%20b.bin' names a different file than another buffer's uri",
                  name);
  // A file larger than byteLength is refused before it is read.
  bulgekit::testing::writeText(dir / "wire" / "big.bin", bin + "more");
  expectLoadError(scene_with(Json::array({{{"byteLength", bin.size()}, {"uri", "big.bin"}}})),
                  "buffer 0: uri 'big.bin' is refused: the file is " +
                      std::to_string(bin.size() + 4) + " bytes, more than the " +
                      std::to_string(bin.size()) + " it may have",
                  name);
  // An image that names no file is a warning, and kept; one outside is an error.
  const Json buffers = Json::array({{{"byteLength", bin.size()}, {"uri", "a+b.bin"}}});
  const auto missing = scene_with(buffers, Json::array({{{"uri", "gone.png"}}}));
  ASSERT_TRUE(missing.document) << allMessages(missing.diagnostics);
  ASSERT_EQ(missing.diagnostics.size(), 1u) << allMessages(missing.diagnostics);
  EXPECT_EQ(missing.diagnostics[0].severity, Severity::kWarning);
  EXPECT_NE(missing.diagnostics[0].message.find("image 0: uri 'gone.png' names no file"),
            std::string::npos)
      << missing.diagnostics[0].message;
  expectLoadError(scene_with(buffers, Json::array({{{"uri", "../outside/tri.bin"}}})),
                  "image 0: uri '../outside/tri.bin' is refused: it leads outside", name);
}

// Random damage to a valid .glb: the reader may refuse it, never crash.
RC_GTEST_PROP(BadInput, DamagedGlbNeverCrashes, ()) {
  static const std::vector<std::uint8_t> glb = skinnedTriangle().glb();
  std::vector<std::uint8_t> bytes = glb;
  const auto edits = *rc::gen::inRange(1, 8);
  for (int i = 0; i < edits; ++i) {
    const auto at = *rc::gen::inRange<std::size_t>(0, bytes.size());
    bytes[at] = *rc::gen::arbitrary<std::uint8_t>();
  }
  const auto loaded = loadSceneFromMemory(bytes, "damaged.glb");
  RC_ASSERT(loaded.document.has_value() || hasErrors(loaded.diagnostics));
}

// --- joint attributes ----------------------------------------------------------------------

TEST(JointAttributes, AreReadFromNodeExtras) {
  Gltf g = skinnedTriangle();
  g.json["nodes"][1]["extras"] = {{"bulge_code", 5},       {"bulge_factor", 0.5},
                                  {"bulge_angle", 45},     {"bulge_mirror", true},
                                  {"bulge_driver", "tip"}, {"other", "x"}};
  g.json["nodes"][2]["extras"] = {{"bulge_code", 7.0}, {"bulge_mirror", 0}};
  const auto loaded = load(g);
  ASSERT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
  EXPECT_TRUE(loaded.diagnostics.empty()) << allMessages(loaded.diagnostics);
  const auto& joints = sceneSkins(*loaded.document)[0].skeleton.joints;
  ASSERT_TRUE(joints[0].bulge);
  EXPECT_EQ(*joints[0].bulge, (BulgeAttributes{5, 0.5, 45, true, "tip"}));
  ASSERT_TRUE(joints[1].bulge);
  EXPECT_EQ(*joints[1].bulge, (BulgeAttributes{7, 1.0, 90, false, ""}));
  const auto references = bulgeReferences(*loaded.document);
  ASSERT_EQ(references.size(), 2u);
  EXPECT_EQ(references[0].joint, "root");
  EXPECT_EQ(references[0].node, 1);
  EXPECT_EQ(references[0].code, 5);
  EXPECT_EQ(references[1].joint, "tip");
  EXPECT_EQ(references[1].code, 7);
}

TEST(JointAttributes, BadTypesAreErrorsThatKeepTheDocument) {
  const std::vector<std::pair<Json, std::string>> cases = {
      {{{"bulge_code", "five"}},
       "joint 'root' (node 1): bulge_code must be an integer, not \"five\""},
      {{{"bulge_code", 2.5}}, "bulge_code must be an integer, not 2.5"},
      {{{"bulge_code", -1}}, "bulge_code -1 is outside 0..2147483647"},
      {{{"bulge_code", 4294967296ll}}, "bulge_code 4294967296 is outside 0..2147483647"},
      {{{"bulge_code", 5}, {"bulge_factor", "big"}}, "bulge_factor must be a number"},
      {{{"bulge_code", 5}, {"bulge_angle", true}}, "bulge_angle must be a number of degrees"},
      {{{"bulge_code", 5}, {"bulge_angle", -10}}, "bulge_angle must not be negative"},
      {{{"bulge_code", 5}, {"bulge_mirror", 2}}, "bulge_mirror must be true or false, not 2"},
      {{{"bulge_code", 5}, {"bulge_driver", 3}},
       "bulge_driver must be a joint name (a string), not 3"},
  };
  for (const auto& [extras, message] : cases) {
    SCOPED_TRACE(extras.dump());
    Gltf g = skinnedTriangle();
    g.json["nodes"][1]["extras"] = extras;
    const auto loaded = load(g);
    ASSERT_TRUE(loaded.document);
    ASSERT_EQ(loaded.diagnostics.size(), 1u) << allMessages(loaded.diagnostics);
    EXPECT_EQ(loaded.diagnostics[0].severity, Severity::kError);
    EXPECT_NE(loaded.diagnostics[0].message.find("test.gltf: "), std::string::npos);
    EXPECT_NE(loaded.diagnostics[0].message.find(message), std::string::npos)
        << loaded.diagnostics[0].message;
    EXPECT_FALSE(sceneSkins(*loaded.document)[0].skeleton.joints[0].bulge);
    // The code still counts as a reference when only another key is bad.
    const auto references = bulgeReferences(*loaded.document);
    if (extras["bulge_code"] == 5) {
      ASSERT_EQ(references.size(), 1u);
      EXPECT_EQ(references[0].code, 5);
    } else {
      EXPECT_TRUE(references.empty());
    }
    // assign repairs it.
    SceneDocument document = *loaded.document;
    EXPECT_TRUE(assignBulge(document, "root", bulge(3)).ok());
    EXPECT_EQ(sceneSkins(document)[0].skeleton.joints[0].bulge->code, 3);
  }
}

TEST(JointAttributes, AssignAndUnassignKeepOtherExtras) {
  const fs::path dir = scratch("assign");
  Gltf g = skinnedTriangle();
  const Json other = {
      {"note", "keep me"},
      {"nested",
       {{"list", {1, 2, Json::object()}}, {"nothing", nullptr}, {"empty", Json::array()}}},
      {"big", 12345678901234ll}};
  g.json["nodes"][1]["extras"] = other;
  g.json["nodes"][2]["extras"] = {{"bulge_code", 1}, {"keep", true}};
  auto loaded = load(g);
  ASSERT_TRUE(loaded.document);
  SceneDocument& doc = *loaded.document;
  const BulgeAttributes attributes{12, 0.75, 60, true, "tip"};
  ASSERT_TRUE(assignBulge(doc, "root", attributes).ok());
  EXPECT_EQ(*sceneSkins(doc)[0].skeleton.joints[0].bulge, attributes);
  ASSERT_TRUE(saveScene(doc, dir / "assigned.gltf").ok());
  const Json written = readJson(dir / "assigned.gltf");
  Json expected = other;
  expected["bulge_code"] = 12;
  expected["bulge_factor"] = 0.75;
  expected["bulge_angle"] = 60.0;
  expected["bulge_mirror"] = true;
  expected["bulge_driver"] = "tip";
  EXPECT_EQ(written["nodes"][1]["extras"], expected);
  EXPECT_EQ(written["nodes"][2]["extras"], g.json["nodes"][2]["extras"]);

  auto reread = loadScene(dir / "assigned.gltf");
  ASSERT_TRUE(reread.document) << allMessages(reread.diagnostics);
  EXPECT_EQ(*sceneSkins(*reread.document)[0].skeleton.joints[0].bulge, attributes);
  // An empty driver removes the key.
  ASSERT_TRUE(assignBulge(*reread.document, "root", BulgeAttributes{12, 0.75, 60, true, ""}).ok());
  ASSERT_TRUE(unassignBulge(*reread.document, "root").ok());
  EXPECT_FALSE(sceneSkins(*reread.document)[0].skeleton.joints[0].bulge);
  ASSERT_TRUE(saveScene(*reread.document, dir / "unassigned.gltf").ok());
  EXPECT_EQ(readJson(dir / "unassigned.gltf")["nodes"][1]["extras"], other);
  // Unassigning the only keys removes extras altogether; unassigning nothing is fine.
  ASSERT_TRUE(unassignBulge(*reread.document, "tip").ok());
  ASSERT_TRUE(saveScene(*reread.document, dir / "unassigned2.gltf").ok());
  EXPECT_EQ(readJson(dir / "unassigned2.gltf")["nodes"][2]["extras"], (Json{{"keep", true}}));
  EXPECT_TRUE(unassignBulge(*reread.document, "tip").ok());
  // The rest of the file did not change.
  Json a = readJson(dir / "assigned.gltf");
  Json b = readJson(dir / "unassigned2.gltf");
  a["nodes"][1].erase("extras");
  b["nodes"][1].erase("extras");
  a["nodes"][2].erase("extras");
  b["nodes"][2].erase("extras");
  EXPECT_EQ(a, b);
}

TEST(JointAttributes, AssignErrors) {
  Gltf g = skinnedTriangle();
  g.json["nodes"].push_back({{"name", "tip"}});  // a second node called "tip", not a joint
  g.json["nodes"].push_back({{"name", "loose"}});
  g.json["scenes"][0]["nodes"] = {0, 1, 3, 4};
  auto loaded = load(g);
  ASSERT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
  SceneDocument& doc = *loaded.document;
  const auto message = [&](const Status& status) {
    return !status.ok() ? std::string(status.message()) : std::string("(no error)");
  };
  EXPECT_EQ(message(assignBulge(doc, "nobody", bulge(1))),
            "test.gltf: no joint called 'nobody' (no node has that name)");
  EXPECT_EQ(message(assignBulge(doc, "body", bulge(1))),
            "test.gltf: node 'body' is not a joint of any skin");
  EXPECT_EQ(message(unassignBulge(doc, "loose")),
            "test.gltf: node 'loose' is not a joint of any skin");
  EXPECT_TRUE(assignBulge(doc, "tip", bulge(1)).ok());  // the joint called tip, not the other node
  EXPECT_EQ(message(assignBulge(doc, "root", bulge(-3))),
            "test.gltf: joint 'root': bulge code -3 is outside 0..2147483647");
  EXPECT_NE(message(assignBulge(doc, "root", bulge(1, std::nan(""))))
                .find("factor must be a finite number"),
            std::string::npos);
  EXPECT_NE(
      message(assignBulge(doc, "root", bulge(1, 1, -5))).find("angle must be a finite number"),
      std::string::npos);
  EXPECT_EQ(message(assignBulge(doc, "root", bulge(1, 1, 90, false, "body"))),
            "test.gltf: joint 'root': driver 'body' is not a joint of the same skin");
  g.json["nodes"][4]["name"] = "root";
  g.json["skins"].push_back({{"joints", {4}}});
  auto ambiguous = load(g);
  ASSERT_TRUE(ambiguous.document);
  EXPECT_NE(message(assignBulge(*ambiguous.document, "root", bulge(1))).find("is ambiguous"),
            std::string::npos);
}

RC_GTEST_PROP(JointAttributes, AssignedValuesSurviveSaveAndLoad, ()) {
  static const fs::path dir = scratch("assign_property");
  BulgeAttributes attributes;
  attributes.code = *rc::gen::inRange<std::int32_t>(0, std::numeric_limits<std::int32_t>::max());
  attributes.factor =
      *rc::gen::map(rc::gen::inRange(-100000, 100000), [](int v) { return v / 977.0; });
  attributes.angle = *rc::gen::map(rc::gen::inRange(0, 400000), [](int v) { return v / 1009.0; });
  attributes.mirror = *rc::gen::arbitrary<bool>();
  attributes.driver = *rc::gen::element(std::string(), std::string("tip"), std::string("root"));
  auto loaded = load(skinnedTriangle());
  RC_ASSERT(loaded.document.has_value());
  RC_ASSERT(assignBulge(*loaded.document, "root", attributes).ok());
  RC_ASSERT(saveScene(*loaded.document, dir / "p.glb").ok());
  const auto reread = loadScene(dir / "p.glb");
  RC_ASSERT(reread.document.has_value());
  RC_ASSERT(*sceneSkins(*reread.document)[0].skeleton.joints[0].bulge == attributes);
}

// --- saving ---------------------------------------------------------------------------------

// A file using most of glTF: extras and extensions everywhere, including the
// values tinygltf itself would lose (nulls, empty arrays, 64-bit integers).
Gltf richScene() {
  Gltf g = skinnedTriangle();
  const Json odd = {
      {"null", nullptr},           {"empty_list", Json::array()}, {"empty_object", Json::object()},
      {"big", 9007199254740993ll}, {"pi", 3.141592653589793},     {"text", "é ✓"}};
  g.json["asset"] = {
      {"version", "2.0"}, {"generator", "hand"}, {"copyright", "nobody"}, {"extras", odd}};
  g.json["extensionsUsed"] = {"KHR_materials_emissive_strength", "EXT_made_up"};
  g.json["extensions"] = {{"EXT_made_up", {{"list", Json::array()}, {"value", 1}}}};
  g.json["extras"] = odd;
  g.json["nodes"][0]["extras"] = odd;
  g.json["nodes"][1]["extensions"] = {{"EXT_made_up", {{"joint", true}}}};
  g.json["nodes"].push_back({{"name", "cam"},
                             {"camera", 0},
                             {"matrix", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 10, 1}}});
  g.json["scenes"][0]["nodes"].push_back(3);
  g.json["scenes"][0]["extras"] = odd;
  g.json["skins"][0]["name"] = "rig";
  g.json["skins"][0]["extras"] = odd;
  g.json["skins"][0]["extensions"] = {{"EXT_made_up", {{"skin", 1}}}};
  g.json["skins"][0]["skeleton"] = 1;
  g.json["accessors"][0]["extensions"] = {{"EXT_made_up", {{"accessor", 1}}}};
  g.json["accessors"][0]["name"] = "positions";
  g.json["bufferViews"][0]["extras"] = odd;
  g.json["bufferViews"][0]["name"] = "view";
  g.json["meshes"][0]["extras"] = odd;
  g.json["meshes"][0]["primitives"][0]["material"] = 0;
  g.json["meshes"][0]["primitives"][0]["extras"] = odd;
  g.json["materials"] = Json::array(
      {{{"name", "glow"},
        {"emissiveFactor", {1, 0.5, 0}},
        {"doubleSided", true},
        {"alphaMode", "MASK"},
        {"alphaCutoff", 0.25},
        {"pbrMetallicRoughness",
         {{"baseColorFactor", {1, 0, 0, 1}},
          {"metallicFactor", 0.1},
          {"baseColorTexture", {{"index", 0}, {"texCoord", 0}}}}},
        {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 4}}}}},
        {"extras", odd}}});
  g.json["textures"] = Json::array({{{"source", 0}, {"sampler", 0}, {"extras", odd}}});
  g.json["samplers"] = Json::array({{{"magFilter", 9729}, {"wrapS", 33071}, {"extras", odd}}});
  g.json["images"] = Json::array(
      {{{"name", "pixel"}, {"uri", "data:image/png;base64,iVBORw0KGgo="}, {"extras", odd}}});
  g.json["cameras"] = Json::array({{{"type", "perspective"},
                                    {"perspective", {{"yfov", 0.8}, {"znear", 0.01}}},
                                    {"extras", odd}}});
  const int input = g.add(std::vector<float>{0, 1}, kFloat, "SCALAR");
  const int output = g.add(std::vector<float>{0, 0, 0, 1, 2, 3}, kFloat, "VEC3");
  g.json["animations"] = Json::array(
      {{{"name", "move"},
        {"samplers",
         {{{"input", input}, {"output", output}, {"interpolation", "LINEAR"}, {"extras", odd}}}},
        {"channels",
         {{{"sampler", 0}, {"target", {{"node", 1}, {"path", "translation"}}}, {"extras", odd}}}},
        {"extras", odd}}});
  return g;
}

void expectSameExceptBuffers(Json a, Json b) {
  a.erase("buffers");
  b.erase("buffers");
  for (auto it = a.begin(); it != a.end(); ++it) EXPECT_EQ(*it, b[it.key()]) << it.key();
  EXPECT_EQ(a, b);
}

TEST(Saving, UnchangedSceneIsWrittenBackAsRead) {
  const fs::path dir = scratch("rich");
  Gltf g = richScene();
  Json source = g.json;
  source["buffers"] = Json::array({{{"byteLength", g.bin.size()},
                                    {"uri", "rich.bin"},
                                    {"name", "data"},
                                    {"extras", {{"k", 1}}}}});
  bulgekit::testing::writeText(dir / "rich.gltf", source.dump(1));
  std::ofstream(dir / "rich.bin", std::ios::binary)
      .write(reinterpret_cast<const char*>(g.bin.data()),
             static_cast<std::streamsize>(g.bin.size()));
  const auto loaded = loadScene(dir / "rich.gltf");
  ASSERT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
  EXPECT_TRUE(loaded.diagnostics.empty()) << allMessages(loaded.diagnostics);

  // Same folder: everything as read, the external .bin kept (not rewritten).
  const auto bin_time = fs::last_write_time(dir / "rich.bin");
  ASSERT_TRUE(saveScene(*loaded.document, dir / "copy.gltf").ok());
  const Json copy = readJson(dir / "copy.gltf");
  expectSameExceptBuffers(source, copy);
  EXPECT_EQ(copy["buffers"], source["buffers"]);
  EXPECT_EQ(fs::last_write_time(dir / "rich.bin"), bin_time);

  // Another folder: the buffer is embedded, with the same bytes.
  fs::create_directories(dir / "elsewhere");
  ASSERT_TRUE(saveScene(*loaded.document, dir / "elsewhere" / "copy.gltf").ok());
  const Json moved = readJson(dir / "elsewhere" / "copy.gltf");
  expectSameExceptBuffers(source, moved);
  const std::string uri = moved["buffers"][0]["uri"];
  ASSERT_EQ(uri.rfind("data:application/octet-stream;base64,", 0), 0u);
  EXPECT_EQ(base64Decode(uri.substr(uri.find(',') + 1)), g.bin);
  EXPECT_EQ(moved["buffers"][0]["extras"], source["buffers"][0]["extras"]);

  // GLB: the same JSON, the buffer in the BIN chunk.
  ASSERT_TRUE(saveScene(*loaded.document, dir / "copy.glb").ok());
  const Json glb = readJson(dir / "copy.glb");
  expectSameExceptBuffers(source, glb);
  EXPECT_FALSE(glb["buffers"][0].contains("uri"));
  EXPECT_EQ(glb["buffers"][0]["byteLength"], g.bin.size());
  auto bin = glbBin(dir / "copy.glb");
  bin.resize(g.bin.size());
  EXPECT_EQ(bin, g.bin);
  // And back: glb -> glb is byte for byte.
  const auto reread = loadScene(dir / "copy.glb");
  ASSERT_TRUE(reread.document) << allMessages(reread.diagnostics);
  ASSERT_TRUE(saveScene(*reread.document, dir / "copy2.glb").ok());
  EXPECT_EQ(readBytes(dir / "copy.glb"), readBytes(dir / "copy2.glb"));
}

TEST(Saving, ExternalImagesKeepTheirUriOrAreEmbeddedWhenMoved) {
  const fs::path dir = scratch("images");
  Gltf g = richScene();
  g.json["images"][0]["uri"] = "tex%20ture.png";
  bulgekit::testing::writeText(dir / "tex ture.png", "not really a png");
  bulgekit::testing::writeText(dir / "scene.gltf", g.text());
  const auto loaded = loadScene(dir / "scene.gltf");
  ASSERT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
  ASSERT_TRUE(saveScene(*loaded.document, dir / "same.gltf").ok());
  EXPECT_EQ(readJson(dir / "same.gltf")["images"][0]["uri"], "tex%20ture.png");
  ASSERT_TRUE(saveScene(*loaded.document, dir / "same.glb").ok());
  EXPECT_EQ(readJson(dir / "same.glb")["images"][0]["uri"], "tex%20ture.png");
  fs::create_directories(dir / "other");
  ASSERT_TRUE(saveScene(*loaded.document, dir / "other" / "moved.glb").ok());
  const std::string uri = readJson(dir / "other" / "moved.glb")["images"][0]["uri"];
  ASSERT_EQ(uri.rfind("data:image/png;base64,", 0), 0u);
  const auto bytes = base64Decode(uri.substr(uri.find(',') + 1));
  EXPECT_EQ(std::string(bytes.begin(), bytes.end()), "not really a png");
}

TEST(Saving, IsAtomicAndReportsErrors) {
  const fs::path dir = scratch("atomic");
  const SceneDocument arm = makeDemoArmScene();
  bulgekit::testing::writeText(dir / "arm.glb", "old");
  fs::permissions(dir / "arm.glb",
                  fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
  ASSERT_TRUE(saveScene(arm, dir / "arm.glb").ok());
  EXPECT_EQ(fs::status(dir / "arm.glb").permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write | fs::perms::group_read);
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& entry : fs::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1u);  // no temporary file left behind
  const auto error = saveScene(arm, dir / "no" / "such" / "dir" / "arm.glb");
  ASSERT_FALSE(error.ok());
  EXPECT_NE(error.message().find("arm.glb: cannot create a temporary file beside it"),
            std::string::npos)
      << error.message();
  const auto memory = encodeScene(arm, false);
  ASSERT_TRUE(memory.ok());
  EXPECT_TRUE(loadSceneFromMemory(memory.bytes, "memory.gltf").document);
}

// --- writing results ---------------------------------------------------------------------

std::vector<DeformedPrimitive> skinnedAt(const SceneDocument& document, int animation,
                                         double time) {
  std::vector<DeformedPrimitive> out;
  const auto& primitives = skinnedPrimitives(document);
  for (std::size_t i = 0; i < primitives.size(); ++i) {
    DeformedPrimitive d;
    d.primitive = i;
    d.positions = skin(primitives[i].geometry, poseAt(document, i, animation, time));
    d.normals = primitives[i].geometry.normals;
    out.push_back(std::move(d));
  }
  return out;
}

TEST(Writing, ObjKeepsTheVertexOrderOfEachPrimitive) {
  Gltf g = skinnedTriangle();
  Json second = g.json["meshes"][0]["primitives"][0];
  second["indices"] = g.add(std::vector<std::uint16_t>{2, 0, 1}, kUShort, "SCALAR");
  g.json["meshes"][0]["primitives"].push_back(second);
  auto loaded = load(g);
  ASSERT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
  std::vector<DeformedPrimitive> deformed(2);
  deformed[0].primitive = 0;
  deformed[0].positions = {0, 0, 0, 1, 0, 0, 0, 1, 0.5f};
  deformed[1].primitive = 1;
  deformed[1].positions = {9, 8, 7, 6, 5, 4, 3, 2, 1e-7f};
  deformed[1].normals = {0, 0, 1, 0, 0, 1, 0, 0, 1};
  const std::string obj = formatObj(*loaded.document, deformed);
  EXPECT_EQ(
      obj,
      "# bulgekit: test.gltf\n"
      "o tri[0]\nv 0 0 0\nv 1 0 0\nv 0 1 0.5\nf 1 2 3\n"
      "o tri[1]\nv 9 8 7\nv 6 5 4\nv 3 2 1e-07\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\nf 6//6 4//4 5//5\n");
  const fs::path dir = scratch("obj");
  ASSERT_TRUE(writeObj(*loaded.document, deformed, dir / "out.obj").ok());
  EXPECT_EQ(bulgekit::testing::readText(dir / "out.obj"), obj);
  deformed[1].positions.pop_back();
  const auto error = writeObj(*loaded.document, deformed, dir / "bad.obj");
  ASSERT_FALSE(error.ok());
  EXPECT_NE(error.message().find("tri[1]: 8 position values for 3 vertices"), std::string::npos)
      << error.message();
}

TEST(Writing, DemoArmObjMatchesThePositionAccessorOrder) {
  const SceneDocument arm = makeDemoArmScene();
  const auto deformed = skinnedAt(arm, 0, 1.0);
  std::istringstream obj(formatObj(arm, deformed));
  std::string line;
  std::size_t v = 0;
  while (std::getline(obj, line)) {
    if (line.rfind("v ", 0) != 0) continue;
    std::istringstream in(line.substr(2));
    float x, y, z;
    in >> x >> y >> z;
    ASSERT_EQ(x, deformed[0].positions[v * 3]);
    ASSERT_EQ(y, deformed[0].positions[v * 3 + 1]);
    ASSERT_EQ(z, deformed[0].positions[v * 3 + 2]);
    ++v;
  }
  EXPECT_EQ(v, skinnedPrimitives(arm)[0].geometry.vertexCount());
}

TEST(Writing, DeformedSceneIsAStaticSnapshot) {
  const fs::path dir = scratch("deformed");
  SceneDocument arm = makeDemoArmScene();
  const auto deformed = skinnedAt(arm, 0, 1.0);
  const auto elbow_at_1 = nodeLocalTransforms(arm, 0, 1.0)[2];
  ASSERT_TRUE(replaceWithDeformedMeshes(arm, deformed, 0, 1.0).ok());
  EXPECT_TRUE(skinnedPrimitives(arm).empty());
  EXPECT_TRUE(animations(arm).empty());
  expectMatrixNear(nodeLocalTransforms(arm, -1, 0)[2], elbow_at_1, 1e-7);
  ASSERT_TRUE(saveScene(arm, dir / "deformed.glb").ok());
  EXPECT_VALID_GLTF(dir / "deformed.glb");
  const Json json = readJson(dir / "deformed.glb");
  EXPECT_FALSE(json.contains("animations"));
  EXPECT_FALSE(json["nodes"][0].contains("skin"));
  const int mesh = json["nodes"][0]["mesh"];
  const auto& attributes = json["meshes"][mesh]["primitives"][0]["attributes"];
  EXPECT_FALSE(attributes.contains("JOINTS_0"));
  EXPECT_FALSE(attributes.contains("WEIGHTS_0"));
  // The POSITION accessor holds the deformed positions, in order.
  const auto reread = loadScene(dir / "deformed.glb");
  ASSERT_TRUE(reread.document) << allMessages(reread.diagnostics);
  const int position = attributes["POSITION"];
  const auto& accessor = json["accessors"][position];
  const auto& view = json["bufferViews"][accessor["bufferView"].get<int>()];
  const auto bin = glbBin(dir / "deformed.glb");
  std::vector<float> stored(deformed[0].positions.size());
  std::memcpy(stored.data(),
              bin.data() + view.value("byteOffset", 0) + accessor.value("byteOffset", 0),
              stored.size() * 4);
  EXPECT_EQ(stored, deformed[0].positions);
}

TEST(Writing, MorphTargetsAndWeightsPassTheValidator) {
  const fs::path dir = scratch("morph");
  SceneDocument arm = makeDemoArmScene();
  const auto& geometry = skinnedPrimitives(arm)[0].geometry;
  MorphTarget biceps{"biceps", {}, {}};
  MorphTarget other{"other", {}, {}};
  for (std::size_t v = 0; v < geometry.vertexCount(); ++v) {
    const float z = geometry.positions[v * 3 + 2];
    biceps.position_deltas.insert(biceps.position_deltas.end(), {0, 0, z > 0 ? 0.01f * z : 0.0f});
    biceps.normal_deltas.insert(biceps.normal_deltas.end(), {0, 0, 0});
    other.position_deltas.insert(other.position_deltas.end(), {0.001f, 0, 0});
  }
  const std::vector<MorphTarget> targets = {biceps, other};
  const auto added = addMorphTargets(arm, 0, targets);
  ASSERT_TRUE(added.ok()) << added.diagnostics.front().message;
  EXPECT_EQ(added.first_target, 0);
  EXPECT_EQ(added.target_count, 2);
  EXPECT_EQ(morphTargetCount(arm, 0), 2);
  const auto infos = animations(arm);
  std::vector<float> weights;
  for (double t : infos[0].times) weights.insert(weights.end(), {static_cast<float>(t / 2), 0.25f});
  const auto channel = addMorphWeightAnimation(arm, 0, infos[0].times, weights, 0);
  ASSERT_TRUE(channel.ok()) << channel.diagnostics.front().message;
  EXPECT_EQ(channel.animation, 0);
  EXPECT_EQ(addMorphWeightAnimation(arm, 0, infos[0].times, weights, 0).diagnostics.at(0).message,
            "demo_arm: animation 0 already animates the morph weights of node 'arm'");
  const auto weights_at = morphWeightsAt(arm, 0, 0, 1.0);
  ASSERT_EQ(weights_at.size(), 2u);
  EXPECT_NEAR(weights_at[0], 0.5, 1e-6);
  EXPECT_NEAR(weights_at[1], 0.25, 1e-6);
  EXPECT_EQ(morphWeightsAt(arm, 0, -1, 1.0), (std::vector<double>{0, 0}));

  for (const char* file : {"baked.glb", "baked.gltf"}) {
    SCOPED_TRACE(file);
    ASSERT_TRUE(saveScene(arm, dir / file).ok());
    EXPECT_VALID_GLTF(dir / file);
    const Json json = readJson(dir / file);
    EXPECT_EQ(json["meshes"][0]["extras"]["targetNames"], (Json{"biceps", "other"}));
    EXPECT_EQ(json["meshes"][0]["weights"], (Json{0.0, 0.0}));
    const auto& channels = json["animations"][0]["channels"];
    ASSERT_EQ(channels.size(), 2u);
    EXPECT_EQ(channels[1]["target"]["path"], "weights");
    const auto reread = loadScene(dir / file);
    ASSERT_TRUE(reread.document) << allMessages(reread.diagnostics);
    const auto read = readMorphTargets(*reread.document, 0);
    ASSERT_EQ(read.size(), 2u);
    EXPECT_EQ(read[0].name, "biceps");
    EXPECT_EQ(read[0].position_deltas, biceps.position_deltas);
    EXPECT_EQ(read[0].normal_deltas, biceps.normal_deltas);
    EXPECT_EQ(read[1].position_deltas, other.position_deltas);
    EXPECT_TRUE(read[1].normal_deltas.empty());
    for (double t : {0.0, 0.55, 1.0, 1.9}) {
      const auto a = morphWeightsAt(arm, 0, 0, t);
      const auto b = morphWeightsAt(*reread.document, 0, 0, t);
      ASSERT_EQ(a.size(), b.size());
      for (std::size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], b[i], 1e-6);
    }
  }
  // A new animation of its own.
  const auto separate = addMorphWeightAnimation(arm, 0, std::vector<double>{0, 1},
                                                std::vector<float>{0, 0, 1, 1}, -1, "bulges");
  ASSERT_TRUE(separate.ok());
  EXPECT_EQ(separate.animation, 1);
  EXPECT_EQ(animations(arm)[1].name, "bulges");
}

TEST(Writing, MorphTargetsOnAMultiPrimitiveMeshWithExistingTargets) {
  const fs::path dir = scratch("morph_multi");
  Gltf g = skinnedTriangle();
  // An existing target on primitive 0, animated; a second primitive without targets... which
  // glTF forbids, so both have one target to begin with.
  auto& primitives = g.json["meshes"][0]["primitives"];
  const int existing = g.add(std::vector<float>{0, 0, 1, 0, 0, 1, 0, 0, 1}, kFloat, "VEC3");
  primitives[0]["targets"] = {{{"POSITION", existing}}};
  Json second = primitives[0];
  primitives.push_back(second);
  g.json["meshes"][0]["weights"] = {0.5};
  g.json["meshes"][0]["extras"] = {{"targetNames", {"smile"}}, {"keep", 1}};
  g.json["nodes"][0]["weights"] = {0.25};
  const int input = g.add(std::vector<float>{0, 1}, kFloat, "SCALAR");
  const int output = g.add(std::vector<float>{0, 1}, kFloat, "SCALAR");
  g.json["animations"] = Json::array(
      {{{"samplers", {{{"input", input}, {"output", output}}}},
        {"channels", {{{"sampler", 0}, {"target", {{"node", 0}, {"path", "weights"}}}}}}}});
  auto loaded = load(g);
  ASSERT_TRUE(loaded.document) << allMessages(loaded.diagnostics);
  EXPECT_EQ(morphWeightsAt(*loaded.document, 0, 0, 0.5), (std::vector<double>{0.5}));
  EXPECT_EQ(morphWeightsAt(*loaded.document, 0, -1, 0.5), (std::vector<double>{0.25}));
  const std::vector<MorphTarget> targets = {
      {"bulge", std::vector<float>(9, 0.5f), std::vector<float>(9, 0.0f)}};
  const auto added = addMorphTargets(*loaded.document, 0, targets);
  ASSERT_TRUE(added.ok()) << added.diagnostics.front().message;
  EXPECT_EQ(added.first_target, 1);
  EXPECT_EQ(added.target_count, 2);
  EXPECT_EQ(morphWeightsAt(*loaded.document, 0, 0, 0.5), (std::vector<double>{0.5, 0}));
  ASSERT_TRUE(saveScene(*loaded.document, dir / "multi.glb").ok());
  EXPECT_VALID_GLTF(dir / "multi.glb");
  const Json json = readJson(dir / "multi.glb");
  EXPECT_EQ(json["meshes"][0]["extras"], (Json{{"targetNames", {"smile", "bulge"}}, {"keep", 1}}));
  EXPECT_EQ(json["meshes"][0]["weights"], (Json{0.5, 0.0}));
  EXPECT_EQ(json["nodes"][0]["weights"], (Json{0.25, 0.0}));
  EXPECT_EQ(json["meshes"][0]["primitives"][1]["targets"].size(), 2u);
  const auto reread = loadScene(dir / "multi.glb");
  ASSERT_TRUE(reread.document) << allMessages(reread.diagnostics);
  EXPECT_EQ(readMorphTargets(*reread.document, 1)[1].position_deltas, std::vector<float>(9, 0.0f));
  EXPECT_EQ(readMorphTargets(*reread.document, 0)[1].position_deltas, std::vector<float>(9, 0.5f));
  EXPECT_TRUE(readMorphTargets(*reread.document, 0)[1]
                  .normal_deltas.empty());  // the triangle has no NORMAL
  EXPECT_EQ(morphWeightsAt(*reread.document, 0, 0, 1.0), (std::vector<double>{1, 0}));

  const std::vector<MorphTarget> wrong = {{"short", std::vector<float>(3, 0.0f), {}}};
  EXPECT_FALSE(addMorphTargets(*loaded.document, 0, wrong).ok());
  EXPECT_FALSE(addMorphTargets(*loaded.document, 9, targets).ok());
  EXPECT_FALSE(addMorphWeightAnimation(*loaded.document, 0, std::vector<double>{1, 1},
                                       std::vector<float>(4, 0.0f))
                   .ok());
  EXPECT_FALSE(addMorphWeightAnimation(*loaded.document, 0, std::vector<double>{0, 1},
                                       std::vector<float>(3, 0.0f))
                   .ok());
  EXPECT_FALSE(addMorphWeightAnimation(*loaded.document, 1, std::vector<double>{0},
                                       std::vector<float>(1, 0.0f))
                   .ok());
}

}  // namespace
}  // namespace bulgekit
