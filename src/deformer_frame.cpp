// The frame (docs/deformer.md, "The frame"): the pose's palette, the pieces
// handed to the threads and to the kernel (deformer_kernels*.cpp), and the
// plain reference the kernels are checked against.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "deformer_bind.h"

namespace bulgekit {

BoundMesh::BoundMesh() = default;
BoundMesh::~BoundMesh() = default;
BoundMesh::BoundMesh(BoundMesh&&) noexcept = default;
BoundMesh& BoundMesh::operator=(BoundMesh&&) noexcept = default;

FrameScratch::FrameScratch() = default;
FrameScratch::~FrameScratch() = default;
FrameScratch::FrameScratch(FrameScratch&&) noexcept = default;
FrameScratch& FrameScratch::operator=(FrameScratch&&) noexcept = default;

float* FrameScratch::palette(std::size_t joints) {
  const std::size_t needed = 16 * joints + 16;
  if (storage_.size() < needed) storage_.resize(needed);
  const auto address = reinterpret_cast<std::uintptr_t>(storage_.data());
  const std::size_t skip = ((64 - address % 64) % 64) / sizeof(float);
  return storage_.data() + skip;
}

namespace detail {

FrameLayout frameLayout(const BoundMesh& bound) {
  FrameLayout layout;
  if (!bound.valid()) return layout;
  const BoundData& data = BoundMeshAccess::data(bound);
  layout.vertex_count = data.vertex_count;
  layout.joint_count = bound.joint_count;
  layout.influences = data.influences;
  layout.positions = data.positions.data();
  layout.normals = data.normals.data();
  layout.joints = data.joints.data();
  layout.weights = data.weights.data();
  layout.order = data.order.data();
  layout.field_floats = data.field_floats;
  layout.pieces = data.pieces;
  layout.field_refs = data.refs;
  return layout;
}

namespace {

bool frameArgumentsFit(const BoundMesh& bound, const Pose& pose, std::span<const float> amounts,
                       std::span<float> positions_out, std::span<float> normals_out) {
  return bound.valid() && pose.skinning.size() >= bound.joint_count &&
         amounts.size() == bound.fields.size() && positions_out.size() == 3 * bound.vertex_count &&
         (normals_out.empty() || normals_out.size() == 3 * bound.vertex_count);
}

}  // namespace

bool deformFrameReference(const BoundMesh& bound, const Pose& pose, std::span<const float> amounts,
                          std::span<float> positions_out, std::span<float> normals_out) {
  if (!frameArgumentsFit(bound, pose, amounts, positions_out, normals_out)) return false;
  const BoundData& data = BoundMeshAccess::data(bound);
  const auto influences = static_cast<std::size_t>(data.influences);
  // Each field's ranges are sorted; walk them alongside the vertices.
  std::vector<std::size_t> cursor(data.fields.size(), 0);
  for (std::size_t i = 0; i < data.vertex_count; ++i) {
    const Vec3 rest = loadBlocked(&data.positions[vectorAt(i)]);
    Vec3 x = rest;
    Vec3 normal = loadBlocked(&data.normals[vectorAt(i)]);
    for (std::size_t f = 0; f < data.fields.size(); ++f) {
      const FieldStore& store = data.fields[f];
      std::size_t& r = cursor[f];
      while (r < store.ranges.size() && store.ranges[r].end <= i) ++r;
      if (r >= store.ranges.size() || store.ranges[r].begin > i) continue;
      const std::size_t vertex = store.ranges[r].offset + (i - store.ranges[r].begin);
      Vec3 delta;
      if (store.compact) {
        const Vec3 axis = {store.axis[0], store.axis[1], store.axis[2]};
        const Vec3 e = sub(rest, {store.origin[0], store.origin[1], store.origin[2]});
        delta = add(scale(e, store.positions[2 * vertex]),
                    scale(axis, store.positions[2 * vertex + 1]));
      } else {
        delta = load3(&store.positions[3 * vertex]);
      }
      x = add(x, scale(delta, amounts[f]));
      normal = add(normal, scale(load3(&store.normals[3 * vertex]), amounts[f]));
    }
    Vec3 skinned{};
    Vec3 skinned_normal{};
    for (std::size_t s = 0; s < influences; ++s) {
      const double w = data.weights[weightAt(i, influences) + s * kBlock];
      const Mat4& m = pose.skinning[data.joints[i * influences + s]];
      for (std::size_t r = 0; r < 3; ++r) {
        skinned[r] += w * (m[r] * x[0] + m[4 + r] * x[1] + m[8 + r] * x[2] + m[12 + r]);
        skinned_normal[r] += w * (m[r] * normal[0] + m[4 + r] * normal[1] + m[8 + r] * normal[2]);
      }
    }
    const std::size_t o = data.order[i];
    store3(&positions_out[3 * o], skinned);
    if (!normals_out.empty()) store3(&normals_out[3 * o], unit(skinned_normal));
  }
  return true;
}

}  // namespace detail

bool deformFrameWith(Kernel kernel, const BoundMesh& bound, const Pose& pose,
                     std::span<const float> amounts, std::span<float> positions_out,
                     std::span<float> normals_out, ThreadPool& pool, FrameScratch& scratch) {
  if (!detail::frameArgumentsFit(bound, pose, amounts, positions_out, normals_out)) return false;
  if (kernel == Kernel::kAuto) kernel = autoKernel();
  if (!kernelAvailable(kernel)) return false;
  // Unused slots name joint 0, so a skeleton without joints still needs one
  // (zero) matrix for them.
  float* palette = scratch.palette(std::max<std::size_t>(bound.joint_count, 1));
  std::fill_n(palette, 16, 0.0f);
  for (std::size_t j = 0; j < bound.joint_count; ++j) {
    const Mat4& m = pose.skinning[j];
    for (std::size_t e = 0; e < 16; ++e) {
      // The bottom row is left out: it is (0 0 0 1) for an affine skinning matrix.
      palette[16 * j + e] = e % 4 == 3 ? 0.0f : static_cast<float>(m[e]);
    }
  }
  const detail::FrameLayout layout = detail::frameLayout(bound);
  const std::size_t pieces = layout.pieces.size();
  // About 16k vertices per hand-out: few enough to balance two busy threads.
  const std::size_t grain =
      std::max<std::size_t>(1, pieces * 16384 / std::max<std::size_t>(layout.vertex_count, 1));
  float* normals = normals_out.empty() ? nullptr : normals_out.data();
  pool.parallelFor(pieces, grain, [&](std::size_t first, std::size_t last) {
    detail::runKernel(kernel, layout, palette, amounts.data(), first, last, positions_out.data(),
                      normals);
  });
  return true;
}

bool deformFrame(const BoundMesh& bound, const Pose& pose, std::span<const float> amounts,
                 std::span<float> positions_out, std::span<float> normals_out, ThreadPool& pool,
                 FrameScratch& scratch) {
  return deformFrameWith(Kernel::kAuto, bound, pose, amounts, positions_out, normals_out, pool,
                         scratch);
}

bool deformFrame(const BoundMesh& bound, const Pose& pose, std::span<const float> amounts,
                 std::span<float> positions_out, std::span<float> normals_out, ThreadPool& pool) {
  if (!bound.valid()) return false;
  return deformFrame(bound, pose, amounts, positions_out, normals_out, pool,
                     BoundMeshAccess::data(bound).scratch);
}

bool allFinite(std::span<const float> values) {
  return std::all_of(values.begin(), values.end(), [](float v) { return std::isfinite(v); });
}

}  // namespace bulgekit
