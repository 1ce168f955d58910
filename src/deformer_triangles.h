// Triangle walks for the binding's normals (internal): threads own disjoint
// ranges of vertices and each adds only to its own corners, so the sums are
// added in triangle order whatever the thread count, without locks.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <initializer_list>
#include <vector>

#include "deformer_bind.h"

namespace bulgekit::detail {

// Triangles are visited in stretches of kStretch consecutive triangles; a
// stretch's bounds are the lowest and highest index of its corners.
constexpr std::size_t kStretch = 4096;
struct Stretch {
  std::uint32_t low = 0;
  std::uint32_t high = 0;  // inclusive
};

// The lowest and highest of `count` indices.
[[nodiscard]] Stretch indexBounds(const std::uint32_t* indices, std::size_t count);

// Calls fn(a, b, c) for every triangle, by original vertex index.
template <class F>
void forTriangles(const SkinnedMeshView& mesh, std::size_t first, std::size_t last, F&& fn) {
  if (mesh.indices.empty()) {
    for (std::size_t t = first; t < last; ++t) {
      const auto base = static_cast<std::uint32_t>(3 * t);
      fn(base, base + 1, base + 2);
    }
  } else {
    for (std::size_t t = first; t < last; ++t) {
      fn(mesh.indices[3 * t], mesh.indices[3 * t + 1], mesh.indices[3 * t + 2]);
    }
  }
}

inline std::size_t triangleCount(const SkinnedMeshView& mesh) {
  return mesh.indices.empty() ? mesh.vertexCount() / 3 : mesh.indices.size() / 3;
}

// Calls fn(a, b, c, low, high) for every triangle with a corner in
// [low, high), where threads own disjoint ranges [low, high) of the vertices
// and each scans every triangle: fn writes only to corners it owns (see
// addOwned), so no two threads write one vertex and no locks are needed.
template <class Fn>
void forTrianglesByOwner(const SkinnedMeshView& mesh, ThreadPool* pool, Fn&& fn) {
  const std::size_t n = mesh.vertexCount();
  const std::size_t triangles = triangleCount(mesh);
  const std::size_t parts = pool != nullptr ? pool->threadCount() : 1;
  forChunks(pool, parts, 1, [&](std::size_t first_part, std::size_t last_part) {
    for (std::size_t part = first_part; part < last_part; ++part) {
      const auto low = static_cast<std::uint32_t>(n * part / parts);
      const auto high = static_cast<std::uint32_t>(n * (part + 1) / parts);
      forTriangles(mesh, 0, triangles, [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
        const bool mine =
            (a >= low && a < high) || (b >= low && b < high) || (c >= low && c < high);
        if (mine) fn(a, b, c, low, high);
      });
    }
  });
}

// Adds `value` to the sums of the corners in [low, high).
inline void addOwned(float* sums, std::uint32_t low, std::uint32_t high,
                     std::initializer_list<std::uint32_t> corners, const Vec3& value) {
  for (std::uint32_t corner : corners) {
    if (corner < low || corner >= high) continue;
    float* at = sums + 3 * std::size_t{corner};
    for (int k = 0; k < 3; ++k) at[k] += static_cast<float>(value[static_cast<std::size_t>(k)]);
  }
}

// A triangle's corners, by original vertex index.
inline std::array<std::uint32_t, 3> corners(const SkinnedMeshView& mesh, std::size_t t) {
  if (mesh.indices.empty()) {
    const auto base = static_cast<std::uint32_t>(3 * t);
    return {base, base + 1, base + 2};
  }
  return {mesh.indices[3 * t], mesh.indices[3 * t + 1], mesh.indices[3 * t + 2]};
}

// The triangles with a corner whose flags have any of `bits`, ascending.
// These passes were most of a field's normal work: each thread scanned every
// triangle, though most are far from any one bulge. Now a stretch of
// triangles is skipped when no vertex between its bounds is flagged (none of
// its triangles can then have a flagged corner, so the list is unchanged);
// on a mesh whose triangles reference nearby vertices, as modellers' and
// exporters' meshes do, that is all stretches but those around the bulge. A
// stretch that is scanned costs three index loads, three byte loads and a
// well-predicted branch per triangle. Threads take disjoint stretches and
// the stretches' lists are joined in order, so the list is the same for any
// thread count.
[[nodiscard]] std::vector<std::uint32_t> flaggedTriangles(const SkinnedMeshView& mesh,
                                                          const std::vector<Stretch>& stretches,
                                                          const std::uint8_t* flags,
                                                          std::uint8_t bits, ThreadPool* pool);

// Calls fn(a, b, c, low, high) for the listed triangles (ascending) with a
// corner in [low, high), threads owning disjoint vertex ranges, like
// forTrianglesByOwner: each vertex's sums are still added in triangle order
// by one thread, so the bits do not depend on the thread count (nor on where
// the ranges split). The splits are taken at the list's quantiles (the first
// corner of its k-th part's first triangle) rather than at n · k / parts: a
// bulge covers some stretch of the mesh, and even splits of the whole mesh
// would leave one thread most of the work.
template <class Fn>
void forListedByOwner(const SkinnedMeshView& mesh, const std::vector<std::uint32_t>& list,
                      ThreadPool* pool, Fn&& fn) {
  const auto n = static_cast<std::uint32_t>(mesh.vertexCount());
  // Short lists are not worth waking a thread for.
  const std::size_t parts = pool != nullptr && list.size() >= 4096 ? pool->threadCount() : 1;
  std::vector<std::uint32_t> splits(parts + 1, n);
  splits[0] = 0;
  for (std::size_t k = 1; k < parts; ++k) {
    splits[k] = std::clamp(corners(mesh, list[k * list.size() / parts])[0], splits[k - 1], n);
  }
  forChunks(parts > 1 ? pool : nullptr, parts, 1,
            [&](std::size_t first_part, std::size_t last_part) {
              for (std::size_t part = first_part; part < last_part; ++part) {
                const std::uint32_t low = splits[part];
                const std::uint32_t high = splits[part + 1];
                for (std::uint32_t t : list) {
                  const auto [a, b, c] = corners(mesh, t);
                  const bool mine =
                      (a >= low && a < high) || (b >= low && b < high) || (c >= low && c < high);
                  if (mine) fn(a, b, c, low, high);
                }
              }
            });
}

inline Vec3 faceNormal(const float* positions, std::uint32_t a, std::uint32_t b, std::uint32_t c) {
  const Vec3 pa = load3(positions + 3 * std::size_t{a});
  return cross(sub(load3(positions + 3 * std::size_t{b}), pa),
               sub(load3(positions + 3 * std::size_t{c}), pa));
}

// `deltas` is read only where `state` has kMoves (elsewhere the field is
// zero and the array may be unwritten); +0 is added there, as a cleared array
// would add.
inline Vec3 displacedFaceNormal(const float* positions, const float* deltas,
                                const std::uint8_t* state, std::uint32_t a, std::uint32_t b,
                                std::uint32_t c) {
  auto at = [&](std::uint32_t v) {
    const Vec3 delta = state[v] & kMoves ? load3(deltas + 3 * std::size_t{v}) : Vec3{};
    return add(load3(positions + 3 * std::size_t{v}), delta);
  };
  const Vec3 pa = at(a);
  return cross(sub(at(b), pa), sub(at(c), pa));
}

}  // namespace bulgekit::detail
