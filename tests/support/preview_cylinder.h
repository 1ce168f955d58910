// The 100k-vertex rig of the editor's preview figure (docs/performance.md): shared by
// server_test's PreviewEngine test and bench/preview_bench.cpp, so that the
// test and the benchmark measure the same thing. Header-only.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <optional>

#include "bulgekit/server.h"

namespace bulgekit::testing {

// A cylinder of radius 0.1 along x from 0 to 2, 400 rings of 250 vertices,
// over a bone from "upper" (x = 0, bulged with code 9) to "lower" (x = 1);
// weights blend from upper to lower between x = 0.8 and 1.2.
inline constexpr int kCylinderAround = 250;
inline constexpr int kCylinderAlong = 400;  // 100k vertices

inline PreviewMesh previewCylinder() {
  PreviewMesh subject;
  subject.name = "cylinder";
  RigJoint upper{"upper", -1, {1}, kIdentity, BulgeAttributes{9, 1.0, 90.0, false, {}}};
  RigJoint lower{"lower", 0, {}, kIdentity, std::nullopt};
  lower.inverse_bind[12] = -1.0;  // the lower joint stands at x = 1
  subject.skeleton.joints = {upper, lower};
  for (int j = 0; j < kCylinderAlong; ++j) {
    const double x = 2.0 * j / (kCylinderAlong - 1);
    const auto w = static_cast<float>(std::clamp((x - 0.8) / 0.4, 0.0, 1.0));
    for (int i = 0; i < kCylinderAround; ++i) {
      const double a = 2 * std::numbers::pi * i / kCylinderAround;
      subject.mesh.positions.insert(subject.mesh.positions.end(),
                                    {static_cast<float>(x), static_cast<float>(0.1 * std::cos(a)),
                                     static_cast<float>(0.1 * std::sin(a))});
      subject.mesh.normals.insert(
          subject.mesh.normals.end(),
          {0.0f, static_cast<float>(std::cos(a)), static_cast<float>(std::sin(a))});
      subject.mesh.joints.insert(subject.mesh.joints.end(), {0, 1, 0, 0});
      subject.mesh.weights.insert(subject.mesh.weights.end(), {1 - w, w, 0, 0});
    }
  }
  for (int j = 0; j + 1 < kCylinderAlong; ++j) {
    for (int i = 0; i < kCylinderAround; ++i) {
      const auto a = static_cast<std::uint32_t>(j * kCylinderAround + i);
      const auto b = static_cast<std::uint32_t>(j * kCylinderAround + (i + 1) % kCylinderAround);
      subject.mesh.indices.insert(
          subject.mesh.indices.end(),
          {a, b, a + kCylinderAround, b, b + kCylinderAround, a + kCylinderAround});
    }
  }
  return subject;
}

}  // namespace bulgekit::testing
