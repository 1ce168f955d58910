// bulgekit/deformer.h: muscle bulges on a skinned mesh (docs/deformer.md).
//
// Three steps, in the manner of ozz-animation's offline builders and runtime
// jobs:
//
//   1. bindMesh, once per mesh and catalogue: finds each bulged joint's bone,
//      evaluates its bulge at every vertex it weighs on, and keeps the result as
//      one vector field per bulged joint (the displacement at amount A = 1).
//   2. computeAmounts, once per pose: each bulged joint's bend and amount A.
//   3. deformFrame, once per frame: linear blend skinning of v + Σ A·field.
//      It allocates nothing, calls no libm function per vertex, runs on a
//      persistent ThreadPool and picks SIMD code for the CPU at run time.
//
// The fields are also what a bake writes as glTF morph targets (positions and
// normals), with A as the animated morph weights: see BulgeField.
// The math as implemented and the data layout are in docs/deformer.md.
//
// Nothing here reads files or knows glTF, and nothing throws (but
// std::bad_alloc when memory runs out, as any container would).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "bulgekit/catalogue.h"
#include "bulgekit/diagnostic.h"
#include "bulgekit/rig.h"
#include "bulgekit/thread_pool.h"

namespace bulgekit {

using Vec3 = std::array<double, 3>;

// One bulged joint, bound: its bone in the bind pose, how its amount is
// driven, and its displacement field at A = 1 (before bulge_factor and the
// bend are applied). Fields are in mesh units, in bind space.
struct BulgeField {
  int joint = -1;          // index into Skeleton::joints of the bulged joint J
  int child = -1;          // its first child C: the bone runs from J (p = 0) to C (p = 1)
  int driver = -1;         // the joint whose bend drives the bulge
  int driver_parent = -1;  // the driver's parent joint, or -1
  bool driver_has_child = false;
  Vec3 driver_axis{};            // unit bind-space axis of the driver's bone, when it has a child
  std::int32_t code = 0;         // the definition's code
  double factor = 1.0;           // bulge_factor
  double angle = 90.0;           // bulge_angle, degrees; 0 = always full
  bool mirror = false;           // bulge_mirror
  double length = 0;             // L, the bone's length
  Vec3 origin{};                 // J's position
  Vec3 axis{};                   // a, unit, from J toward C
  Vec3 reference{};              // n, unit, perpendicular to a: where θ = 0
  Vec3 binormal{};               // b = a × n: where θ = 90
  std::size_t vertex_count = 0;  // vertices that weigh on J: those the field moves
  float max_delta = 0;           // the largest |position delta|
  // Dense, in the mesh's original vertex order, 3 floats per vertex; empty
  // when BindOptions::dense_fields is off. The normal deltas are the change of
  // the area-weighted vertex normals when the whole field is applied (see
  // docs/deformer.md); they are added to the mesh's normals. Editing these
  // vectors does not change what deformFrame computes.
  std::vector<float> position_deltas;
  std::vector<float> normal_deltas;
};

// What a frame reads of a bound mesh, in the deformer's own layout; opaque.
struct BoundData;

// A mesh ready to be deformed. Move-only. Each frame reads it only; the one
// piece of state it holds for frames is a scratch buffer (see deformFrame).
struct BoundMesh {
  std::size_t vertex_count = 0;
  std::size_t joint_count = 0;  // a Pose must hold at least this many matrices
  int influences = 4;
  // One per bulged joint that could be bound, in skeleton order. A deformFrame
  // amount is given per entry, in this order. `factor`, `angle`, `driver*`
  // may be changed after binding: computeAmounts reads them.
  std::vector<BulgeField> fields;

  BoundMesh();
  ~BoundMesh();
  BoundMesh(BoundMesh&&) noexcept;
  BoundMesh& operator=(BoundMesh&&) noexcept;

  // True when the mesh was bound and can be deformed.
  [[nodiscard]] bool valid() const { return data_ != nullptr; }

 private:
  friend struct BoundMeshAccess;     // the deformer's own files (src/deformer_internal.h)
  std::unique_ptr<BoundData> data_;  // null when binding failed
};

struct BindOptions {
  ThreadPool* pool = nullptr;  // threads for the per-vertex work; nullptr = the caller alone
  // Fill BulgeField::position_deltas and normal_deltas (what a bake writes);
  // frames do not need them, and they cost 24 bytes per vertex per field.
  bool dense_fields = true;
};

struct BindResult {
  BoundMesh bound;
  std::vector<Diagnostic> diagnostics;  // line 0: they are not about a place in a text
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// Binds `mesh` to `skeleton`, evaluating the bulge of every joint that has
// bulge attributes with the definitions of `catalogue`. The mesh is read in
// place (a SkinnedMesh, or a SkinnedMeshView of arrays owned elsewhere); the
// BoundMesh copies what it needs and keeps no reference to it.
//
// A joint whose bulge cannot be bound is an error diagnostic naming the joint
// (and the code where it matters), and the joint is left out of `fields`; the
// other joints are bound all the same. The faults: a bulged joint with no child
// joint, a code the catalogue lacks, a driver name that is not a joint of the
// skeleton, a bone of zero length, a joint whose inverse bind matrix is singular.
// A bulged joint that no vertex weighs on is a warning. A mesh that is not well
// formed (array sizes that disagree, influences other than 4 or 8, a triangle
// index out of range, a non-zero weight on a joint the skeleton lacks) is an
// error and gives an invalid BoundMesh. The mesh's normals are the base the normal deltas are
// added to; when it has none, area-weighted vertex normals are computed.
[[nodiscard]] BindResult bindMesh(const Skeleton& skeleton, const SkinnedMeshView& mesh,
                                  const Catalogue& catalogue, const BindOptions& options = {});

// The bend of one bulged joint and the amount it gives.
struct BulgeAmount {
  double bend = 0;    // φ, degrees, in [0, 180]
  double amount = 0;  // A
  bool operator==(const BulgeAmount&) const = default;
};

// A = factor · clamp(φ / angle, 0, 1), and A = factor when angle is 0.
[[nodiscard]] double bulgeAmount(double bend_degrees, double factor, double angle_degrees);

// φ for `field` at `pose`: the angle through which the driver's rotation
// relative to its parent (Q, the linear part of inverse(S_parent) · S_driver,
// S the skinning matrices, S_parent = identity without a parent) swings the
// driver's bone axis; where the driver has no child, the whole angle of Q
// made orthonormal. 0 in the bind pose. `pose` must hold the driver's matrix
// (and its parent's); otherwise the result is 0.
[[nodiscard]] double bendAngle(const BulgeField& field, const Pose& pose);

// The bend and amount of every field, in the order of bound.fields. Allocates
// the result; see the span overload for a frame loop.
[[nodiscard]] std::vector<BulgeAmount> computeAmounts(const BoundMesh& bound, const Pose& pose);

// Writes A of every field into `amounts` (one per field, in order) without
// allocating. Returns false, writing nothing, when `amounts` has the wrong size.
[[nodiscard]] bool computeAmounts(const BoundMesh& bound, const Pose& pose,
                                  std::span<float> amounts);

// Per-frame scratch (the pose's matrices in the kernels' format). Sized on
// first use, then reused: keep one per thread that calls deformFrame.
class FrameScratch {
 public:
  FrameScratch();
  ~FrameScratch();
  FrameScratch(FrameScratch&&) noexcept;
  FrameScratch& operator=(FrameScratch&&) noexcept;

  // The palette for `joints` joints: 16 floats each, 64-byte aligned.
  [[nodiscard]] float* palette(std::size_t joints);

 private:
  std::vector<float> storage_;
};

// Deforms one frame: for every vertex, linear blend skinning of
// v + Σ amounts[f] · field_f(v), written to `positions_out` (3 floats per
// vertex, the mesh's original vertex order). When `normals_out` is not empty,
// also the normals: the linear part of the blended matrix applied to
// n + Σ amounts[f] · normal_field_f(v), renormalised (a zero normal stays zero).
// Skinning matrices are read as affine: their bottom row is ignored.
//
// Requires pose.skinning.size() >= bound.joint_count, amounts.size() ==
// bound.fields.size(), positions_out.size() == 3 · vertex_count and
// normals_out empty or of the same size; otherwise returns false and writes
// nothing. Allocates nothing once `scratch` has been used with this mesh;
// threads: all of `pool`'s.
[[nodiscard]] bool deformFrame(const BoundMesh& bound, const Pose& pose,
                               std::span<const float> amounts, std::span<float> positions_out,
                               std::span<float> normals_out, ThreadPool& pool,
                               FrameScratch& scratch);

// The same with the scratch held by `bound` itself: one frame at a time per
// BoundMesh (use the overload above to deform one mesh from several threads).
[[nodiscard]] bool deformFrame(const BoundMesh& bound, const Pose& pose,
                               std::span<const float> amounts, std::span<float> positions_out,
                               std::span<float> normals_out, ThreadPool& pool);

// deformFrame computes in floats and does not check its result: an extreme
// keypoint (x = 1.797e308) gives infinities. Every caller that hands a frame
// on refuses one that holds a NaN or an infinity, with this message after the
// mesh's name (`bulge deform`, `bulge bake`, the editor's preview).
inline constexpr std::string_view kNonFiniteResultMessage = "NaN or infinity in the result";

// Whether every value is finite: the check behind kNonFiniteResultMessage.
[[nodiscard]] bool allFinite(std::span<const float> values);

// The frame's kernel tier, chosen at run time (kAuto) or by the caller (for
// tests and benchmarks that compare the tiers): docs/deformer.md, "Data layout".
enum class Kernel { kAuto, kScalar, kAvx2, kAvx512 };

// Whether this CPU (and build) can run `kernel`; kAuto and kScalar always can.
[[nodiscard]] bool kernelAvailable(Kernel kernel);
// What kAuto runs on this CPU.
[[nodiscard]] Kernel autoKernel();

// deformFrame with a chosen kernel; false also when it is not available.
[[nodiscard]] bool deformFrameWith(Kernel kernel, const BoundMesh& bound, const Pose& pose,
                                   std::span<const float> amounts, std::span<float> positions_out,
                                   std::span<float> normals_out, ThreadPool& pool,
                                   FrameScratch& scratch);

}  // namespace bulgekit
