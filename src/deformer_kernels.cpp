// The portable kernel, and the choice of kernel at run time
// (deformer_kernels.h).
#include <cmath>
#include <cstdint>
#include <cstring>

#include "deformer_kernels.h"

namespace bulgekit::detail {
namespace {

// A compact field's delta at rest position v: β · (v − J) + γ · a.
inline void compactDelta(const FieldRef& ref, const float* v, const float* beta_gamma,
                         float* delta) {
  for (int c = 0; c < 3; ++c) {
    delta[c] = beta_gamma[0] * (v[c] - ref.origin[c]) + beta_gamma[1] * ref.axis[c];
  }
}

template <int kInfluences, bool kNormals>
void scalarPieces(const FrameLayout& layout, const float* palette, const float* amounts,
                  std::size_t first, std::size_t last, float* positions_out, float* normals_out) {
  for (std::size_t p = first; p < last; ++p) {
    const Piece& piece = layout.pieces[p];
    const FieldRef* refs = layout.field_refs.data() + piece.refs_begin;
    float* out = positions_out + 3 * std::size_t{piece.out_begin};
    float* nout = kNormals ? normals_out + 3 * std::size_t{piece.out_begin} : nullptr;
    for (std::uint32_t v = piece.begin; v < piece.end; ++v) {
      const std::size_t k = v - piece.begin;
      float x[3];
      float n[3];
      const std::size_t at = vectorAt(v);
      for (std::size_t c = 0; c < 3; ++c) {
        x[c] = layout.positions[at + c * kBlock];
        if constexpr (kNormals) n[c] = layout.normals[at + c * kBlock];
      }
      const float rest[3] = {x[0], x[1], x[2]};
      for (std::uint32_t r = 0; r < piece.refs_count; ++r) {
        const FieldRef& ref = refs[r];
        const float a = amounts[ref.field];
        float delta[3];
        if (ref.compact) {
          compactDelta(ref, rest, ref.positions + 2 * k, delta);
        } else {
          std::memcpy(delta, ref.positions + 3 * k, sizeof delta);
        }
        for (int c = 0; c < 3; ++c) {
          x[c] += a * delta[c];
          if constexpr (kNormals) n[c] += a * ref.normals[3 * k + c];
        }
      }
      float m[16] = {};
      const std::uint16_t* joints = layout.joints + std::size_t{v} * kInfluences;
      const float* weights = layout.weights + weightAt(v, kInfluences);
      for (int s = 0; s < kInfluences; ++s) {
        const float* matrix = palette + 16 * std::size_t{joints[s]};
        const float w = weights[s * kBlock];
        for (int e = 0; e < 16; ++e) m[e] += w * matrix[e];
      }
      for (int r = 0; r < 3; ++r) {
        out[3 * k + r] = m[r] * x[0] + m[4 + r] * x[1] + m[8 + r] * x[2] + m[12 + r];
      }
      if constexpr (kNormals) {
        float q[3];
        for (int r = 0; r < 3; ++r) q[r] = m[r] * n[0] + m[4 + r] * n[1] + m[8 + r] * n[2];
        const float length2 = q[0] * q[0] + q[1] * q[1] + q[2] * q[2];
        const float scale = length2 > 0 ? 1.0f / std::sqrt(length2) : 0.0f;
        for (int r = 0; r < 3; ++r) nout[3 * k + r] = q[r] * scale;
      }
    }
  }
}

}  // namespace
}  // namespace bulgekit::detail

namespace bulgekit {

bool kernelAvailable(Kernel kernel) {
  switch (kernel) {
    case Kernel::kAuto:
    case Kernel::kScalar:
      return true;
#ifdef BULGEKIT_X86
    case Kernel::kAvx2:
      return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    case Kernel::kAvx512:
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx2") &&
             __builtin_cpu_supports("fma");
#else
    case Kernel::kAvx2:
    case Kernel::kAvx512:
      return false;
#endif
  }
  return false;
}

Kernel autoKernel() {
  static const Kernel chosen = [] {
    if (kernelAvailable(Kernel::kAvx512)) return Kernel::kAvx512;
    if (kernelAvailable(Kernel::kAvx2)) return Kernel::kAvx2;
    return Kernel::kScalar;
  }();
  return chosen;
}

}  // namespace bulgekit

namespace bulgekit::detail {

void runKernel(Kernel kernel, const FrameLayout& layout, const float* palette, const float* amounts,
               std::size_t first, std::size_t last, float* positions_out, float* normals_out) {
  const bool normals = normals_out != nullptr;
  PiecesFn fn = choose<scalarPieces<4, false>, scalarPieces<4, true>, scalarPieces<8, false>,
                       scalarPieces<8, true>>(layout.influences, normals);
#ifdef BULGEKIT_X86
  if (kernel == Kernel::kAvx512) fn = avx512Kernel(layout.influences, normals);
  if (kernel == Kernel::kAvx2) fn = avx2Kernel(layout.influences, normals);
#endif
  while (first < last) {
    std::size_t stop = first;
    while (stop < last && !layout.pieces[stop].scattered) ++stop;
    if (stop > first) fn(layout, palette, amounts, first, stop, positions_out, normals_out);
    if (stop == last) break;
    // A scattered piece: computed as if it were contiguous into a buffer of
    // its own, then each vertex stored at its original index.
    Piece local = layout.pieces[stop];
    local.out_begin = 0;
    FrameLayout one = layout;
    one.pieces = {&local, 1};
    alignas(64) float buffer[3 * kMaxPieceLength];
    alignas(64) float normal_buffer[3 * kMaxPieceLength];
    fn(one, palette, amounts, 0, 1, buffer, normals ? normal_buffer : nullptr);
    for (std::uint32_t v = local.begin; v < local.end; ++v) {
      const std::size_t from = 3 * std::size_t{v - local.begin};
      const std::size_t to = 3 * std::size_t{layout.order[v]};
      std::memcpy(positions_out + to, buffer + from, 3 * sizeof(float));
      if (normals) std::memcpy(normals_out + to, normal_buffer + from, 3 * sizeof(float));
    }
    first = stop + 1;
  }
}

}  // namespace bulgekit::detail
