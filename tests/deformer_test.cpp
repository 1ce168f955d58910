// The deformer against docs/deformer.md, on rigs whose answer is known in closed
// form, and its kernels and threads against each other.
#include "bulgekit/deformer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <utility>
#include <vector>

#include "../src/deformer_internal.h"
#include "bulgekit/profile.h"
#include "bulgekit/thread_pool.h"
#include "deformer_fixtures.h"

namespace bulgekit {
namespace {

using namespace fixtures;

constexpr double kTolerance = 1e-5;

// A tilted, off-origin arm of three joints: j0 (bulged) -> j1 (its driver) -> j2.
struct Arm {
  Vec3 origin{0.5, -1.0, 2.0};
  Vec3 axis = normalized(Vec3{1.0, 2.0, 0.5});
  Vec3 local_z = normalized(Vec3{0.3, -0.4, 1.0} - dot(Vec3{0.3, -0.4, 1.0}, axis) * axis);
  double length = 2.0;
  std::vector<JointFrame> frames = straightFrames(3, origin, axis, local_z, length);
  Skeleton skeleton = chain(frames);

  Cylinder cylinder(std::vector<double> rings, int segments = 16, double radius = 0.3) const {
    Cylinder c;
    c.origin = origin;
    c.axis = axis;
    c.reference = local_z;
    c.bone_length = length;
    c.radius = radius;
    c.rings = std::move(rings);
    c.segments = segments;
    return c;
  }

  // j1 (and j2 with it) swung by `degrees` about j1's local X, through j1.
  Pose bent(double degrees) const {
    Pose pose = bindPose(3);
    const Mat4 swing = rotationAbout(frames[1].x, degrees, frames[1].origin);
    pose.skinning[1] = swing;
    pose.skinning[2] = swing;
    return pose;
  }
};

Definition oneSection(std::vector<Keypoint> keypoints, std::int32_t code = 7) {
  return Definition{"test", code, {section(0, std::move(keypoints))}};
}

BulgeAttributes bulge(std::int32_t code, double factor = 1.0, double angle = 90.0,
                      bool mirror = false) {
  BulgeAttributes attributes;
  attributes.code = code;
  attributes.factor = factor;
  attributes.angle = angle;
  attributes.mirror = mirror;
  return attributes;
}

struct Frame {
  std::vector<float> positions;
  std::vector<float> normals;
};

Frame deform(const BoundMesh& bound, const Pose& pose, unsigned threads = 1,
             Kernel kernel = Kernel::kAuto) {
  ThreadPool pool(threads);
  FrameScratch scratch;
  const std::vector<BulgeAmount> bends = computeAmounts(bound, pose);
  std::vector<float> amounts;
  for (const BulgeAmount& b : bends) amounts.push_back(static_cast<float>(b.amount));
  Frame frame;
  frame.positions.resize(3 * bound.vertex_count);
  frame.normals.resize(3 * bound.vertex_count);
  EXPECT_TRUE(
      deformFrameWith(kernel, bound, pose, amounts, frame.positions, frame.normals, pool, scratch));
  return frame;
}

BindResult bindOk(const Skeleton& skeleton, const SkinnedMesh& mesh, const Catalogue& catalogue) {
  BindResult result = bindMesh(skeleton, mesh, catalogue);
  EXPECT_TRUE(result.ok());
  for (const Diagnostic& d : result.diagnostics) ADD_FAILURE() << d.message;
  EXPECT_TRUE(result.bound.valid());
  return result;
}

void expectNear(const Vec3& actual, const Vec3& expected, double tolerance = kTolerance) {
  EXPECT_NEAR(actual[0], expected[0], tolerance);
  EXPECT_NEAR(actual[1], expected[1], tolerance);
  EXPECT_NEAR(actual[2], expected[2], tolerance);
}

// The unit vector from the arm's axis to `v`, and p.
std::pair<Vec3, double> radial(const Arm& arm, const Vec3& v) {
  const Vec3 e = v - arm.origin;
  const double along = dot(e, arm.axis);
  return {normalized(e - along * arm.axis), along / arm.length};
}

// ---------------------------------------------------------------------------

TEST(Deformer, UniformSectionRingsMoveOutwardByYTimesLengthTimesFactor) {
  Arm arm;
  const std::vector<Keypoint> keypoints = {
      {0, 0, 0.05}, {0.25, 0.25, 0.2}, {0.5, 0.5, 0.3}, {0.75, 0.75, 0.1}, {1, 1, 0.02}};
  arm.skeleton.joints[0].bulge = bulge(7, 1.5);
  const SkinnedMesh mesh = cylinderMesh(arm.cylinder({0, 0.25, 0.5, 0.75, 1}));
  const BindResult bound = bindOk(arm.skeleton, mesh, catalogueOf({oneSection(keypoints)}));
  const Pose pose = arm.bent(90);
  const std::vector<BulgeAmount> amounts = computeAmounts(bound.bound, pose);
  ASSERT_EQ(amounts.size(), 1u);
  EXPECT_NEAR(amounts[0].bend, 90, 1e-9);
  EXPECT_NEAR(amounts[0].amount, 1.5, 1e-12);

  const Frame frame = deform(bound.bound, pose);
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    const Vec3 rest = vertex(mesh.positions, v);
    const auto [out, p] = radial(arm, rest);
    const std::size_t ring = v / 16;
    EXPECT_NEAR(p, keypoints[ring].p, 1e-6);
    expectNear(vertex(frame.positions, v), rest + (keypoints[ring].y * arm.length * 1.5) * out);
  }
}

TEST(Deformer, MovesAlongTheBoneWhereXDiffersFromP) {
  Arm arm;
  arm.skeleton.joints[0].bulge = bulge(7, 0.5);
  const SkinnedMesh mesh = cylinderMesh(arm.cylinder({0, 0.5, 1}));
  const BindResult bound = bindOk(
      arm.skeleton, mesh, catalogueOf({oneSection({{0, 0, 0}, {0.5, 0.6, 0.1}, {1, 1, 0}})}));
  const Frame frame = deform(bound.bound, arm.bent(90));
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    const Vec3 rest = vertex(mesh.positions, v);
    const auto [out, p] = radial(arm, rest);
    Vec3 expected = rest;
    if (v / 16 == 1) expected = rest + (0.1 * 2.0 * 0.5) * arm.axis + (0.1 * 2.0 * 0.5) * out;
    expectNear(vertex(frame.positions, v), expected);
  }
}

// Sections at 90 (y = 0.3) and 270 (y = 0): only the side at θ = 90 swells.
Definition sideways() {
  return Definition{
      "side", 9, {section(90, {{0, 0, 0.3}, {1, 1, 0.3}}), section(270, {{0, 0, 0}, {1, 1, 0}})}};
}

TEST(Deformer, ThetaIsMeasuredFromTheJointsLocalZAndMirrorSwapsSides) {
  for (bool mirror : {false, true}) {
    Arm arm;
    // Always full (angle 0), so the bind pose shows the whole bulge.
    arm.skeleton.joints[0].bulge = bulge(9, 1.0, 0.0, mirror);
    const SkinnedMesh mesh = cylinderMesh(arm.cylinder({0.5}, 4));
    const BindResult bound = bindOk(arm.skeleton, mesh, catalogueOf({sideways()}));
    const BulgeField& field = bound.bound.fields[0];
    expectNear(field.reference, arm.local_z, 1e-12);
    expectNear(field.binormal, cross(arm.axis, arm.local_z), 1e-12);
    const Frame frame = deform(bound.bound, bindPose(3));
    // Ring vertices sit at 0, 90, 180, 270 degrees from local +Z about the bone.
    const double expected_y[4] = {0.15, mirror ? 0.0 : 0.3, 0.15, mirror ? 0.3 : 0.0};
    for (std::size_t v = 0; v < 4; ++v) {
      const Vec3 rest = vertex(mesh.positions, v);
      expectNear(vertex(frame.positions, v),
                 rest + (expected_y[v] * 2.0) * radial(arm, rest).first);
    }
  }
}

TEST(Deformer, ThetaIsMeasuredFromLocalXWhereLocalZRunsAlongTheBone) {
  // j0's local Z points along the bone; local X is then the reference.
  const Vec3 bone = normalized(Vec3{0, 1, 1});
  const Vec3 x = normalized(Vec3{1, 0, 0});
  const Vec3 y = cross(bone, x);
  std::vector<JointFrame> frames = {{{0, 0, 0}, x, y, bone}, {2.0 * bone, x, y, bone}};
  Skeleton skeleton = chain(frames);
  skeleton.joints[0].bulge = bulge(9, 1.0, 0.0);
  Cylinder c;
  c.axis = bone;
  c.reference = x;
  c.bone_length = 2;
  c.rings = {0.5};
  c.segments = 4;
  const SkinnedMesh mesh = cylinderMesh(c);
  const Definition front{
      "front", 9, {section(0, {{0, 0, 0.3}, {1, 1, 0.3}}), section(180, {{0, 0, 0}, {1, 1, 0}})}};
  const BindResult bound = bindOk(skeleton, mesh, catalogueOf({front}));
  expectNear(bound.bound.fields[0].reference, x, 1e-12);
  const Frame frame = deform(bound.bound, bindPose(2));
  expectNear(vertex(frame.positions, 0), vertex(mesh.positions, 0) + (0.3 * 2.0) * x);
  expectNear(vertex(frame.positions, 2), vertex(mesh.positions, 2));
}

TEST(Deformer, BindPoseDeformsToNothing) {
  Arm arm;
  arm.skeleton.joints[0].bulge = bulge(5, 3.0);
  const SkinnedMesh mesh = cylinderMesh(arm.cylinder({0, 0.3, 0.6, 1}));
  const Definition generic{"Generic",
                           5,
                           {section(0, {{0, 0, 0.008335}, {0.5, 0.5, 0.25}, {1, 1, 0}}),
                            section(180, {{0, 0, 0}, {1, 1, 0}})}};
  const BindResult bound = bindOk(arm.skeleton, mesh, catalogueOf({generic}));
  const Pose pose = bindPose(3);
  const std::vector<BulgeAmount> amounts = computeAmounts(bound.bound, pose);
  EXPECT_EQ(amounts[0].bend, 0.0);
  EXPECT_EQ(amounts[0].amount, 0.0);
  const Frame frame = deform(bound.bound, pose);
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    EXPECT_NEAR(frame.positions[i], mesh.positions[i], 1e-6);
    EXPECT_NEAR(frame.normals[i], mesh.normals[i], 1e-6);
  }
}

TEST(Deformer, AmountIsTheBendOverTheBulgeAngleClamped) {
  EXPECT_DOUBLE_EQ(bulgeAmount(45, 2, 90), 1.0);
  EXPECT_DOUBLE_EQ(bulgeAmount(90, 2, 90), 2.0);
  EXPECT_DOUBLE_EQ(bulgeAmount(150, 2, 90), 2.0);
  EXPECT_DOUBLE_EQ(bulgeAmount(0, 2, 90), 0.0);
  EXPECT_DOUBLE_EQ(bulgeAmount(0, 2, 0), 2.0);
  EXPECT_DOUBLE_EQ(bulgeAmount(120, 0.5, 0), 0.5);

  const std::vector<Keypoint> keypoints = {{0, 0, 0.2}, {1, 1, 0.2}};
  for (const auto& [bend, angle, expected] :
       {std::tuple{30.0, 90.0, 1.0 / 3}, {120.0, 90.0, 1.0}, {0.0, 0.0, 1.0}, {45.0, 0.0, 1.0}}) {
    Arm arm;
    arm.skeleton.joints[0].bulge = bulge(7, 1.0, angle);
    const SkinnedMesh mesh = cylinderMesh(arm.cylinder({0.5}));
    const BindResult bound = bindOk(arm.skeleton, mesh, catalogueOf({oneSection(keypoints)}));
    const Pose pose = arm.bent(bend);
    const std::vector<BulgeAmount> amounts = computeAmounts(bound.bound, pose);
    EXPECT_NEAR(amounts[0].bend, bend, 1e-9);
    EXPECT_NEAR(amounts[0].amount, expected, 1e-12);
    const Frame frame = deform(bound.bound, pose);
    for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
      const Vec3 rest = vertex(mesh.positions, v);
      expectNear(vertex(frame.positions, v),
                 rest + (0.2 * 2.0 * expected) * radial(arm, rest).first);
    }
  }
}

TEST(Deformer, SectionsAtTheQuadrantsAreExactAndSmoothstepBlendedBetween) {
  Arm arm;
  arm.skeleton.joints[0].bulge = bulge(3, 1.0, 0.0);
  const double y[4] = {0.1, 0.2, 0.3, 0.4};
  Definition quadrants{"quadrants", 3, {}};
  // Listed out of order, with 0 written as 360: the compiler sorts and wraps.
  for (int k : {2, 0, 3, 1}) {
    const int angle = k == 0 ? 360 : 90 * k;
    quadrants.sections.push_back(section(angle, {{0, 0, y[k]}, {1, 1, y[k]}}));
  }
  const int segments = 24;
  const SkinnedMesh mesh = cylinderMesh(arm.cylinder({0.5}, segments));
  const BindResult bound = bindOk(arm.skeleton, mesh, catalogueOf({quadrants}));
  const Frame frame = deform(bound.bound, bindPose(3));
  for (int s = 0; s < segments; ++s) {
    const double theta = 360.0 * s / segments;
    const int k = static_cast<int>(theta / 90);
    const double t = (theta - 90 * k) / 90;
    const double smooth = t * t * (3 - 2 * t);
    const double expected = y[k] + smooth * (y[(k + 1) % 4] - y[k]);
    if (std::fmod(theta, 90) == 0) {
      EXPECT_EQ(expected, y[k]);
    }
    const auto v = static_cast<std::size_t>(s);
    const Vec3 rest = vertex(mesh.positions, v);
    expectNear(vertex(frame.positions, v), rest + (expected * 2.0) * radial(arm, rest).first);
  }
}

TEST(Deformer, SeveralBulgedJointsAdd) {
  // j0 -> j1 -> j2 -> j3; bulges on j0 and j1, vertices weighing on both.
  const std::vector<JointFrame> frames = straightFrames(4, {0, 0, 0}, {0, 1, 0}, {0, 0, 1}, 1.0);
  Cylinder c;
  c.bone_length = 1;
  c.rings = {0.2, 0.6, 1.0, 1.4, 1.8};
  SkinnedMesh mesh = cylinderMesh(c);
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    const float w = 0.2f + 0.3f * static_cast<float>(v % 3);
    mesh.joints[4 * v + 1] = 1;
    mesh.weights[4 * v] = w;
    mesh.weights[4 * v + 1] = 1 - w;
  }
  const Catalogue catalogue =
      catalogueOf({oneSection({{0, 0, 0.1}, {0.5, 0.7, 0.3}, {1, 1, 0.05}}, 1),
                   Definition{"two",
                              2,
                              {section(0, {{0, 0, 0.2}, {1, 1.1, 0.0}}),
                               section(120, {{0, 0.1, 0}, {1, 1, 0.4}})}}});
  auto bindWith = [&](bool first, bool second) {
    Skeleton skeleton = chain(frames);
    if (first) skeleton.joints[0].bulge = bulge(1, 0.7, 0.0);
    if (second) skeleton.joints[1].bulge = bulge(2, 1.3, 0.0);
    return bindOk(skeleton, mesh, catalogue);
  };
  const Pose pose = bindPose(4);
  const Frame both = deform(bindWith(true, true).bound, pose);
  const Frame only0 = deform(bindWith(true, false).bound, pose);
  const Frame only1 = deform(bindWith(false, true).bound, pose);
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    EXPECT_NEAR(both.positions[i] - mesh.positions[i],
                (only0.positions[i] - mesh.positions[i]) + (only1.positions[i] - mesh.positions[i]),
                kTolerance);
  }
  // A field's normal deltas do not depend on the other fields bound with it.
  const BindResult with_both = bindWith(true, true);
  EXPECT_EQ(with_both.bound.fields[0].normal_deltas,
            bindWith(true, false).bound.fields[0].normal_deltas);
  EXPECT_EQ(with_both.bound.fields[1].normal_deltas,
            bindWith(false, true).bound.fields[0].normal_deltas);
  // And each is the definition: a vertex of ring 0 (p = 0.2 on j0's bone) moves
  // by w · L · out(0.2) · factor outward and w · L · along(0.2) · factor along.
  const ShapeSample shape = sampleDefinition(catalogue.definitions[0], 0.2, 0.0);
  const double w = mesh.weights[0];
  expectNear(vertex(only0.positions, 0),
             vertex(mesh.positions, 0) + Vec3{0, w * 0.7 * shape.along, w * 0.7 * shape.out});
}

TEST(Deformer, VertexOnTheAxisMovesOnlyAlongIt) {
  Arm arm;
  arm.skeleton.joints[0].bulge = bulge(7, 1.0, 0.0);
  SkinnedMesh mesh = cylinderMesh(arm.cylinder({0.5}, 8));
  // Two more vertices: on the axis at p = 0.5, and on the joint itself.
  for (const Vec3& v : {arm.origin + (0.5 * arm.length) * arm.axis, arm.origin}) {
    for (int k = 0; k < 3; ++k) mesh.positions.push_back(static_cast<float>(v[k]));
    mesh.normals.insert(mesh.normals.end(), {1, 0, 0});
    mesh.joints.insert(mesh.joints.end(), {0, 0, 0, 0});
    mesh.weights.insert(mesh.weights.end(), {1, 0, 0, 0});
  }
  const BindResult bound = bindOk(
      arm.skeleton, mesh, catalogueOf({oneSection({{0, 0.1, 0.2}, {0.5, 0.7, 0.3}, {1, 1, 0}})}));
  const Frame frame = deform(bound.bound, bindPose(3));
  expectNear(vertex(frame.positions, 8), vertex(mesh.positions, 8) + (0.2 * 2.0) * arm.axis);
  expectNear(vertex(frame.positions, 9), vertex(mesh.positions, 9) + (0.1 * 2.0) * arm.axis);
}

// ---------------------------------------------------------------------------
// The bend

TEST(Deformer, BendIsTheSwingOfTheDriversBoneRelativeToItsParent) {
  Arm arm;
  arm.skeleton.joints[0].bulge = bulge(7);
  const SkinnedMesh mesh = cylinderMesh(arm.cylinder({0.5}));
  const BindResult bound =
      bindOk(arm.skeleton, mesh, catalogueOf({oneSection({{0, 0, 0.1}, {1, 1, 0}})}));
  const BulgeField& field = bound.bound.fields[0];
  EXPECT_EQ(field.driver, 1);
  EXPECT_EQ(field.driver_parent, 0);
  EXPECT_TRUE(field.driver_has_child);

  // The shoulder turns the whole arm rigidly: the elbow does not bend.
  Pose rigid = bindPose(3);
  const Mat4 shoulder = rotationAbout({0.2, 1, -0.3}, 70, arm.origin);
  rigid.skinning = {shoulder, shoulder, shoulder};
  EXPECT_NEAR(bendAngle(field, rigid), 0, 1e-6);

  // The elbow swings 60 degrees, then the shoulder turns too: still 60.
  Pose bent = arm.bent(60);
  EXPECT_NEAR(bendAngle(field, bent), 60, 1e-9);
  for (Mat4& m : bent.skinning) m = multiply(shoulder, m);
  EXPECT_NEAR(bendAngle(field, bent), 60, 1e-6);

  // A twist about the forearm's own axis swings nothing.
  Pose twist = bindPose(3);
  twist.skinning[1] = twist.skinning[2] = rotationAbout(arm.axis, 50, arm.frames[1].origin);
  EXPECT_NEAR(bendAngle(field, twist), 0, 1e-6);
}

TEST(Deformer, BendOfADriverWithoutChildIsItsWholeRotation) {
  Arm arm;
  arm.skeleton.joints[0].bulge = bulge(7);
  arm.skeleton.joints[0].bulge->driver = "j2";
  const SkinnedMesh mesh = cylinderMesh(arm.cylinder({0.5}));
  const BindResult bound =
      bindOk(arm.skeleton, mesh, catalogueOf({oneSection({{0, 0, 0.1}, {1, 1, 0}})}));
  const BulgeField& field = bound.bound.fields[0];
  EXPECT_EQ(field.driver, 2);
  EXPECT_EQ(field.driver_parent, 1);
  EXPECT_FALSE(field.driver_has_child);
  Pose pose = bindPose(3);
  pose.skinning[2] = rotationAbout(arm.axis, 50, arm.frames[2].origin);
  EXPECT_NEAR(bendAngle(field, pose), 50, 1e-9);
  // With a uniform scale on top, the rotation is still found.
  for (int k : {0, 1, 2, 4, 5, 6, 8, 9, 10}) pose.skinning[2][static_cast<std::size_t>(k)] *= 1.5;
  EXPECT_NEAR(bendAngle(field, pose), 50, 1e-9);
  pose.skinning[2] = rotationAbout({1, 0, 0}, 170, arm.frames[2].origin);
  EXPECT_NEAR(bendAngle(field, pose), 170, 1e-9);
}

// ---------------------------------------------------------------------------
// Binding

TEST(Deformer, FaultyJointsAreReportedByNameAndTheRestBound) {
  // upperarm_l (bad code) -> forearm (bad driver) -> hand (good) -> tip -> tip2 (zero length, and
  // the end of the chain: tip2 has a bulge but no child).
  std::vector<JointFrame> frames = straightFrames(5, {0, 0, 0}, {0, 1, 0}, {0, 0, 1}, 1.0);
  frames[4].origin = frames[3].origin;
  Skeleton skeleton = chain(frames);
  const char* names[] = {"upperarm_l", "forearm", "hand", "tip", "tip2"};
  for (std::size_t i = 0; i < 5; ++i) skeleton.joints[i].name = names[i];
  skeleton.joints[0].bulge = bulge(42);
  skeleton.joints[1].bulge = bulge(7);
  skeleton.joints[1].bulge->driver = "elbow_l";
  skeleton.joints[2].bulge = bulge(7);
  skeleton.joints[3].bulge = bulge(7);
  skeleton.joints[4].bulge = bulge(7);
  Cylinder c;
  c.rings = {2.2, 2.5};
  c.joint = 2;
  const SkinnedMesh mesh = cylinderMesh(c);
  const BindResult result =
      bindMesh(skeleton, mesh, catalogueOf({oneSection({{0, 0, 0.1}, {1, 1, 0}})}));
  EXPECT_FALSE(result.ok());
  ASSERT_TRUE(result.bound.valid());
  ASSERT_EQ(result.bound.fields.size(), 1u);
  EXPECT_EQ(result.bound.fields[0].joint, 2);
  std::vector<std::string> messages;
  for (const Diagnostic& d : result.diagnostics) {
    EXPECT_EQ(d.severity, Severity::kError);
    EXPECT_EQ(d.line, 0);
    messages.push_back(d.message);
  }
  ASSERT_EQ(messages.size(), 4u);
  EXPECT_EQ(messages[0], "joint 'upperarm_l' references bulge code 42, which the catalogue lacks");
  EXPECT_EQ(result.diagnostics[0].code, 42);
  EXPECT_EQ(messages[1],
            "joint 'forearm' names driver 'elbow_l', which is not a joint of the skin");
  EXPECT_EQ(messages[2],
            "joint 'tip' has a bone of zero length: its child 'tip2' sits on it in the bind pose");
  EXPECT_EQ(messages[3], "joint 'tip2' has a bulge but no child joint, so its bone has no end");
  EXPECT_EQ(result.diagnostics[3].code, 7);
  EXPECT_EQ(result.diagnostics[3].bulge, "test");
}

TEST(Deformer, MalformedMeshGivesAnInvalidBinding) {
  Arm arm;
  SkinnedMesh mesh = cylinderMesh(arm.cylinder({0.5}));
  mesh.weights.pop_back();
  const BindResult result = bindMesh(arm.skeleton, mesh, Catalogue{});
  EXPECT_FALSE(result.ok());
  EXPECT_FALSE(result.bound.valid());
  std::vector<float> out(3 * mesh.vertexCount());
  ThreadPool pool(1);
  EXPECT_FALSE(deformFrame(result.bound, bindPose(3), {}, out, {}, pool));

  mesh = cylinderMesh(arm.cylinder({0.5}));
  mesh.joints[4] = 9;  // out of range with weight 1
  EXPECT_FALSE(bindMesh(arm.skeleton, mesh, Catalogue{}).bound.valid());
  mesh.weights[4] = 0;  // unused slots may name anything
  mesh.weights[5] = 1;
  EXPECT_TRUE(bindMesh(arm.skeleton, mesh, Catalogue{}).ok());
}

TEST(Deformer, FieldsAreExportedInOriginalOrder) {
  Arm arm;
  arm.skeleton.joints[0].bulge = bulge(7, 2.0, 45.0, true);
  arm.skeleton.joints[0].bulge->driver = "j2";
  // Constant out along p: the tube just widens, so the normals stay radial.
  const SkinnedMesh mesh = cylinderMesh(arm.cylinder({-0.5, 0, 0.25, 0.5, 0.75, 1, 1.5}, 32));
  const BindResult bound =
      bindOk(arm.skeleton, mesh, catalogueOf({oneSection({{0, 0, 0.1}, {1, 1, 0.1}})}));
  const BulgeField& field = bound.bound.fields[0];
  EXPECT_EQ(field.joint, 0);
  EXPECT_EQ(field.child, 1);
  EXPECT_EQ(field.driver, 2);
  EXPECT_EQ(field.code, 7);
  EXPECT_EQ(field.factor, 2.0);
  EXPECT_EQ(field.angle, 45.0);
  EXPECT_TRUE(field.mirror);
  EXPECT_NEAR(field.length, arm.length, 1e-9);
  expectNear(field.origin, arm.origin, 1e-9);
  expectNear(field.axis, arm.axis, 1e-12);
  EXPECT_EQ(field.vertex_count, mesh.vertexCount());
  EXPECT_NEAR(field.max_delta, 0.1 * 2.0, 1e-6);
  ASSERT_EQ(field.position_deltas.size(), mesh.positions.size());
  ASSERT_EQ(field.normal_deltas.size(), mesh.positions.size());
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    // Outside [0, 1] the profile holds its end values.
    expectNear(vertex(field.position_deltas, v),
               (0.1 * 2.0) * radial(arm, vertex(mesh.positions, v)).first);
    const std::size_t ring = v / 32;
    if (ring > 0 && ring < 6) expectNear(vertex(field.normal_deltas, v), {0, 0, 0}, 1e-5);
  }
  BindOptions options;
  options.dense_fields = false;
  const BindResult sparse =
      bindMesh(arm.skeleton, mesh, catalogueOf({oneSection({{0, 0, 0.1}, {1, 1, 0.1}})}), options);
  EXPECT_TRUE(sparse.bound.fields[0].position_deltas.empty());
  EXPECT_EQ(sparse.bound.fields[0].max_delta, field.max_delta);
}

TEST(Deformer, NormalDeltasFollowTheSwelling) {
  // Out rises along the bone, so the displaced tube's normals tilt back toward J.
  Arm arm;
  arm.skeleton.joints[0].bulge = bulge(7, 1.0, 0.0);
  const SkinnedMesh mesh = cylinderMesh(arm.cylinder({0, 0.2, 0.4, 0.6, 0.8, 1}, 32));
  const BindResult bound =
      bindOk(arm.skeleton, mesh, catalogueOf({oneSection({{0, 0, 0}, {1, 1, 0.2}})}));
  const Frame frame = deform(bound.bound, bindPose(3));
  for (std::size_t v = 32; v < 5 * 32; ++v) {
    const Vec3 n = vertex(frame.normals, v);
    EXPECT_NEAR(length(n), 1, 1e-5);
    // The radius grows by out(p) · L = 0.2 · s over a distance s along the
    // bone: a cone of slope 0.2, whose normal leans back by atan(0.2). (Each
    // flat facet leans a little less, but the two facets at a vertex sum to
    // exactly the cone's normal.)
    EXPECT_NEAR(dot(n, arm.axis), -std::sin(std::atan(0.2)), kTolerance);
  }
}

TEST(Deformer, AMeshWithoutNormalsGetsAreaWeightedOnes) {
  Arm arm;
  arm.skeleton.joints[0].bulge = bulge(7, 1.0, 0.0);
  SkinnedMesh mesh = cylinderMesh(arm.cylinder({0, 0.25, 0.5, 0.75, 1}, 32));
  mesh.normals.clear();
  // Area-weighted vertex normals: the sum of each corner's triangles' edge cross products.
  std::vector<Vec3> sums(mesh.vertexCount());
  for (std::size_t t = 0; t < mesh.indices.size(); t += 3) {
    const std::uint32_t* corner = &mesh.indices[t];
    const Vec3 a = vertex(mesh.positions, corner[0]);
    const Vec3 n =
        cross(vertex(mesh.positions, corner[1]) - a, vertex(mesh.positions, corner[2]) - a);
    for (int k = 0; k < 3; ++k) sums[corner[k]] = sums[corner[k]] + n;
  }
  const BindResult bound =
      bindOk(arm.skeleton, mesh, catalogueOf({oneSection({{0, 0, 0.1}, {1, 1, 0.1}})}));
  // A bulge that is always full but widens the tube uniformly: its normals
  // are the rest ones, and those are the computed ones.
  const Frame frame = deform(bound.bound, bindPose(3));
  for (std::size_t v = 0; v < sums.size(); ++v) {
    expectNear(vertex(frame.normals, v), normalized(sums[v]));
  }
  // Without indices, each three vertices are a triangle of their own: each
  // vertex gets its triangle's normal.
  mesh.indices.clear();
  mesh.positions.resize(3 * 96);
  mesh.joints.resize(4 * 96);
  mesh.weights.resize(4 * 96);
  const BindResult loose =
      bindOk(arm.skeleton, mesh, catalogueOf({oneSection({{0, 0, 0.1}, {1, 1, 0.1}})}));
  const Frame loose_frame = deform(loose.bound, bindPose(3));
  for (std::size_t v = 0; v < 96; ++v) {
    const std::size_t first = v - v % 3;
    const Vec3 a = vertex(mesh.positions, first);
    const Vec3 n =
        cross(vertex(mesh.positions, first + 1) - a, vertex(mesh.positions, first + 2) - a);
    // The bulge widens the tube, so the displaced triangle's normal is the
    // rest one only up to its tilt; the delta is what binding adds to it.
    const Vec3 expected = normalized(n) + vertex(loose.bound.fields[0].normal_deltas, v);
    expectNear(vertex(loose_frame.normals, v), normalized(expected));
  }
}

TEST(Deformer, BindingOnAPoolMatchesBindingAlone) {
  const int joints = 12;
  Skeleton skeleton = chain(straightFrames(joints, {0, 0, 0}, {0, 1, 0}, {0, 0, 1}, 0.25));
  for (int j : {1, 4, 5, 9}) skeleton.joints[static_cast<std::size_t>(j)].bulge = bulge(5);
  SkinnedMesh mesh = randomChainMesh(20000, joints, 4, 11, true);
  const Catalogue catalogue =
      catalogueOf({Definition{"Generic",
                              5,
                              {section(0, {{0, 0, 0.008335}, {0.5, 0.5, 0.25}, {1, 1, 0}}),
                               section(180, {{0, 0, 0}, {1, 1, 0}})}}});
  ThreadPool pool(2);
  BindOptions options;
  options.pool = &pool;
  const BindResult alone = bindOk(skeleton, mesh, catalogue);
  const BindResult pooled = bindMesh(skeleton, mesh, catalogue, options);
  ASSERT_EQ(alone.bound.fields.size(), pooled.bound.fields.size());
  for (std::size_t f = 0; f < alone.bound.fields.size(); ++f) {
    EXPECT_EQ(alone.bound.fields[f].position_deltas, pooled.bound.fields[f].position_deltas);
    EXPECT_EQ(alone.bound.fields[f].normal_deltas, pooled.bound.fields[f].normal_deltas);
  }
}

// Binding lists a field's triangles by scanning only the stretches of
// triangles whose corners can reach it, and splits the sums between threads
// where the lists fall: neither may change what is computed.
TEST(Deformer, NormalDeltasDoNotDependOnTriangleOrderThreadsOrDenseFields) {
  const int joints = 12;
  Skeleton skeleton = chain(straightFrames(joints, {0, 0, 0}, {0, 1, 0}, {0, 0, 1}, 1.0));
  skeleton.joints[5].bulge = bulge(7, 1.0, 0.0);
  Cylinder c;
  c.segments = 64;
  // 42240 vertices, 84k triangles; the bulge's 7.8k moved triangles are
  // enough for two threads to split them.
  for (int r = 0; r < 660; ++r) c.rings.push_back(r / 60.0);
  SkinnedMesh mesh = cylinderMesh(c);
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    mesh.joints[4 * v] =
        static_cast<std::uint16_t>(std::min(joints - 2, static_cast<int>(v / 3840)));
  }
  const Catalogue catalogue = catalogueOf({oneSection({{0, 0, 0.1}, {0.5, 0.5, 0.3}, {1, 1, 0}})});
  const BindResult alone = bindOk(skeleton, mesh, catalogue);
  ASSERT_EQ(alone.bound.fields.size(), 1u);
  const BulgeField& field = alone.bound.fields[0];
  EXPECT_EQ(field.vertex_count, 3840u);
  std::size_t turned = 0;
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    if (length(vertex(field.normal_deltas, v)) > 1e-6) ++turned;
  }
  EXPECT_GT(turned, 3800u);

  ThreadPool pool(2);
  BindOptions options;
  options.pool = &pool;
  const BindResult pooled = bindMesh(skeleton, mesh, catalogue, options);
  EXPECT_EQ(pooled.bound.fields[0].position_deltas, field.position_deltas);
  EXPECT_EQ(pooled.bound.fields[0].normal_deltas, field.normal_deltas);

  // Without dense fields the frame data are the same bits.
  options.dense_fields = false;
  const BindResult sparse = bindMesh(skeleton, mesh, catalogue, options);
  const Frame dense_frame = deform(alone.bound, bindPose(joints));
  const Frame sparse_frame = deform(sparse.bound, bindPose(joints));
  EXPECT_EQ(dense_frame.positions, sparse_frame.positions);
  EXPECT_EQ(dense_frame.normals, sparse_frame.normals);

  // Triangles in random order: every stretch of them reaches every vertex.
  // The sums are added in another order, so equal up to rounding.
  SkinnedMesh shuffled = mesh;
  std::vector<std::size_t> triangles(mesh.indices.size() / 3);
  for (std::size_t t = 0; t < triangles.size(); ++t) triangles[t] = t;
  std::shuffle(triangles.begin(), triangles.end(), std::mt19937(4));
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    std::copy_n(&mesh.indices[3 * triangles[t]], 3, &shuffled.indices[3 * t]);
  }
  const BindResult reordered = bindMesh(skeleton, shuffled, catalogue, BindOptions{});
  EXPECT_EQ(reordered.bound.fields[0].position_deltas, field.position_deltas);
  for (std::size_t v = 0; v < mesh.vertexCount(); ++v) {
    expectNear(vertex(reordered.bound.fields[0].normal_deltas, v), vertex(field.normal_deltas, v),
               1e-5);
  }
}

// ---------------------------------------------------------------------------
// Kernels and threads

struct RandomRig {
  Skeleton skeleton;
  SkinnedMesh mesh;
  Catalogue catalogue;
  Pose pose;
  std::vector<float> amounts;
};

RandomRig randomRig(int influences, bool sorted, std::uint32_t seed, bool banded = false) {
  RandomRig rig;
  const int joints = 16;
  rig.skeleton = chain(straightFrames(joints, {0, 0, 0}, {0, 1, 0}, {0, 0, 1}, 0.25));
  for (int j : {0, 2, 3, 7, 11, 14})
    rig.skeleton.joints[static_cast<std::size_t>(j)].bulge = bulge(5);
  rig.mesh = randomChainMesh(30001, joints, influences, seed, sorted, 0.25, banded);
  rig.catalogue =
      catalogueOf({Definition{"Generic",
                              5,
                              {section(0, {{0, 0, 0.008335}, {0.5, 0.6, 0.25}, {1, 1, 0}}),
                               section(180, {{0, 0, 0.1}, {1, 1, 0}})}}});
  std::mt19937 random(seed);
  std::uniform_real_distribution<double> unit(-1, 1);
  for (int j = 0; j < joints; ++j) {
    Mat4 m = rotationAbout({unit(random), unit(random), unit(random)}, 60 * unit(random),
                           {unit(random), unit(random), unit(random)});
    rig.pose.skinning.push_back(m);
  }
  for (int f = 0; f < 6; ++f) rig.amounts.push_back(static_cast<float>(0.5 + unit(random)));
  return rig;
}

Frame runKernel(const BoundMesh& bound, const RandomRig& rig, Kernel kernel, unsigned threads,
                bool normals = true) {
  ThreadPool pool(threads);
  FrameScratch scratch;
  Frame frame;
  frame.positions.assign(3 * bound.vertex_count, -1.0f);
  if (normals) frame.normals.assign(3 * bound.vertex_count, -1.0f);
  EXPECT_TRUE(deformFrameWith(kernel, bound, rig.pose, rig.amounts, frame.positions, frame.normals,
                              pool, scratch));
  return frame;
}

std::vector<Kernel> availableKernels() {
  std::vector<Kernel> kernels;
  for (Kernel k : {Kernel::kScalar, Kernel::kAvx2, Kernel::kAvx512}) {
    if (kernelAvailable(k)) kernels.push_back(k);
  }
  return kernels;
}

// docs/deformer.md, "Blocks": vertex i of internal order has its x at
// vectorAt(i), y and z 16 and 32 floats on, its slot s weight at
// weightAt(i) + 16 s; the last block's unused lanes are zero, and the arrays
// start on a cache line.
TEST(Deformer, RestDataIsStoredInBlocksOfSixteen) {
  // Vertex 37 is lane 5 of block 2: 48 · 2 + 5, 16 · 4 · 2 + 5, 16 · 8 · 2 + 5.
  EXPECT_EQ(detail::vectorAt(37), 101u);
  EXPECT_EQ(detail::weightAt(37, 4), 133u);
  EXPECT_EQ(detail::weightAt(37, 8), 261u);
  for (int influences : {4, 8}) {
    SCOPED_TRACE(testing::Message() << influences << " influences");
    const RandomRig rig = randomRig(influences, false, 9);
    const BindResult bound = bindOk(rig.skeleton, rig.mesh, rig.catalogue);
    const BoundData& data = BoundMeshAccess::data(bound.bound);
    const std::size_t n = data.vertex_count;
    const auto slots = static_cast<std::size_t>(influences);
    ASSERT_NE(n % detail::kBlock, 0u);  // so that the last block has unused lanes
    ASSERT_FALSE(rig.mesh.normals.empty());
    for (const float* array : {data.positions.data(), data.normals.data(), data.weights.data()}) {
      EXPECT_EQ(reinterpret_cast<std::uintptr_t>(array) % 64, 0u);
    }
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t v = data.order[i];
      for (std::size_t c = 0; c < 3; ++c) {
        ASSERT_EQ(data.positions[detail::vectorAt(i) + c * detail::kBlock],
                  rig.mesh.positions[3 * v + c])
            << "vertex " << i << " component " << c;
        ASSERT_EQ(data.normals[detail::vectorAt(i) + c * detail::kBlock],
                  rig.mesh.normals[3 * v + c])
            << "vertex " << i << " component " << c;
      }
      // The slots are in canonical order, so compare the used (joint,
      // weight) pairs as sets.
      std::vector<std::pair<std::uint16_t, float>> stored;
      std::vector<std::pair<std::uint16_t, float>> given;
      for (std::size_t s = 0; s < slots; ++s) {
        const float w = data.weights[detail::weightAt(i, slots) + s * detail::kBlock];
        if (w != 0) stored.emplace_back(data.joints[i * slots + s], w);
        if (rig.mesh.weights[v * slots + s] != 0) {
          given.emplace_back(rig.mesh.joints[v * slots + s], rig.mesh.weights[v * slots + s]);
        }
      }
      std::sort(stored.begin(), stored.end());
      std::sort(given.begin(), given.end());
      ASSERT_EQ(stored, given) << "vertex " << i;
    }
    const std::size_t blocks_end = (n + detail::kBlock - 1) / detail::kBlock * detail::kBlock;
    ASSERT_EQ(data.positions.size(), 3 * blocks_end);
    ASSERT_EQ(data.weights.size(), slots * blocks_end);
    for (std::size_t i = n; i < blocks_end; ++i) {
      for (std::size_t c = 0; c < 3; ++c) {
        EXPECT_EQ(data.positions[detail::vectorAt(i) + c * detail::kBlock], 0.0f) << i;
        EXPECT_EQ(data.normals[detail::vectorAt(i) + c * detail::kBlock], 0.0f) << i;
      }
      for (std::size_t s = 0; s < slots; ++s) {
        EXPECT_EQ(data.weights[detail::weightAt(i, slots) + s * detail::kBlock], 0.0f) << i;
      }
    }
  }
}

TEST(Deformer, KernelsMatchTheScalarReference) {
  struct Case {
    int influences;
    bool sorted;
    bool banded;  // runs of vertices on the same joints: the AVX-512 kernel's 16-vertex path
  };
  std::size_t compact_refs = 0;
  std::size_t full_refs = 0;
  for (const Case& c : {Case{4, true, false}, Case{4, false, false}, Case{4, true, true},
                        Case{4, false, true}, Case{8, true, false}, Case{8, false, true}}) {
    {
      const int influences = c.influences;
      SCOPED_TRACE(testing::Message()
                   << influences << " influences, sorted " << c.sorted << ", banded " << c.banded);
      const RandomRig rig =
          randomRig(influences, c.sorted, 3u + static_cast<unsigned>(influences), c.banded);
      const BindResult bound = bindOk(rig.skeleton, rig.mesh, rig.catalogue);
      ASSERT_EQ(bound.bound.fields.size(), rig.amounts.size());
      for (const detail::FieldRef& ref : detail::frameLayout(bound.bound).field_refs) {
        ++(ref.compact ? compact_refs : full_refs);
      }
      Frame reference;
      reference.positions.resize(rig.mesh.positions.size());
      reference.normals.resize(rig.mesh.positions.size());
      ASSERT_TRUE(detail::deformFrameReference(bound.bound, rig.pose, rig.amounts,
                                               reference.positions, reference.normals));
      // The reference against the definition: LBS of v + Σ A · dense field.
      for (std::size_t v = 0; v < rig.mesh.vertexCount(); v += 97) {
        Vec3 x = vertex(rig.mesh.positions, v);
        for (std::size_t f = 0; f < rig.amounts.size(); ++f) {
          x = x + static_cast<double>(rig.amounts[f]) *
                      vertex(bound.bound.fields[f].position_deltas, v);
        }
        Vec3 expected{};
        for (int s = 0; s < influences; ++s) {
          const std::size_t slot =
              v * static_cast<std::size_t>(influences) + static_cast<std::size_t>(s);
          expected = expected + static_cast<double>(rig.mesh.weights[slot]) *
                                    transformPoint(rig.pose.skinning[rig.mesh.joints[slot]], x);
        }
        expectNear(vertex(reference.positions, v), expected);
      }
      // Where the field nearly cancels the normal, renormalising magnifies
      // float rounding: compare normals only where they are well conditioned.
      std::vector<bool> conditioned(rig.mesh.vertexCount());
      for (std::size_t v = 0; v < conditioned.size(); ++v) {
        Vec3 n = vertex(rig.mesh.normals, v);
        for (std::size_t f = 0; f < rig.amounts.size(); ++f) {
          n = n +
              static_cast<double>(rig.amounts[f]) * vertex(bound.bound.fields[f].normal_deltas, v);
        }
        conditioned[v] = length(n) > 0.2;
      }
      for (Kernel kernel : availableKernels()) {
        SCOPED_TRACE(testing::Message() << "kernel " << static_cast<int>(kernel));
        for (bool normals : {true, false}) {
          const Frame frame = runKernel(bound.bound, rig, kernel, 1, normals);
          double worst = 0;
          double worst_normal = 0;
          for (std::size_t i = 0; i < frame.positions.size(); ++i) {
            worst = std::max(worst, std::abs(double{frame.positions[i]} - reference.positions[i]));
            if (normals && conditioned[i / 3]) {
              worst_normal =
                  std::max(worst_normal, std::abs(double{frame.normals[i]} - reference.normals[i]));
            }
          }
          EXPECT_LT(worst, kTolerance);
          EXPECT_LT(worst_normal, kTolerance);
          // The kernels renormalise with a reciprocal square root estimate
          // and one Newton step: unit length to within 1e-6
          // (docs/deformer.md).
          double worst_unit = 0;
          for (std::size_t v = 0; normals && v < rig.mesh.vertexCount(); ++v) {
            if (!conditioned[v]) continue;
            worst_unit = std::max(worst_unit, std::abs(length(vertex(frame.normals, v)) - 1.0));
          }
          EXPECT_LT(worst_unit, 1e-6);
        }
      }
    }
  }
  // Both ways of storing a field were exercised.
  EXPECT_GT(compact_refs, 0u);
  EXPECT_GT(full_refs, 0u);
}

TEST(Deformer, OneAndTwoThreadsGiveIdenticalFrames) {
  for (bool sorted : {true, false}) {
    const RandomRig rig = randomRig(4, sorted, 21, sorted);
    const BindResult bound = bindOk(rig.skeleton, rig.mesh, rig.catalogue);
    for (Kernel kernel : availableKernels()) {
      const Frame one = runKernel(bound.bound, rig, kernel, 1);
      const Frame two = runKernel(bound.bound, rig, kernel, 2);
      EXPECT_EQ(one.positions, two.positions);
      EXPECT_EQ(one.normals, two.normals);
    }
  }
}

TEST(Deformer, FrameRefusesMismatchedSizes) {
  const RandomRig rig = randomRig(4, true, 5);
  const BindResult bound = bindOk(rig.skeleton, rig.mesh, rig.catalogue);
  ThreadPool pool(1);
  std::vector<float> out(rig.mesh.positions.size());
  std::vector<float> short_out(out.size() - 3);
  EXPECT_TRUE(deformFrame(bound.bound, rig.pose, rig.amounts, out, {}, pool));
  EXPECT_FALSE(deformFrame(bound.bound, rig.pose, rig.amounts, short_out, {}, pool));
  EXPECT_FALSE(deformFrame(bound.bound, rig.pose, rig.amounts, out, short_out, pool));
  EXPECT_FALSE(deformFrame(bound.bound, rig.pose, std::span(rig.amounts).first(2), out, {}, pool));
  Pose few = rig.pose;
  few.skinning.pop_back();
  EXPECT_FALSE(deformFrame(bound.bound, few, rig.amounts, out, {}, pool));
  std::vector<float> amounts(rig.amounts.size());
  EXPECT_TRUE(computeAmounts(bound.bound, rig.pose, amounts));
  EXPECT_FALSE(computeAmounts(bound.bound, rig.pose, std::span(amounts).first(1)));
}

TEST(ThreadPool, CoversEveryIndexOnceAndNestsInline) {
  for (unsigned threads : {1u, 2u, 3u}) {
    ThreadPool pool(threads);
    EXPECT_EQ(pool.threadCount(), threads);
    for (std::size_t count : {0u, 1u, 7u, 1000u, 12345u}) {
      std::vector<std::atomic<int>> hits(count);
      pool.parallelFor(count, 13, [&](std::size_t begin, std::size_t end) {
        EXPECT_LE(end - begin, 13u);
        for (std::size_t i = begin; i < end; ++i) hits[i].fetch_add(1);
      });
      for (std::size_t i = 0; i < count; ++i) ASSERT_EQ(hits[i].load(), 1);
    }
    std::atomic<int> inner{0};
    pool.parallelFor(4, 1, [&](std::size_t, std::size_t) {
      pool.parallelFor(10, 3, [&](std::size_t begin, std::size_t end) {
        inner.fetch_add(static_cast<int>(end - begin));
      });
    });
    EXPECT_EQ(inner.load(), 40);
  }
}

}  // namespace
}  // namespace bulgekit
