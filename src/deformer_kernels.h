// The per-frame skinning kernels (internal): one portable, one for AVX2 +
// FMA, one for AVX-512, one file each, all built into every binary with
// per-function target attributes and picked at run time (docs/deformer.md,
// "Data layout"), so the build needs no -march flag.
//
// Every kernel computes, per vertex v of a piece (internal order),
//   M   = Σ_s w_s · palette[joint_s]
//   out = M · (v + Σ_f A_f · field_f(v))
// and writes it at the piece's original-order position. The palette's
// matrices are 16 floats, column-major, bottom row zero, so a whole matrix is
// one 512-bit register or two 256-bit ones and the blend is one FMA per
// influence per register.
#pragma once

#include <cstddef>
#include <cstdint>

#include "deformer_internal.h"

#if defined(__x86_64__) || defined(__i386__)
#define BULGEKIT_X86 1
#define BULGEKIT_AVX2 __attribute__((target("avx2,fma")))
#define BULGEKIT_AVX512 __attribute__((target("avx512f,avx2,fma")))
#endif

namespace bulgekit::detail {

// A kernel over pieces [first, last) of a layout, as runKernel calls it.
using PiecesFn = void (*)(const FrameLayout&, const float*, const float*, std::size_t, std::size_t,
                          float*, float*);

// The instance of a kernel for a mesh's influences (4 or 8) and whether
// normals are wanted, from its four instances.
template <PiecesFn k4, PiecesFn k4Normals, PiecesFn k8, PiecesFn k8Normals>
PiecesFn choose(int influences, bool normals) {
  if (influences == 8) return normals ? k8Normals : k8;
  return normals ? k4Normals : k4;
}

// One piece's arrays: its fields, its first vertex in internal order, the
// blocked arrays (whole, for vectorAt and weightAt of begin + k), where its
// joints start, and its outputs (nout null without normals).
struct PieceArrays {
  const FieldRef* refs;
  std::uint32_t refs_count;
  std::size_t begin;
  std::size_t count;  // vertices
  const float* positions;
  const float* normals;
  const std::uint16_t* joints;
  const float* weights;
  float* out;
  float* nout;
};

// The prologue of every kernel's piece loop. Inlined into each kernel, whose
// target it then takes.
template <int kInfluences, bool kNormals>
[[gnu::always_inline]] inline PieceArrays pieceArrays(const FrameLayout& layout, std::size_t p,
                                                      float* positions_out, float* normals_out) {
  const Piece& piece = layout.pieces[p];
  return {layout.field_refs.data() + piece.refs_begin,
          piece.refs_count,
          piece.begin,
          std::size_t{piece.end - piece.begin},
          layout.positions,
          layout.normals,
          layout.joints + std::size_t{piece.begin} * kInfluences,
          layout.weights,
          positions_out + 3 * std::size_t{piece.out_begin},
          kNormals ? normals_out + 3 * std::size_t{piece.out_begin} : nullptr};
}

#ifdef BULGEKIT_X86
// The AVX2 + FMA kernel (deformer_kernels_avx2.cpp) and the AVX-512 one
// (deformer_kernels_avx512.cpp) for a mesh's influences and normals.
[[nodiscard]] PiecesFn avx2Kernel(int influences, bool normals);
[[nodiscard]] PiecesFn avx512Kernel(int influences, bool normals);
#endif

}  // namespace bulgekit::detail
