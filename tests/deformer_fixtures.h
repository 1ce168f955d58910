// Rigs and meshes built in code for the deformer's tests: bones with known
// frames, cylinders around them, poses with known bends.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "../src/linear_algebra.h"
#include "bulgekit/catalogue.h"
#include "bulgekit/deformer.h"
#include "bulgekit/rig.h"
#include "tube_triangles.h"

namespace bulgekit::fixtures {

// The tests' formulas read as maths; the arithmetic is the library's toolbox.
inline Vec3 operator+(const Vec3& a, const Vec3& b) {
  return add(a, b);
}
inline Vec3 operator-(const Vec3& a, const Vec3& b) {
  return sub(a, b);
}
inline Vec3 operator*(double s, const Vec3& a) {
  return scale(a, s);
}
inline double length(const Vec3& a) {
  return norm(a);
}
inline Vec3 normalized(const Vec3& a) {
  return unit(a);
}

// The inverse of a rotation plus translation.
inline Mat4 inverseRigid(const Mat4& m) {
  Mat4 inverse = kIdentity;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) inverse[c * 4 + r] = m[r * 4 + c];
  }
  for (int r = 0; r < 3; ++r) {
    double t = 0;
    for (int c = 0; c < 3; ++c) t += inverse[c * 4 + r] * m[12 + c];
    inverse[12 + r] = -t;
  }
  return inverse;
}

// A rotation by `degrees` about `axis` through `center`.
inline Mat4 rotationAbout(const Vec3& axis, double degrees, const Vec3& center = {0, 0, 0}) {
  return bulgekit::rotationAbout(center, normalized(axis), degrees * std::numbers::pi / 180);
}

// A joint's bind pose: where it sits and its local axes (orthonormal).
struct JointFrame {
  Vec3 origin{};
  Vec3 x{1, 0, 0};
  Vec3 y{0, 1, 0};
  Vec3 z{0, 0, 1};
};

// Joints 0..n-1, each the parent of the next, with inverse bind matrices from
// `frames` and names "j0", "j1", ...
inline Skeleton chain(const std::vector<JointFrame>& frames) {
  Skeleton skeleton;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    RigJoint joint;
    // Not "j" + std::to_string(i): GCC 12 warns falsely (-Wrestrict) on that.
    joint.name = std::to_string(i).insert(0, 1, 'j');
    joint.parent = static_cast<int>(i) - 1;
    if (i + 1 < frames.size()) joint.children = {static_cast<int>(i) + 1};
    const JointFrame& f = frames[i];
    joint.inverse_bind = inverseRigid(fromColumns(f.x, f.y, f.z, f.origin));
    skeleton.joints.push_back(joint);
  }
  return skeleton;
}

// The frames of a straight chain of `count` joints, `spacing` apart along
// `axis` from `origin`, every joint with local +Y along the bone and local +Z
// along `z` (made perpendicular to the bone).
inline std::vector<JointFrame> straightFrames(int count, const Vec3& origin, const Vec3& axis,
                                              const Vec3& z, double spacing) {
  const Vec3 y = normalized(axis);
  const Vec3 zz = normalized(z - dot(z, y) * y);
  const Vec3 x = cross(y, zz);
  std::vector<JointFrame> frames;
  for (int i = 0; i < count; ++i) frames.push_back({origin + (spacing * i) * y, x, y, zz});
  return frames;
}

struct Cylinder {
  Vec3 origin{};            // bone start
  Vec3 axis{0, 1, 0};       // unit
  Vec3 reference{0, 0, 1};  // unit, perpendicular to axis: where the ring angle is 0
  double bone_length = 1;
  double radius = 0.25;
  std::vector<double> rings;  // p of each ring
  int segments = 16;  // vertices per ring, the first at angle 0, counter-clockwise about axis
  int joint = 0;      // every vertex weighs 1 on this joint
};

inline Vec3 ringPoint(const Cylinder& c, double p, double degrees) {
  const double angle = degrees * std::numbers::pi / 180;
  const Vec3 b = cross(c.axis, c.reference);
  return c.origin + (p * c.bone_length) * c.axis +
         c.radius * (std::cos(angle) * c.reference + std::sin(angle) * b);
}

// A tube of rings (vertex r * segments + s is ring r, segment s) with
// outward normals and indexed triangles between neighbouring rings.
inline SkinnedMesh cylinderMesh(const Cylinder& c) {
  SkinnedMesh mesh;
  const Vec3 b = cross(c.axis, c.reference);
  for (double p : c.rings) {
    for (int s = 0; s < c.segments; ++s) {
      const double degrees = 360.0 * s / c.segments;
      const Vec3 v = ringPoint(c, p, degrees);
      const double angle = degrees * std::numbers::pi / 180;
      const Vec3 n = std::cos(angle) * c.reference + std::sin(angle) * b;
      for (int k = 0; k < 3; ++k) {
        mesh.positions.push_back(static_cast<float>(v[k]));
        mesh.normals.push_back(static_cast<float>(n[k]));
      }
      mesh.joints.insert(mesh.joints.end(), {static_cast<std::uint16_t>(c.joint), 0, 0, 0});
      mesh.weights.insert(mesh.weights.end(), {1.0f, 0.0f, 0.0f, 0.0f});
    }
  }
  appendTubeTriangles(mesh.indices, static_cast<std::uint32_t>(c.rings.size()),
                      static_cast<std::uint32_t>(c.segments));
  return mesh;
}

inline Vec3 vertex(const std::vector<float>& xyz, std::size_t v) {
  return {xyz[3 * v], xyz[3 * v + 1], xyz[3 * v + 2]};
}

inline Section section(int angle, std::vector<Keypoint> keypoints) {
  return Section{angle, std::move(keypoints)};
}

inline Catalogue catalogueOf(std::vector<Definition> definitions) {
  Catalogue catalogue;
  catalogue.definitions = std::move(definitions);
  return catalogue;
}

// The identity pose for `joints` joints.
inline Pose bindPose(std::size_t joints) {
  return Pose{std::vector<Mat4>(joints, kIdentity)};
}

// A mesh of `vertices` random points around a chain of `joints` joints
// `spacing` apart along +Y, `influences` random influences each on nearby
// joints (weights summing to 1, some slots unused), random normals,
// non-indexed triangles. Unless `sorted`, the vertex order is random, so
// internal (bone-sorted) and original order differ everywhere. With
// `banded`, every vertex weighs on the joints before, at and after its own
// (so long runs of vertices share their joints) instead of random ones.
inline SkinnedMesh randomChainMesh(std::size_t vertices, int joints, int influences,
                                   std::uint32_t seed, bool sorted = false, double spacing = 0.25,
                                   bool banded = false) {
  std::mt19937 random(seed);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f);
  std::uniform_real_distribution<float> along(0.0f, static_cast<float>(joints));
  SkinnedMesh mesh;
  mesh.influences = influences;
  for (std::size_t v = 0; v < vertices; ++v) {
    const float y =
        sorted ? static_cast<float>(joints) * static_cast<float>(v) / static_cast<float>(vertices)
               : along(random);
    // Banded meshes keep away from the bones' axis (so that their fields
    // are stored compact); the others come near it too (so that some are not).
    const float angle = 3.14159265f * unit(random);
    const float radius = banded ? 0.075f + 0.025f * unit(random) : 0.1f * std::abs(unit(random));
    mesh.positions.insert(
        mesh.positions.end(),
        {radius * std::cos(angle), static_cast<float>(y * spacing), radius * std::sin(angle)});
    Vec3 n = {unit(random), unit(random), unit(random)};
    if (length(n) < 1e-3) n = {1, 0, 0};
    n = normalized(n);
    mesh.normals.insert(mesh.normals.end(), {static_cast<float>(n[0]), static_cast<float>(n[1]),
                                             static_cast<float>(n[2])});
    const int home = std::min(joints - 1, static_cast<int>(y));
    float total = 0;
    std::vector<float> w(static_cast<std::size_t>(influences));
    for (int s = 0; s < influences; ++s) {
      const int offset = banded ? s - 1 : static_cast<int>(random() % 5) - 2;
      const int joint = std::clamp(home + offset, 0, joints - 1);
      mesh.joints.push_back(static_cast<std::uint16_t>(joint));
      // Some slots unused (weight 0), as exporters write them.
      w[static_cast<std::size_t>(s)] =
          (s > 0 && !banded && random() % 4 == 0) ? 0.0f : 0.1f + (unit(random) + 1);
      total += w[static_cast<std::size_t>(s)];
    }
    for (float x : w) mesh.weights.push_back(x / total);
  }
  return mesh;
}

}  // namespace bulgekit::fixtures
