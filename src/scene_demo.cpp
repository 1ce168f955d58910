// The scene layer: the built-in demo arm (bulgekit/scene.h, docs/scenes.md).
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <utility>
#include <vector>

#include "bulgekit/scene.h"
#include "scene_impl.h"

namespace bulgekit {

namespace {

constexpr int kAround = 48;
constexpr int kAlong = 96;
constexpr double kElbowX = 0.30;
constexpr double kWristX = 0.56;
constexpr double kHandX = 0.64;  // the tube's far end, where the "hand" end joint sits

double smoothstep(double t) {
  t = std::clamp(t, 0.0, 1.0);
  return t * t * (3 - 2 * t);
}

// Radius along the arm: shoulder 5.5 cm, elbow 4.2 cm, wrist 3.0 cm, the hand
// a little wider; cosine blends keep the surface (and its normals) smooth.
double radius(double x) {
  static constexpr std::array<std::array<double, 2>, 5> kProfile = {
      {{0.0, 0.055}, {kElbowX, 0.042}, {kWristX, 0.030}, {0.60, 0.033}, {kHandX, 0.028}}};
  for (std::size_t i = 0; i + 1 < kProfile.size(); ++i) {
    const auto [x0, r0] = kProfile[i];
    const auto [x1, r1] = kProfile[i + 1];
    if (x <= x1 || i + 2 == kProfile.size()) {
      const double t = std::clamp((x - x0) / (x1 - x0), 0.0, 1.0);
      return r0 + (r1 - r0) * (1 - std::cos(std::numbers::pi * t)) / 2;
    }
  }
  return kProfile.back()[1];
}

double radiusSlope(double x) {
  const double h = 1e-5;
  return (radius(std::min(x + h, kHandX)) - radius(std::max(x - h, 0.0))) /
         (std::min(x + h, kHandX) - std::max(x - h, 0.0));
}

tinygltf::Node joint(const char* name, double x, std::vector<int> children) {
  tinygltf::Node node;
  node.name = name;
  if (x != 0) node.translation = {x, 0, 0};
  node.children = std::move(children);
  return node;
}

}  // namespace

SceneDocument makeDemoArmScene() {
  SceneDocument document;
  auto& impl = SceneAccess::get(document);
  impl.name = std::string(kDemoArmName);
  auto& model = impl.model;
  model.asset.version = "2.0";
  model.asset.generator = "bulgekit demo arm";

  // Geometry: rings of kAround vertices from x = 0 to kHandX, then two caps
  // with their own (axial) normals so that the tube stays smoothly shaded.
  std::vector<float> positions;
  std::vector<float> normals;
  std::vector<float> xs;  // along-the-arm position of each vertex, for the weights
  const auto vertex = [&](double x, double y, double z, double nx, double ny, double nz) {
    positions.insert(positions.end(),
                     {static_cast<float>(x), static_cast<float>(y), static_cast<float>(z)});
    const double length = std::sqrt(nx * nx + ny * ny + nz * nz);
    normals.insert(normals.end(), {static_cast<float>(nx / length), static_cast<float>(ny / length),
                                   static_cast<float>(nz / length)});
    xs.push_back(static_cast<float>(x));
  };
  // Angle phi around the bone from +Z (the front, theta = 0) towards +Y.
  const auto around = [](int j) {
    const double phi = 2 * std::numbers::pi * j / kAround;
    return std::array<double, 2>{std::sin(phi), std::cos(phi)};  // y, z
  };
  for (int i = 0; i <= kAlong; ++i) {
    const double x = kHandX * i / kAlong;
    const double r = radius(x);
    const double slope = radiusSlope(x);
    for (int j = 0; j < kAround; ++j) {
      const auto [uy, uz] = around(j);
      vertex(x, r * uy, r * uz, -slope, uy, uz);
    }
  }
  std::vector<std::uint16_t> indices;
  const auto ring = [](int i, int j) {
    return static_cast<std::uint16_t>(i * kAround + (j % kAround));
  };
  for (int i = 0; i < kAlong; ++i) {
    for (int j = 0; j < kAround; ++j) {
      indices.insert(indices.end(), {ring(i, j), ring(i + 1, j), ring(i, j + 1)});
      indices.insert(indices.end(), {ring(i + 1, j), ring(i + 1, j + 1), ring(i, j + 1)});
    }
  }
  for (int end = 0; end < 2; ++end) {
    const double x = end == 0 ? 0.0 : kHandX;
    const double nx = end == 0 ? -1.0 : 1.0;
    const auto first = static_cast<std::uint16_t>(positions.size() / 3);
    vertex(x, 0, 0, nx, 0, 0);
    for (int j = 0; j < kAround; ++j) {
      const auto [uy, uz] = around(j);
      vertex(x, radius(x) * uy, radius(x) * uz, nx, 0, 0);
    }
    for (int j = 0; j < kAround; ++j) {
      const auto a = static_cast<std::uint16_t>(first + 1 + j);
      const auto b = static_cast<std::uint16_t>(first + 1 + (j + 1) % kAround);
      // Counter-clockwise seen from outside: -X at the shoulder, +X at the hand.
      if (end == 0) {
        indices.insert(indices.end(), {first, a, b});
      } else {
        indices.insert(indices.end(), {first, b, a});
      }
    }
  }

  // Skin weights: the shoulder joint holds the upper arm, blending into the
  // elbow over 10 cm around it, and the elbow into the wrist over 6 cm.
  const std::size_t vertices = xs.size();
  std::vector<std::uint8_t> joints(vertices * 4);
  std::vector<float> weights(vertices * 4, 0.0f);
  for (std::size_t v = 0; v < vertices; ++v) {
    const double x = xs[v];
    const double to_elbow = smoothstep((x - (kElbowX - 0.05)) / 0.10);
    const double to_wrist = smoothstep((x - (kWristX - 0.03)) / 0.06);
    const double w[3] = {1 - to_elbow, to_elbow - to_wrist, to_wrist};
    const float w0 = static_cast<float>(w[0]);
    const float w1 = static_cast<float>(w[1]);
    const float blended[3] = {w0, w1, std::max(0.0f, 1.0f - w0 - w1)};  // sums to 1 in float
    // Only the joints a vertex weighs on are listed, the unused slots hold
    // joint 0 with weight 0: the glTF validator warns of a joint listed with a
    // zero weight (ACCESSOR_JOINTS_USED_ZERO_WEIGHT).
    std::size_t slot = 0;
    for (std::uint8_t j = 0; j < 3; ++j) {
      if (blended[j] == 0.0f) continue;
      joints[v * 4 + slot] = j;
      weights[v * 4 + slot] = blended[j];
      ++slot;
    }
  }

  tinygltf::Primitive primitive;
  primitive.mode = TINYGLTF_MODE_TRIANGLES;
  primitive.attributes["POSITION"] =
      addFloatAccessor(impl, positions, TINYGLTF_TYPE_VEC3, true, TINYGLTF_TARGET_ARRAY_BUFFER);
  primitive.attributes["NORMAL"] =
      addFloatAccessor(impl, normals, TINYGLTF_TYPE_VEC3, false, TINYGLTF_TARGET_ARRAY_BUFFER);
  primitive.attributes["JOINTS_0"] =
      addAccessor(impl, joints.data(), joints.size(), TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                  TINYGLTF_TYPE_VEC4, vertices, TINYGLTF_TARGET_ARRAY_BUFFER);
  primitive.attributes["WEIGHTS_0"] =
      addFloatAccessor(impl, weights, TINYGLTF_TYPE_VEC4, false, TINYGLTF_TARGET_ARRAY_BUFFER);
  primitive.indices =
      addAccessor(impl, indices.data(), indices.size() * 2, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                  TINYGLTF_TYPE_SCALAR, indices.size(), TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER);
  primitive.material = 0;
  tinygltf::Mesh mesh;
  mesh.name = "arm";
  mesh.primitives.push_back(std::move(primitive));
  model.meshes.push_back(std::move(mesh));

  tinygltf::Material material;
  material.name = "skin";
  material.pbrMetallicRoughness.baseColorFactor = {0.80, 0.62, 0.52, 1.0};
  material.pbrMetallicRoughness.metallicFactor = 0.0;
  material.pbrMetallicRoughness.roughnessFactor = 0.65;
  model.materials.push_back(std::move(material));

  // Nodes: the mesh node and the joint chain are both roots (glTF ignores a
  // skinned mesh node's transform). Joints are unrotated, so each one's local
  // +Z is the world +Z: the front of the arm.
  tinygltf::Node arm;
  arm.name = "arm";
  arm.mesh = 0;
  arm.skin = 0;
  model.nodes.push_back(std::move(arm));
  model.nodes.push_back(joint("shoulder", 0.0, {2}));
  model.nodes.push_back(joint("elbow", kElbowX, {3}));
  model.nodes.push_back(joint("wrist", kWristX - kElbowX, {4}));
  model.nodes.push_back(joint("hand", kHandX - kWristX, {}));

  const double joint_x[4] = {0.0, kElbowX, kWristX, kHandX};
  std::vector<float> inverse_binds;
  for (double x : joint_x) {
    Mat4 m = kIdentity;
    m[12] = -x;  // inverse of the bind pose, a pure translation along +X
    inverse_binds.insert(inverse_binds.end(), m.begin(), m.end());
  }
  tinygltf::Skin skin;
  skin.name = "arm_skin";
  skin.joints = {1, 2, 3, 4};
  skin.skeleton = 1;
  skin.inverseBindMatrices = addFloatAccessor(impl, inverse_binds, TINYGLTF_TYPE_MAT4, false, 0);
  model.skins.push_back(std::move(skin));

  // "elbow_bend": 0 -> 120 -> 0 degrees over 2 s, eased (60 (1 - cos(pi t))),
  // about the elbow's local -Y, which swings the forearm (+X) towards +Z.
  std::vector<float> times;
  std::vector<float> rotations;
  for (int k = 0; k <= 20; ++k) {
    const double t = k * 0.1;
    const double degrees = 60.0 * (1 - std::cos(std::numbers::pi * t));
    const double half = degrees * std::numbers::pi / 360.0;
    times.push_back(static_cast<float>(t));
    rotations.insert(rotations.end(), {0.0f, static_cast<float>(-std::sin(half)), 0.0f,
                                       static_cast<float>(std::cos(half))});
  }
  const int input = addFloatAccessor(impl, times, TINYGLTF_TYPE_SCALAR, true, 0);
  const int output = addFloatAccessor(impl, rotations, TINYGLTF_TYPE_VEC4, false, 0);
  tinygltf::Animation animation;
  animation.name = "elbow_bend";
  addLinearChannel(animation, input, output, 2, "rotation");
  model.animations.push_back(std::move(animation));

  tinygltf::Scene scene;
  scene.name = "demo";
  scene.nodes = {0, 1};
  model.scenes.push_back(std::move(scene));
  model.defaultScene = 0;
  model.buffers[static_cast<std::size_t>(impl.own_buffer)].name = "demo_arm";

  std::vector<Diagnostic> ignored;  // built to be valid; the scene tests check it
  readScene(impl, ignored);
  return document;
}

int addDemoArmWave(SceneDocument& document) {
  auto& impl = SceneAccess::get(document);
  auto& model = impl.model;
  const auto find = [&](const char* name) {
    for (std::size_t n = 0; n < model.nodes.size(); ++n)
      if (model.nodes[n].name == name) return static_cast<int>(n);
    return -1;
  };
  const int shoulder = find("shoulder");
  const int elbow = find("elbow");
  if (shoulder < 0 || elbow < 0) return -1;
  // The elbow: about -Y (the bend) after about +X (a twist about the forearm,
  // which swings no bone: the bulge must ignore it). The shoulder: about +Z.
  std::vector<float> times;
  std::vector<float> elbow_rotations;
  std::vector<float> shoulder_rotations;
  for (int k = 0; k <= 40; ++k) {
    const double t = k * 0.05;
    const double bend = 35.0 * (1 - std::cos(2 * std::numbers::pi * t)) * std::numbers::pi / 360.0;
    const double twist = 30.0 * std::sin(2 * std::numbers::pi * t) * std::numbers::pi / 360.0;
    const double lift = 12.5 * (1 - std::cos(std::numbers::pi * t)) * std::numbers::pi / 360.0;
    times.push_back(static_cast<float>(t));
    // (0, -sin b, 0, cos b) * (sin w, 0, 0, cos w), as x y z w.
    const double sb = std::sin(bend), cb = std::cos(bend), sw = std::sin(twist),
                 cw = std::cos(twist);
    elbow_rotations.insert(elbow_rotations.end(),
                           {static_cast<float>(cb * sw), static_cast<float>(-sb * cw),
                            static_cast<float>(sb * sw), static_cast<float>(cb * cw)});
    shoulder_rotations.insert(
        shoulder_rotations.end(),
        {0.0f, 0.0f, static_cast<float>(std::sin(lift)), static_cast<float>(std::cos(lift))});
  }
  tinygltf::Animation animation;
  animation.name = "elbow_wave";
  const int input = addFloatAccessor(impl, times, TINYGLTF_TYPE_SCALAR, true, 0);
  for (const auto& [node, values] :
       {std::pair{elbow, &elbow_rotations}, std::pair{shoulder, &shoulder_rotations}}) {
    addLinearChannel(animation, input,
                     addFloatAccessor(impl, *values, TINYGLTF_TYPE_VEC4, false, 0), node,
                     "rotation");
  }
  model.animations.push_back(std::move(animation));
  const int index = static_cast<int>(model.animations.size() - 1);
  markDirty(impl, "animations", index);
  std::vector<Diagnostic> ignored;  // built to be valid; the demo's bake is validated
  decodeAnimations(impl, ignored);
  return index;
}

}  // namespace bulgekit
