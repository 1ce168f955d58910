// The glue between scenes and the deformer: deform, bake, and the agreement of
// the two, on the built-in arm and on a real character.
#include "bulgekit/character.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>

#include "bulgekit/format.h"
#include "bulgekit/scene.h"
#include "test_support.h"

namespace bulgekit {
namespace {

using bulgekit::testing::defaultCatalogue;
using bulgekit::testing::makeScratchDir;
using bulgekit::testing::runCommand;

SceneDocument bulgedArm(std::int32_t code = 2) {
  SceneDocument scene = makeDemoArmScene();
  BulgeAttributes attributes;
  attributes.code = code;
  attributes.angle = 90;
  EXPECT_TRUE(assignBulge(scene, "shoulder", attributes).ok());
  return scene;
}

// SCENE bound for deforming, and a copy of it baked, both with `catalogue`.
struct BindAndBake {
  CharacterBind bind;
  SceneDocument baked;
  BakeResult bake;
};
BindAndBake bindAndBake(const SceneDocument& scene, const Catalogue& catalogue) {
  BindAndBake out{bindCharacter(scene, catalogue), scene, {}};
  out.bake = bakeCharacter(out.baked, catalogue);
  return out;
}

// Linear blend skinning written out plainly, in double precision, from the
// glTF side of things: what a viewer does with a baked file.
std::vector<double> viewerPositions(const SceneDocument& baked, std::size_t primitive,
                                    int animation, double time) {
  const SkinnedPrimitive& source = skinnedPrimitives(baked)[primitive];
  const std::vector<MorphTarget> targets = readMorphTargets(baked, primitive);
  const std::vector<double> weights = morphWeightsAt(baked, source.node, animation, time);
  const Pose pose = poseAt(baked, primitive, animation, time);
  const SkinnedMesh& mesh = source.geometry;
  std::vector<double> out(mesh.positions.size());
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    double p[3] = {mesh.positions[3 * v], mesh.positions[3 * v + 1], mesh.positions[3 * v + 2]};
    for (std::size_t t = 0; t < targets.size() && t < weights.size(); ++t) {
      for (int c = 0; c < 3; ++c) p[c] += weights[t] * targets[t].position_deltas[3 * v + c];
    }
    for (int i = 0; i < mesh.influences; ++i) {
      const double w = mesh.weights[v * mesh.influences + i];
      const Mat4& m = pose.skinning[mesh.joints[v * mesh.influences + i]];
      for (int r = 0; r < 3; ++r) {
        out[3 * v + r] += w * (m[r] * p[0] + m[4 + r] * p[1] + m[8 + r] * p[2] + m[12 + r]);
      }
    }
  }
  return out;
}

TEST(Character, SceneWithoutSkinnedMeshIsAnError) {
  SceneDocument empty;
  CharacterBind bind = bindCharacter(empty, defaultCatalogue());
  ASSERT_FALSE(bind.ok());
  EXPECT_NE(bind.diagnostics.front().message.find("no skinned triangle mesh"), std::string::npos);
}

TEST(Character, MissingCodeNamesJointAndCode) {
  SceneDocument scene = bulgedArm(4242);
  CharacterBind bind = bindCharacter(scene, defaultCatalogue());
  ASSERT_FALSE(bind.ok());
  const std::string& message = bind.diagnostics.front().message;
  EXPECT_NE(message.find("shoulder"), std::string::npos) << message;
  EXPECT_NE(message.find("4242"), std::string::npos) << message;
}

TEST(Character, BindPoseDeformsToNothing) {
  SceneDocument scene = bulgedArm();
  CharacterBind bind = bindCharacter(scene, defaultCatalogue());
  ASSERT_TRUE(bind.ok());
  ThreadPool pool(1);
  CharacterPose rest = deformCharacter(bind.character, -1, 0, pool);
  const auto& source = skinnedPrimitives(scene)[0].geometry.positions;
  ASSERT_EQ(rest.primitives.size(), 1u);
  for (std::size_t i = 0; i < source.size(); ++i) {
    ASSERT_NEAR(rest.primitives[0].positions[i], source[i], 1e-5) << i;
  }
  EXPECT_EQ(rest.max_amount, 0);
}

// A binding for frames leaves out the dense deltas only a bake writes, and
// deforms to the same bits.
TEST(Character, FramesBindDeformsAsTheBakeBindWithoutDenseDeltas) {
  SceneDocument scene = bulgedArm();
  const Catalogue catalogue = defaultCatalogue();
  ThreadPool pool(2);
  CharacterBind for_bake = bindCharacter(scene, catalogue, &pool, BindPurpose::kBake);
  CharacterBind for_frames = bindCharacter(scene, catalogue, &pool, BindPurpose::kFrames);
  ASSERT_TRUE(for_bake.ok());
  ASSERT_TRUE(for_frames.ok());
  ASSERT_EQ(for_frames.character.bulgeCount(), 1u);
  const BulgeField& dense = for_bake.character.primitives[0].bound.fields[0];
  const BulgeField& sparse = for_frames.character.primitives[0].bound.fields[0];
  EXPECT_FALSE(dense.position_deltas.empty());
  EXPECT_TRUE(sparse.position_deltas.empty());
  EXPECT_TRUE(sparse.normal_deltas.empty());
  EXPECT_EQ(sparse.max_delta, dense.max_delta);
  EXPECT_GT(sparse.max_delta, 0.0f);
  const CharacterPose a = deformCharacter(for_bake.character, 0, 1.0, pool);
  const CharacterPose b = deformCharacter(for_frames.character, 0, 1.0, pool);
  ASSERT_EQ(a.primitives.size(), 1u);
  ASSERT_EQ(b.primitives.size(), 1u);
  EXPECT_GT(a.max_amount, 0.5);
  EXPECT_EQ(a.primitives[0].positions, b.primitives[0].positions);
  EXPECT_EQ(a.primitives[0].normals, b.primitives[0].normals);
}

TEST(Character, BakeAgreesWithDeformAtEveryKeyframe) {
  SceneDocument scene = bulgedArm();
  const Catalogue catalogue = defaultCatalogue();
  auto [bind, baked, bake] = bindAndBake(scene, catalogue);
  ASSERT_TRUE(bind.ok());
  ASSERT_TRUE(bake.ok());
  ASSERT_EQ(bake.targets.size(), 1u);
  EXPECT_EQ(bake.targets[0].joint, "shoulder");
  EXPECT_EQ(bake.animations, 1u);
  EXPECT_GT(bake.max_displacement, 0.0);

  ThreadPool pool(2);
  const AnimationInfo info = animations(scene)[0];
  ASSERT_GE(info.times.size(), 2u);
  double largest_difference_from_skinning = 0;
  for (double t : info.times) {
    CharacterPose ours = deformCharacter(bind.character, 0, t, pool);
    const std::vector<double> viewer = viewerPositions(baked, 0, 0, t);
    const CharacterPose unbulged = deformCharacterWithAmount(bind.character, 0, t, 0.0f, pool);
    const std::vector<double> skinning_only(unbulged.primitives[0].positions.begin(),
                                            unbulged.primitives[0].positions.end());
    for (std::size_t i = 0; i < viewer.size(); ++i) {
      ASSERT_NEAR(ours.primitives[0].positions[i], viewer[i], 1e-5) << "t=" << t << " i=" << i;
      largest_difference_from_skinning =
          std::max(largest_difference_from_skinning, std::fabs(viewer[i] - skinning_only[i]));
    }
  }
  // The bake must actually bulge, not just agree on zero.
  EXPECT_GT(largest_difference_from_skinning, 1e-3);
}

TEST(Character, BakeAtFpsSamplesUniformly) {
  SceneDocument scene = bulgedArm();
  BakeOptions options;
  options.fps = 10;
  double last_progress = 0;
  options.progress = [&](double f) { last_progress = f; };
  BakeResult bake = bakeCharacter(scene, defaultCatalogue(), options);
  ASSERT_TRUE(bake.ok());
  const double duration = animations(scene)[0].duration;
  EXPECT_EQ(bake.samples, static_cast<std::size_t>(std::ceil(duration * 10 - 1e-9)) + 1);
  EXPECT_DOUBLE_EQ(last_progress, 1.0);
}

// The largest |baked weight - A| / |factor| over `samples` instants spread
// over every animation (not only keys), every bulge of every bound primitive:
// the weight as glTF interpolates it, A as the deformer computes it.
double largestWeightError(const SceneDocument& source, const SceneDocument& baked,
                          const Character& character, int samples) {
  double worst = 0;
  const auto infos = animations(source);
  for (std::size_t a = 0; a < infos.size(); ++a) {
    for (int i = 0; i <= samples; ++i) {
      // A 32-bit float instant, as key times are: inside the one-float gap
      // around a STEP sampler's jump no pair of keys can follow it.
      const double t = static_cast<float>(infos[a].duration * i / samples);
      for (const BoundPrimitive& p : character.primitives) {
        const SkinnedPrimitive& primitive = skinnedPrimitives(baked)[p.primitive];
        const std::vector<MorphTarget> targets = readMorphTargets(baked, p.primitive);
        const std::vector<double> weights =
            morphWeightsAt(baked, primitive.node, static_cast<int>(a), t);
        const auto amounts =
            computeAmounts(p.bound, poseAt(source, p.primitive, static_cast<int>(a), t));
        const auto& joints = sceneSkins(source)[primitive.skin].skeleton.joints;
        for (std::size_t f = 0; f < p.bound.fields.size(); ++f) {
          const BulgeField& field = p.bound.fields[f];
          if (field.vertex_count == 0) continue;
          const std::string name =
              "bulge_" + joints[field.joint].name + "_" + std::to_string(field.code);
          std::size_t k = 0;
          while (k < targets.size() && targets[k].name != name) ++k;
          EXPECT_LT(k, targets.size()) << name;
          if (k >= targets.size() || k >= weights.size()) continue;
          worst = std::max(worst, std::fabs(weights[k] - amounts[f].amount) / field.factor);
        }
      }
    }
  }
  return worst;
}

// Between keys as well as at them: the weight stays within the tolerance
// (0.1 % of the factor by default) of the amount, where the old bake at
// keyframe times cut the corner at bulge_angle by 3.9 % of the bulge.
TEST(Character, BakedWeightsStayWithinToleranceBetweenKeys) {
  SceneDocument scene = bulgedArm();
  const Catalogue catalogue = defaultCatalogue();
  auto [bind, baked, bake] = bindAndBake(scene, catalogue);
  ASSERT_TRUE(bind.ok());
  ASSERT_TRUE(bake.ok());
  ASSERT_EQ(bake.channels.size(), 1u);
  EXPECT_EQ(bake.channels[0].animation, "elbow_bend");
  EXPECT_EQ(bake.channels[0].node, "arm");
  EXPECT_LE(bake.channels[0].max_error, 0.001);
  // 21 keyframes, and A is piecewise linear in them (slerp about one axis)
  // but for the corners at 90 degrees: fewer keys than keyframes + corners.
  EXPECT_LE(bake.channels[0].keys, 23u);
  const double error = largestWeightError(scene, baked, bind.character, 1000);
  EXPECT_LE(error, 0.001 + 1e-6);

  SceneDocument at_keyframes = scene;
  BakeOptions fps;
  fps.fps = 10;  // the keyframe times: the corner at 90 degrees is cut
  BakeResult fixed = bakeCharacter(at_keyframes, catalogue, fps);
  ASSERT_TRUE(fixed.ok());
  ASSERT_EQ(fixed.channels.size(), 1u);
  EXPECT_GT(fixed.channels[0].max_error, 0.02);  // the bake says what the fixed rate cuts
  EXPECT_GT(largestWeightError(scene, at_keyframes, bind.character, 1000), 0.02);
}

// A STEP sampler jumps at its keys: the bake keeps the instant just before
// each jump, so the linear weights jump too.
TEST(Character, BakeFollowsAStepSampler) {
  SceneDocument linear = bulgedArm();
  const SceneBytes bytes = encodeScene(linear, false);
  ASSERT_TRUE(bytes.ok());
  std::string text(bytes.bytes.begin(), bytes.bytes.end());
  const std::string from = "\"LINEAR\"";  // only an interpolation is spelt so
  const auto at = text.find(from);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, from.size(), "\"STEP\"");
  SceneLoadResult loaded = loadSceneFromMemory(
      std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()), "step.gltf");
  ASSERT_TRUE(loaded.document.has_value());
  SceneDocument scene = std::move(*loaded.document);
  const Catalogue catalogue = defaultCatalogue();
  auto [bind, baked, bake] = bindAndBake(scene, catalogue);
  ASSERT_TRUE(bind.ok());
  ASSERT_TRUE(bake.ok());
  EXPECT_LE(largestWeightError(scene, baked, bind.character, 1000), 0.001 + 1e-6);
}

TEST(Character, TighterToleranceGivesMoreKeysOnARealCurve) {
  SceneDocument scene = bulgedArm();
  const Catalogue catalogue = defaultCatalogue();
  SceneDocument loose = scene, tight = scene;
  BakeOptions a, b;
  a.tolerance = 0.05;
  b.tolerance = 1e-5;
  BakeResult ra = bakeCharacter(loose, catalogue, a);
  BakeResult rb = bakeCharacter(tight, catalogue, b);
  ASSERT_TRUE(ra.ok());
  ASSERT_TRUE(rb.ok());
  EXPECT_LE(ra.channels[0].keys, rb.channels[0].keys);
  EXPECT_LE(rb.channels[0].max_error, 1e-5);
  BakeOptions bad;
  bad.tolerance = 0;
  SceneDocument untouched = scene;
  EXPECT_FALSE(bakeCharacter(untouched, catalogue, bad).ok());
}

// Sparse and quantized targets read back as the fields they were made from.
TEST(Character, SparseAndQuantizedTargetsReadBack) {
  SceneDocument scene = bulgedArm();
  const Catalogue catalogue = defaultCatalogue();
  CharacterBind bind = bindCharacter(scene, catalogue);
  ASSERT_TRUE(bind.ok());
  const BulgeField& field = bind.character.primitives[0].bound.fields[0];
  for (bool quantize : {false, true}) {
    SceneDocument baked = scene;
    BakeOptions options;
    options.quantize = quantize;
    BakeResult bake = bakeCharacter(baked, catalogue, options);
    ASSERT_TRUE(bake.ok());
    ASSERT_EQ(bake.targets.size(), 1u);
    const MorphTargetEncoding& e = bake.targets[0].encoding;
    EXPECT_TRUE(e.sparse_positions);
    EXPECT_TRUE(e.sparse_normals);
    EXPECT_EQ(e.index_component_type, 5123);  // 4754 vertices: 16-bit indices
    EXPECT_EQ(e.quantized, quantize);
    EXPECT_LT(bake.targets[0].moved_vertices, bake.targets[0].vertex_count / 2);
    // Through the bytes a viewer gets.
    const SceneBytes bytes = encodeScene(baked, true);
    ASSERT_TRUE(bytes.ok());
    SceneLoadResult loaded = loadSceneFromMemory(bytes.bytes, "baked.glb");
    ASSERT_TRUE(loaded.document.has_value());
    const std::vector<MorphTarget> targets = readMorphTargets(*loaded.document, 0);
    ASSERT_EQ(targets.size(), 1u);
    double scale = 0;
    for (float v : field.position_deltas) scale = std::max(scale, std::fabs(double(v)));
    for (float v : field.normal_deltas) scale = std::max(scale, std::fabs(double(v)));
    const double step = quantize ? 1.0 / 32767 : 0.0;
    ASSERT_EQ(targets[0].position_deltas.size(), field.position_deltas.size());
    ASSERT_EQ(targets[0].normal_deltas.size(), field.normal_deltas.size());
    for (std::size_t i = 0; i < field.position_deltas.size(); ++i) {
      // Quantized, the stored value is delta / scale; the weight carries the scale.
      const double read =
          quantize ? targets[0].position_deltas[i] * scale : double(targets[0].position_deltas[i]);
      ASSERT_NEAR(read, field.position_deltas[i], scale * step * 0.51 + 1e-12) << i;
      const double read_normal =
          quantize ? targets[0].normal_deltas[i] * scale : double(targets[0].normal_deltas[i]);
      ASSERT_NEAR(read_normal, field.normal_deltas[i], scale * step * 0.51 + 1e-12) << i;
    }
  }
}

bool validatorAccepts(const std::filesystem::path& file, std::string* report);

// A target that moves every vertex stays dense, float or int16 (padded to
// 8-byte elements), and the validator accepts both.
TEST(Character, DenseTargetsFloatAndQuantizedValidate) {
  for (bool quantize : {false, true}) {
    SceneDocument scene = makeDemoArmScene();
    const std::size_t values = skinnedPrimitives(scene)[0].geometry.positions.size();
    MorphTarget target;
    target.name = "everywhere";
    for (std::size_t i = 0; i < values; ++i) {
      target.position_deltas.push_back(0.01f * static_cast<float>(i % 7) - 0.02f + 1e-3f);
      target.normal_deltas.push_back(0.001f * static_cast<float>(i % 5) + 1e-4f);
    }
    MorphTargetOptions options;
    options.quantize = quantize;
    MorphTargetsAdded added = addMorphTargets(scene, 0, std::span(&target, 1), options);
    ASSERT_TRUE(added.ok());
    ASSERT_EQ(added.encodings.size(), 1u);
    EXPECT_FALSE(added.encodings[0].sparse_positions);
    EXPECT_FALSE(added.encodings[0].sparse_normals);
    EXPECT_EQ(added.encodings[0].quantized, quantize);
    const auto dir = makeScratchDir(quantize ? "dense_quantized" : "dense_float");
    const auto file = dir / "dense.glb";
    ASSERT_TRUE(saveScene(scene, file).ok());
    std::string report;
    EXPECT_TRUE(validatorAccepts(file, &report)) << report;
    SceneLoadResult loaded = loadScene(file);
    ASSERT_TRUE(loaded.document.has_value());
    const std::vector<MorphTarget> read = readMorphTargets(*loaded.document, 0);
    ASSERT_EQ(read.size(), 1u);
    ASSERT_EQ(read[0].position_deltas.size(), values);
    const double s = added.weight_scales[0];
    for (std::size_t i = 0; i < values; ++i) {
      ASSERT_NEAR(read[0].position_deltas[i] * s, target.position_deltas[i],
                  quantize ? s / 32767 : 0.0)
          << i;
      ASSERT_NEAR(read[0].normal_deltas[i] * s, target.normal_deltas[i], quantize ? s / 32767 : 0.0)
          << i;
    }
  }
}

TEST(Character, FailedBakeLeavesDocumentUntouched) {
  SceneDocument scene = bulgedArm(999);
  const std::vector<std::uint8_t> before = encodeScene(scene, true).bytes;
  BakeResult bake = bakeCharacter(scene, defaultCatalogue());
  EXPECT_FALSE(bake.ok());
  EXPECT_EQ(encodeScene(scene, true).bytes, before);
}

bool validatorAccepts(const std::filesystem::path& file, std::string* report) {
  const auto result = runCommand("node " + std::string(BULGEKIT_SOURCE_DIR) +
                                 "/tests/tools/validate_gltf.mjs " + file.string());
  *report = result.out + result.err;
  return result.exit_code == 0;
}

TEST(Character, BakedArmPassesTheKhronosValidator) {
  SceneDocument scene = bulgedArm();
  ASSERT_TRUE(bakeCharacter(scene, defaultCatalogue()).ok());
  const auto dir = makeScratchDir("character_validator");
  const auto file = dir / "arm_bulged.glb";
  ASSERT_TRUE(saveScene(scene, file).ok());
  std::string report;
  EXPECT_TRUE(validatorAccepts(file, &report)) << report;
}

// The largest |x - p| and |y| over every keypoint of a definition: the cubic
// never overshoots and the blend around the bone is convex, so no vertex can
// move further than w·L·hypot of these (times the factor).
double reachOf(const Definition& definition) {
  double along = 0, out = 0;
  for (const Section& s : definition.sections) {
    for (const Keypoint& k : s.keypoints) {
      along = std::max(along, std::fabs(k.x - k.p));
      out = std::max(out, std::fabs(k.y));
    }
  }
  return std::hypot(along, out);
}

// Debian's assimp-testmodels character, converted to glTF by assimp-utils as
// a rigger would: its upper arms and thighs get bulges.
TEST(Character, RealCharacterBakesAndValidates) {
  const std::filesystem::path source = "/usr/share/assimp/models/X/BCN_Epileptic.X";
  ASSERT_TRUE(std::filesystem::exists(source))
      << "assimp-testmodels is not installed (scripts/setup.sh installs it)";
  const auto dir = makeScratchDir("character_real");
  const auto converted = dir / "BCN_Epileptic.glb";
  const auto convert =
      runCommand("assimp export " + source.string() + " " + converted.string() + " -fglb2");
  ASSERT_EQ(convert.exit_code, 0) << convert.out << convert.err;

  SceneLoadResult loaded = loadScene(converted);
  ASSERT_TRUE(loaded.document.has_value());
  ASSERT_FALSE(hasErrors(loaded.diagnostics));
  SceneDocument scene = std::move(*loaded.document);
  struct Assignment {
    const char* joint;
    std::int32_t code;
    bool mirror;
  };
  const Assignment assignments[] = {{"B_UpperArm_Left", 2, false},
                                    {"B_UpperArm_Right", 2, true},
                                    {"B_Hip_Left", 7, false},
                                    {"B_Hip_Right", 1, true}};
  for (const Assignment& a : assignments) {
    BulgeAttributes attributes;
    attributes.code = a.code;
    attributes.mirror = a.mirror;
    attributes.factor = 1.5;
    ASSERT_TRUE(assignBulge(scene, a.joint, attributes).ok()) << a.joint;
  }
  const Catalogue catalogue = defaultCatalogue();
  CharacterBind bind = bindCharacter(scene, catalogue);
  ASSERT_TRUE(bind.ok()) << (bind.diagnostics.empty() ? "" : bind.diagnostics[0].message);
  // A joint's field is bound on every primitive of its skin; the one that
  // holds the limb moves, the others (head, say) have no weight on it.
  const auto& skins = sceneSkins(scene);
  std::map<std::string, double> largest_by_joint;
  for (const BoundPrimitive& p : bind.character.primitives) {
    const auto& joints = skins[skinnedPrimitives(scene)[p.primitive].skin].skeleton.joints;
    for (const BulgeField& field : p.bound.fields) {
      const Definition* definition = findDefinition(catalogue, field.code);
      ASSERT_NE(definition, nullptr);
      const double bound = field.factor * field.length * reachOf(*definition);
      double largest = 0;
      for (std::size_t i = 0; i + 2 < field.position_deltas.size(); i += 3) {
        largest =
            std::max(largest, std::hypot(field.position_deltas[i], field.position_deltas[i + 1],
                                         field.position_deltas[i + 2]) *
                                  field.factor);
      }
      const std::string& joint = joints[field.joint].name;
      EXPECT_LE(largest, bound * (1 + 1e-5)) << joint;
      if (definition->code == 1) {  // the Uniform Ring has x == p: only y moves a vertex
        double max_y = 0;
        for (const Keypoint& k : definition->sections[0].keypoints)
          max_y = std::max(max_y, std::fabs(k.y));
        EXPECT_LE(largest, field.factor * field.length * max_y * (1 + 1e-5)) << joint;
      }
      largest_by_joint[joint] = std::max(largest_by_joint[joint], largest);
    }
  }
  ASSERT_EQ(largest_by_joint.size(), 4u);
  for (const auto& [joint, largest] : largest_by_joint) EXPECT_GT(largest, 0.0) << joint;

  SceneDocument unbaked = scene;
  BakeResult bake = bakeCharacter(scene, catalogue);
  ASSERT_TRUE(bake.ok());
  EXPECT_GE(bake.targets.size(), 4u);
  // Its bends curve (several joints, slerp about changing axes): the keys
  // still hold the weights within 0.1 % of the factor between them.
  EXPECT_LE(largestWeightError(unbaked, scene, bind.character, 700), 0.001 + 1e-6);
  const auto baked = dir / "BCN_Epileptic_bulged.glb";
  ASSERT_TRUE(saveScene(scene, baked).ok());
  std::string report;
  EXPECT_TRUE(validatorAccepts(baked, &report)) << report;
}

}  // namespace
}  // namespace bulgekit
