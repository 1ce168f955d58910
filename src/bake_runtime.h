// The bake's runtime record: what a runtime needs to compute each bulge
// target's weight from the live skeleton (docs/runtime.md), written as
// `mesh.extras.bulgekit` beside the morph targets the bake adds.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>

#include "bulgekit/catalogue.h"
#include "bulgekit/deformer.h"
#include "bulgekit/diagnostic.h"
#include "bulgekit/scene.h"

namespace bulgekit {

// Version of the record's schema (docs/runtime.md).
inline constexpr int kRuntimeRecordVersion = 1;

// One bulge target as docs/runtime.md describes it; node indices are glTF nodes.
struct RuntimeTarget {
  int target = -1;  // index into the mesh's morph targets
  std::string name;
  std::int32_t code = 0;
  std::string definition;
  int joint = -1;
  int driver = -1;
  int driver_parent = -1;  // -1: null
  int skin = -1;
  Mat4 driver_inverse_bind = kIdentity;
  std::optional<Mat4> parent_inverse_bind;
  std::optional<Vec3> axis;  // nullopt: whole-angle mode
  double factor = 1.0;
  double angle = 90.0;
  double scale = 1.0;
};

// The record of `field`, bound on skinned primitive `primitive` of `document`,
// written as morph target `target` called `name` whose weight is A · `scale`.
// The driver, its parent and its axis are the ones the binding found.
[[nodiscard]] RuntimeTarget runtimeTarget(const SceneDocument& document, const Catalogue& catalogue,
                                          const SkinnedPrimitive& primitive,
                                          const BulgeField& field, int target, std::string name,
                                          double scale);

// Sets `mesh.extras.bulgekit` of glTF mesh `mesh` to version 1 with `targets`
// appended to the targets a record already there holds (other extras are kept).
// An error names the mesh when it does not exist.
[[nodiscard]] Status writeRuntimeRecord(SceneDocument& document, int mesh,
                                        std::span<const RuntimeTarget> targets);

}  // namespace bulgekit
