// The triangle walks' out-of-line parts (deformer_triangles.h).
#include "deformer_triangles.h"

#include <algorithm>
#include <limits>

namespace bulgekit::detail {

namespace {

// Prefix counts of the 64-vertex blocks with a vertex whose flags have any
// of `bits`: block b has one when at[b + 1] > at[b].
std::vector<std::uint32_t> flaggedBlocks(const std::uint8_t* flags, std::size_t n,
                                         std::uint8_t bits) {
  const std::size_t blocks = (n + 63) / 64;
  std::vector<std::uint32_t> at(blocks + 1, 0);
  for (std::size_t b = 0; b < blocks; ++b) {
    std::uint8_t any = 0;
    for (std::size_t v = 64 * b; v < std::min(n, 64 * b + 64); ++v) any |= flags[v];
    at[b + 1] = at[b] + ((any & bits) != 0 ? 1 : 0);
  }
  return at;
}

}  // namespace

// The lowest and highest of `count` indices. Baseline x86-64 has no unsigned
// 32-bit min and max (SSE4.1 added them) and emulates each in several
// instructions; this pass reads every index of the mesh, so it gets an AVX2
// clone, picked at run time like the frame's kernels.
#if defined(__x86_64__)
#define BULGEKIT_INDEX_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define BULGEKIT_INDEX_CLONES
#endif
BULGEKIT_INDEX_CLONES Stretch indexBounds(const std::uint32_t* indices, std::size_t count) {
  std::uint32_t low = std::numeric_limits<std::uint32_t>::max();
  std::uint32_t high = 0;
  for (std::size_t i = 0; i < count; ++i) {
    low = std::min(low, indices[i]);
    high = std::max(high, indices[i]);
  }
  return {low, high};
}

std::vector<std::uint32_t> flaggedTriangles(const SkinnedMeshView& mesh,
                                            const std::vector<Stretch>& stretches,
                                            const std::uint8_t* flags, std::uint8_t bits,
                                            ThreadPool* pool) {
  const std::size_t triangles = triangleCount(mesh);
  const std::vector<std::uint32_t> blocks = flaggedBlocks(flags, mesh.vertexCount(), bits);
  std::vector<std::vector<std::uint32_t>> found(stretches.size());
  forChunks(pool, stretches.size(), 8, [&](std::size_t first, std::size_t last) {
    for (std::size_t k = first; k < last; ++k) {
      if (blocks[stretches[k].high / 64 + 1] == blocks[stretches[k].low / 64]) continue;
      std::vector<std::uint32_t>& out = found[k];
      const std::size_t end = std::min(triangles, (k + 1) * kStretch);
      for (std::size_t t = k * kStretch; t < end; ++t) {
        const auto [a, b, c] = corners(mesh, t);
        if ((flags[a] | flags[b] | flags[c]) & bits) out.push_back(static_cast<std::uint32_t>(t));
      }
    }
  });
  std::size_t total = 0;
  for (const auto& part : found) total += part.size();
  std::vector<std::uint32_t> list;
  list.reserve(total);
  for (const auto& part : found) list.insert(list.end(), part.begin(), part.end());
  return list;
}

}  // namespace bulgekit::detail
