// The triangles of a tube built ring by ring, shared by the deformer's test fixtures and
// its benchmarks, whose meshes are both such tubes.
#pragma once

#include <cstdint>
#include <vector>

namespace bulgekit::fixtures {

// Appends the triangles between neighbouring rings of a tube of `rings` rings of
// `segments` vertices each (vertex r * segments + s is ring r, segment s), two a quad,
// the last segment joined to the first.
inline void appendTubeTriangles(std::vector<std::uint32_t>& indices, std::uint32_t rings,
                                std::uint32_t segments) {
  for (std::uint32_t r = 0; r + 1 < rings; ++r) {
    for (std::uint32_t s = 0; s < segments; ++s) {
      const std::uint32_t a = r * segments + s;
      const std::uint32_t b = r * segments + (s + 1) % segments;
      indices.insert(indices.end(), {a, b, a + segments, b, b + segments, a + segments});
    }
  }
}

}  // namespace bulgekit::fixtures
