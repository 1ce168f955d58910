// The binding's phases (internal), one file each, as bindMesh runs them
// (deformer_bind.cpp): the joints' set-up (deformer_joints.cpp), the field
// at a vertex (deformer_field.cpp), the scan and sort of the vertices
// (deformer_sort.cpp), the triangle walks for the normals
// (deformer_triangles.h), and the stores and pieces (deformer_pieces.cpp).
// The math is docs/deformer.md's "Binding".
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "bulgekit/deformer.h"
#include "bulgekit/profile.h"
#include "deformer_internal.h"
#include "linear_algebra.h"

namespace bulgekit::detail {

inline constexpr double kDegrees = 180.0 / std::numbers::pi;
// A vertex's state while one field is bound: it has a position delta (its
// weight on the joint is positive), and it is a corner of a triangle that
// moves, so it has a normal delta.
inline constexpr std::uint8_t kMoves = 1;
inline constexpr std::uint8_t kTurns = 2;

inline void forChunks(ThreadPool* pool, std::size_t count, std::size_t grain, RangeFunctionRef fn) {
  if (pool != nullptr) {
    pool->parallelFor(count, grain, fn);
    return;
  }
  grain = std::max<std::size_t>(grain, 1);
  for (std::size_t begin = 0; begin < count; begin += grain)
    fn(begin, std::min(count, begin + grain));
}

inline Diagnostic error(std::string message, std::optional<std::int32_t> code = std::nullopt,
                        std::optional<std::string> bulge = std::nullopt) {
  Diagnostic d;
  d.severity = Severity::kError;
  d.message = std::move(message);
  d.code = code;
  d.bulge = std::move(bulge);
  return d;
}

inline std::string quoted(const std::string& name) {
  return "'" + name + "'";
}

inline Vec3 load3(const float* at) {
  return {at[0], at[1], at[2]};
}
inline void store3(float* at, const Vec3& v) {
  for (int c = 0; c < 3; ++c) at[c] = static_cast<float>(v[c]);
}
// The same for a vector of the blocked arrays (at = array + vectorAt(i)):
// x, y and z kBlock floats apart.
inline Vec3 loadBlocked(const float* at) {
  return {at[0], at[kBlock], at[2 * kBlock]};
}
inline void storeBlocked(float* at, const Vec3& v) {
  for (std::size_t c = 0; c < 3; ++c) at[c * kBlock] = static_cast<float>(v[c]);
}

// --- joints (deformer_joints.cpp)

// A joint's bind pose (the inverse of its inverse bind matrix), when it has one.
struct JointPose {
  bool valid = false;
  Vec3 position{};
  Vec3 x_axis{};
  Vec3 z_axis{};
};

[[nodiscard]] JointPose bindPose(const RigJoint& joint);

// Everything a field needs to be evaluated at a vertex.
struct FieldSetup {
  BulgeField field;
  CompiledDefinition definition;
};

// The bulge of joint `j` resolved against the skeleton and catalogue, or the
// error that keeps it out. `poses` holds every joint's bind pose.
[[nodiscard]] std::variant<FieldSetup, Diagnostic> setupField(const Skeleton& skeleton,
                                                              const std::vector<JointPose>& poses,
                                                              const Catalogue& catalogue, int j);

// --- the field (deformer_field.cpp)

// A field at one vertex: the displacement at A = 1 and its parts.
struct FieldValue {
  Vec3 delta{};
  double outward = 0;  // β, the length along d / ρ (0 on the axis)
  double rho = 0;      // ρ
};

// The field's displacement at A = 1 for a vertex with weight `w` on its joint.
[[nodiscard]] FieldValue evaluateField(const FieldSetup& setup, const Vec3& vertex, double w);

// Whether the compact form (β, γ) reproduces the delta within a few times
// the rounding the frame's float skinning makes at this vertex anyway. With
// β = out/ρ and γ = along − β · t, evaluating β · (v − J) + γ · a in floats
// errs by about ε · |out| · (|v| + |J|) / ρ, against ε · (|v| + L) for the
// skinning: only vertices very near the axis (but not on it) fail.
inline bool compactEnough(const FieldValue& value, const Vec3& vertex, double origin_size,
                          double length) {
  if (value.outward == 0) return true;
  const double size = norm(vertex);
  return std::abs(value.outward) * (size + origin_size) <= 4 * value.rho * (size + length);
}

// --- the vertices' scan and sort (deformer_sort.cpp)

// What one pass over every vertex's slots finds: the joint each vertex weighs
// on most and how many vertices of each chunk weigh most on each joint (for
// the internal order), whether it names a bulged joint in any slot, and
// whether any slot weighs on a joint the skeleton lacks. One pass instead of
// three (the mesh check, the sort and each field's search for its vertices),
// because on a million-vertex mesh each pass over the 24 bytes of slots per
// vertex costs several milliseconds.
struct VertexScan {
  std::size_t sort_joints = 1;  // joints the sort counts: the skeleton's, at least 1
  Buffer<std::uint16_t> dominant;
  std::vector<std::uint32_t> counts;  // chunk c, joint j at c · sort_joints + j
  // Non-zero where some slot names a bulged joint: a superset of the vertices
  // any field moves (a field's weight sums its joint's slots, so a vertex
  // that names none of them has weight 0 on all), so the fields' passes only
  // evaluate these.
  Buffer<std::uint8_t> bulged;
  bool stray = false;
};

// The scan, over every vertex; `is_bulged` is indexed by any slot's joint.
[[nodiscard]] VertexScan scanVertices(const SkinnedMeshView& mesh, std::size_t joint_count,
                                      const std::vector<std::uint8_t>& is_bulged, ThreadPool* pool);

// Fills data's order, positions, normals, joints and weights in internal
// order. `rest_normal_sums` (original order, 3 per vertex) gives the normals
// of a mesh that has none; null gives zero normals.
void sortVertices(const SkinnedMeshView& mesh, const VertexScan& scan, std::size_t joint_count,
                  const float* rest_normal_sums, ThreadPool* pool, BoundData& data);

// --- stores and pieces (deformer_pieces.cpp)

// Maximal stretches of internal order over which `flag` (original order) is
// non-zero, merging stretches close together.
[[nodiscard]] std::vector<FieldRange> flaggedRanges(const Buffer<std::uint32_t>& order,
                                                    const std::uint8_t* flag);

// Copies the ranges of a field (original order) into its store. A
// compact store keeps (β, γ) per vertex, found back from the delta Δ:
// α = Δ · a along the bone, the rest outward along d = e − (e · a) a
// (e = v − J), β = that / |d| and γ = α − β (e · a), so that
// Δ = β e + γ a. `positions` and `normals` are read only where `state` has
// kMoves and kTurns: elsewhere the delta is zero, which is all a range's gaps
// hold, so the scratch arrays of a binding without dense fields need not be
// cleared over the whole mesh. A zero delta goes through the same formula (β
// can come out as −0), so the bits are those of a cleared array.
void storeField(const Buffer<std::uint32_t>& order, std::vector<FieldRange> ranges,
                const float* positions, const float* normals, const std::uint8_t* state,
                const SkinnedMeshView& mesh, const BulgeField& field, ThreadPool* pool,
                FieldStore& store);

// Splits internal order into pieces over which the original order is
// consecutive and the set of stored fields is constant.
void buildPieces(BoundData& data);

}  // namespace bulgekit::detail
