// The AVX2 + FMA kernel (deformer_kernels.h): eight vertices at a time where
// they share their joints, one at a time elsewhere.
#include <immintrin.h>

#include <algorithm>
#include <cstdint>
#include <cstring>

#include "deformer_kernels.h"

#ifdef BULGEKIT_X86

namespace bulgekit::detail {
namespace {

// ---------------------------------------------------------------------------
// AVX2 + FMA: one vertex at a time, a matrix in two 256-bit halves
// ([c0 c1] and [c2 c3]).

// `weights` at the vertex's slot 0 in the blocked array (deformer_internal.h).
template <int kInfluences>
BULGEKIT_AVX2 inline void blendAvx2(const float* palette, const std::uint16_t* joints,
                                    const float* weights, __m256& low, __m256& high) {
  const float* m = palette + 16 * std::size_t{joints[0]};
  __m256 w = _mm256_broadcast_ss(weights);
  low = _mm256_mul_ps(_mm256_load_ps(m), w);
  high = _mm256_mul_ps(_mm256_load_ps(m + 8), w);
  for (int s = 1; s < kInfluences; ++s) {
    m = palette + 16 * std::size_t{joints[s]};
    w = _mm256_broadcast_ss(weights + s * kBlock);
    low = _mm256_fmadd_ps(_mm256_load_ps(m), w, low);
    high = _mm256_fmadd_ps(_mm256_load_ps(m + 8), w, high);
  }
}

// M · (x, y, z, last) for the vector in the low lanes of `v`.
BULGEKIT_AVX2 inline __m128 transformAvx2(__m256 low, __m256 high, __m128 v, __m256 last) {
  const __m256 wide = _mm256_castps128_ps256(v);
  const __m256 xy = _mm256_permutevar8x32_ps(wide, _mm256_setr_epi32(0, 0, 0, 0, 1, 1, 1, 1));
  const __m256 z = _mm256_permutevar8x32_ps(wide, _mm256_set1_epi32(2));
  const __m256 zw = _mm256_blend_ps(z, last, 0xF0);
  const __m256 r = _mm256_fmadd_ps(high, zw, _mm256_mul_ps(low, xy));
  return _mm_add_ps(_mm256_castps256_ps128(r), _mm256_extractf128_ps(r, 1));
}

// Stores x y z; a 16-byte store is cheaper but would write into the next
// vertex, which belongs to another piece (maybe another thread) at the end.
BULGEKIT_AVX2 inline void store3Avx2(float* at, __m128 v, bool last) {
  if (!last) {
    _mm_storeu_ps(at, v);
  } else {
    _mm_storel_pi(reinterpret_cast<__m64*>(at), v);
    _mm_store_ss(at + 2, _mm_movehl_ps(v, v));
  }
}

// compactDelta for one vertex in the low three lanes (the fourth is garbage).
BULGEKIT_AVX2 inline __m128 compactDeltaAvx2(const FieldRef& ref, __m128 v,
                                             const float* beta_gamma) {
  const __m128 e = _mm_sub_ps(v, _mm_setr_ps(ref.origin[0], ref.origin[1], ref.origin[2], 0.0f));
  const __m128 axis = _mm_setr_ps(ref.axis[0], ref.axis[1], ref.axis[2], 0.0f);
  return _mm_fmadd_ps(_mm_broadcast_ss(beta_gamma), e,
                      _mm_mul_ps(_mm_broadcast_ss(beta_gamma + 1), axis));
}

// 1 / sqrt(x) where x > 0, else 0: the 12-bit estimate and one Newton step
// (a relative error of about 2e-7, below the 1e-6 docs/deformer.md allows),
// far cheaper than a square root and a division.
BULGEKIT_AVX2 inline __m256 inverseSqrtAvx2(__m256 x) {
  const __m256 positive = _mm256_cmp_ps(x, _mm256_setzero_ps(), _CMP_GT_OQ);
  const __m256 y = _mm256_and_ps(_mm256_rsqrt_ps(x), positive);
  // y · (1.5 − 0.5 · x · y²)
  const __m256 half_xy = _mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(0.5f), x), y);
  return _mm256_mul_ps(y, _mm256_fnmadd_ps(half_xy, y, _mm256_set1_ps(1.5f)));
}

BULGEKIT_AVX2 inline __m128 normaliseAvx2(__m128 v) {
  const __m128 length2 = _mm_dp_ps(v, v, 0x7F);
  return _mm_mul_ps(v, _mm256_castps256_ps128(inverseSqrtAvx2(_mm256_castps128_ps256(length2))));
}

// ---------------------------------------------------------------------------
// AVX2, eight vertices that weigh on the same four joints (binding puts every
// vertex's slots in a canonical order, so such runs are the rule on a real
// mesh): each matrix element is one broadcast for all eight, and the vertices
// are processed as structure of arrays, x, y, z and each slot's weight one
// register of eight lanes, loaded as they are stored (a group is half a block
// of the blocked arrays). The transform-then-blend
//   out = Σ_s w_s · (P_s · v)
// is 12 FMAs per slot for eight vertices, where the one-vertex path spends 2
// per slot per vertex on the blend plus the transform and its lane shuffles.

struct Soa8 {
  __m256 x, y, z;
};

// Eight vertices' x y z, as the three registers of 24 consecutive floats.
struct Aos8 {
  __m256 a, b, c;
};

BULGEKIT_AVX2 inline Aos8 loadAos8(const float* at) {
  return {_mm256_loadu_ps(at), _mm256_loadu_ps(at + 8), _mm256_loadu_ps(at + 16)};
}

// Eight vertices' vectors from a blocked array, at the first one's x.
BULGEKIT_AVX2 inline Soa8 loadBlocked8(const float* at) {
  return {_mm256_loadu_ps(at), _mm256_loadu_ps(at + kBlock), _mm256_loadu_ps(at + 2 * kBlock)};
}

BULGEKIT_AVX2 inline Soa8 fmaddSoa8(__m256 amount, Soa8 delta, Soa8 v) {
  return {_mm256_fmadd_ps(amount, delta.x, v.x), _mm256_fmadd_ps(amount, delta.y, v.y),
          _mm256_fmadd_ps(amount, delta.z, v.z)};
}

// Vertices 0..3 in the low 128-bit lanes and 4..7 in the high ones: the
// vertex order of a blocked array's eight lanes.
BULGEKIT_AVX2 inline Soa8 toSoa8(Aos8 v) {
  const __m256 m03 = _mm256_permute2f128_ps(v.a, v.b, 0x30);  // x0y0z0x1 | x4y4z4x5
  const __m256 m14 = _mm256_permute2f128_ps(v.a, v.c, 0x21);  // y1z1x2y2 | y5z5x6y6
  const __m256 m25 = _mm256_permute2f128_ps(v.b, v.c, 0x30);  // z2x3y3z3 | z6x7y7z7
  const __m256 xy = _mm256_shuffle_ps(m14, m25, _MM_SHUFFLE(2, 1, 3, 2));
  const __m256 yz = _mm256_shuffle_ps(m03, m14, _MM_SHUFFLE(1, 0, 2, 1));
  return {_mm256_shuffle_ps(m03, xy, _MM_SHUFFLE(2, 0, 3, 0)),
          _mm256_shuffle_ps(yz, xy, _MM_SHUFFLE(3, 1, 2, 0)),
          _mm256_shuffle_ps(yz, m25, _MM_SHUFFLE(3, 0, 3, 1))};
}

BULGEKIT_AVX2 inline void storeAos8(Soa8 v, float* out) {
  const __m256 rxy = _mm256_shuffle_ps(v.x, v.y, _MM_SHUFFLE(2, 0, 2, 0));
  const __m256 ryz = _mm256_shuffle_ps(v.y, v.z, _MM_SHUFFLE(3, 1, 3, 1));
  const __m256 rzx = _mm256_shuffle_ps(v.z, v.x, _MM_SHUFFLE(3, 1, 2, 0));
  const __m256 r03 = _mm256_shuffle_ps(rxy, rzx, _MM_SHUFFLE(2, 0, 2, 0));
  const __m256 r14 = _mm256_shuffle_ps(ryz, rxy, _MM_SHUFFLE(3, 1, 2, 0));
  const __m256 r25 = _mm256_shuffle_ps(rzx, ryz, _MM_SHUFFLE(3, 1, 3, 1));
  _mm256_storeu_ps(out, _mm256_permute2f128_ps(r03, r14, 0x20));
  _mm256_storeu_ps(out + 8, _mm256_permute2f128_ps(r25, r03, 0x30));
  _mm256_storeu_ps(out + 16, _mm256_permute2f128_ps(r14, r25, 0x31));
}

// Whether vertices [0, 8) of `joints` (4 per vertex) all have vertex 0's joints.
BULGEKIT_AVX2 inline bool sameJoints8(const std::uint16_t* joints) {
  std::uint64_t first;
  std::memcpy(&first, joints, sizeof first);
  const __m256i expected = _mm256_set1_epi64x(static_cast<long long>(first));
  const __m256i a = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(joints));
  const __m256i b = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(joints + 16));
  const __m256i equal =
      _mm256_and_si256(_mm256_cmpeq_epi64(a, expected), _mm256_cmpeq_epi64(b, expected));
  return _mm256_movemask_epi8(equal) == -1;
}

// The four matrices of a group's joints with every element broadcast over
// the lanes: element (column c, row r) of slot s's matrix at [12 s + 3 c + r].
// Broadcasts compete with the FMAs for the FP pipes (on Zen 3 they are the
// limit); loads from this table go to the load ports instead, and a run of
// groups on the same joints (a ring of a limb) builds it once.
template <int kLanes>
struct ExpandedMatrices {
  alignas(64) float element[48][kLanes] = {};
  std::uint64_t joints = 0;
  bool valid = false;

  // Whether the table already holds the matrices of a group whose first
  // vertex has `group_joints` (4 slots). When not, it is keyed to them, and
  // the caller fills it.
  bool reuse(const std::uint16_t* group_joints) {
    std::uint64_t key;
    std::memcpy(&key, group_joints, sizeof key);
    if (valid && joints == key) return true;
    joints = key;
    valid = true;
    return false;
  }
};

// Fills `table` for a group whose first vertex has `joints`, unless it holds
// them already. Inlined into each kernel, whose target the lane loop is
// vectorised for (a broadcast and a store per element).
template <int kLanes>
[[gnu::always_inline]] inline const ExpandedMatrices<kLanes>& expandMatrices(
    ExpandedMatrices<kLanes>& table, const float* palette, const std::uint16_t* joints) {
  if (table.reuse(joints)) return table;
  for (int s = 0; s < 4; ++s) {
    const float* m = palette + 16 * std::size_t{joints[s]};
    for (int c = 0; c < 4; ++c) {
      for (int r = 0; r < 3; ++r) {
        float* lanes = table.element[12 * s + 3 * c + r];
        for (int lane = 0; lane < kLanes; ++lane) lanes[lane] = m[4 * c + r];
      }
    }
  }
  return table;
}

// Σ_s w_s · (P_s · v), with P_s's translation: 9 FMAs per slot for the
// transforms and 3 for the blend, 48 for eight vertices, where blending the
// matrix first takes 48 for the blend and 9 for the transform.
BULGEKIT_AVX2 inline Soa8 blendTransform8(const ExpandedMatrices<8>& matrices, const __m256 slot[4],
                                          Soa8 v) {
  Soa8 o{};
  for (int s = 0; s < 4; ++s) {
    const float(*m)[8] = matrices.element + 12 * s;
    auto e = [m](int i) BULGEKIT_AVX2 { return _mm256_load_ps(m[i]); };
    __m256 row[3];
    for (int r = 0; r < 3; ++r) {
      const __m256 zt = _mm256_fmadd_ps(e(6 + r), v.z, e(9 + r));
      row[r] = _mm256_fmadd_ps(e(r), v.x, _mm256_fmadd_ps(e(3 + r), v.y, zt));
    }
    if (s == 0) {
      o = {_mm256_mul_ps(slot[0], row[0]), _mm256_mul_ps(slot[0], row[1]),
           _mm256_mul_ps(slot[0], row[2])};
    } else {
      o = {_mm256_fmadd_ps(slot[s], row[0], o.x), _mm256_fmadd_ps(slot[s], row[1], o.y),
           _mm256_fmadd_ps(slot[s], row[2], o.z)};
    }
  }
  return o;
}

// Row r of the blended matrices Σ_s w_s · P_s of eight vertices: its four
// elements (one per column), 16 FMAs.
BULGEKIT_AVX2 inline void blendRow8(const ExpandedMatrices<8>& matrices, const __m256 slot[4],
                                    int r, __m256 row[4]) {
  for (int c = 0; c < 4; ++c) {
    row[c] = _mm256_mul_ps(slot[0], _mm256_load_ps(matrices.element[3 * c + r]));
  }
  for (int s = 1; s < 4; ++s) {
    for (int c = 0; c < 4; ++c) {
      row[c] =
          _mm256_fmadd_ps(slot[s], _mm256_load_ps(matrices.element[12 * s + 3 * c + r]), row[c]);
    }
  }
}

// With normals the matrix is blended once and shared by the point and the
// normal: 48 FMAs for the blend and 15 for both transforms, where
// blendTransform8 twice would take 96. Row by row, so that only four blended
// elements are live (AVX2 has 16 registers).
BULGEKIT_AVX2 inline void blendTransformBoth8(const ExpandedMatrices<8>& matrices,
                                              const __m256 slot[4], Soa8 p, Soa8 n, Soa8& p_out,
                                              Soa8& n_out) {
  __m256* p_rows[3] = {&p_out.x, &p_out.y, &p_out.z};
  __m256* n_rows[3] = {&n_out.x, &n_out.y, &n_out.z};
  for (int r = 0; r < 3; ++r) {
    __m256 row[4];
    blendRow8(matrices, slot, r, row);
    *p_rows[r] = _mm256_fmadd_ps(
        row[0], p.x, _mm256_fmadd_ps(row[1], p.y, _mm256_fmadd_ps(row[2], p.z, row[3])));
    *n_rows[r] =
        _mm256_fmadd_ps(row[0], n.x, _mm256_fmadd_ps(row[1], n.y, _mm256_mul_ps(row[2], n.z)));
  }
}

// Compact fields (β, γ per vertex) evaluated at the rest positions and added.
BULGEKIT_AVX2 inline Soa8 addCompact8(Soa8 p, const Soa8& rest, const FieldRef& ref, __m256 amount,
                                      const float* pairs) {
  // β0γ0β1γ1 β2γ2β3γ3 | β4γ4β5γ5 β6γ6β7γ7, reordered into vertex order per lane.
  const __m256 first =
      _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(pairs)), _mm_loadu_ps(pairs + 8), 1);
  const __m256 second = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(pairs + 4)),
                                             _mm_loadu_ps(pairs + 12), 1);
  const __m256 beta =
      _mm256_mul_ps(amount, _mm256_shuffle_ps(first, second, _MM_SHUFFLE(2, 0, 2, 0)));
  const __m256 gamma =
      _mm256_mul_ps(amount, _mm256_shuffle_ps(first, second, _MM_SHUFFLE(3, 1, 3, 1)));
  auto component = [&](__m256 target, __m256 r, int c) BULGEKIT_AVX2 {
    const __m256 along = _mm256_fmadd_ps(gamma, _mm256_set1_ps(ref.axis[c]), target);
    return _mm256_fmadd_ps(beta, _mm256_sub_ps(r, _mm256_set1_ps(ref.origin[c])), along);
  };
  return {component(p.x, rest.x, 0), component(p.y, rest.y, 1), component(p.z, rest.z, 2)};
}

// Eight vertices' rest positions (at the first one's x in the blocked array)
// plus Σ A · field, as structure of arrays. A full field's deltas are
// interleaved (x y z per vertex) and transposed; a compact field is
// evaluated at the rest positions, lane-parallel.
BULGEKIT_AVX2 inline Soa8 movedPositions8(const float* rest_at, const FieldRef* refs,
                                          std::uint32_t refs_count, const float* amounts,
                                          std::size_t k) {
  const Soa8 rest = loadBlocked8(rest_at);
  // Away from bulges (most groups) the loads are the result: this return
  // keeps GCC 12 from copying them through the stack for the loop below.
  if (refs_count == 0) return rest;
  Soa8 p = rest;
  for (std::uint32_t r = 0; r < refs_count; ++r) {
    const __m256 amount = _mm256_broadcast_ss(amounts + refs[r].field);
    if (refs[r].compact) {
      p = addCompact8(p, rest, refs[r], amount, refs[r].positions + 2 * k);
    } else {
      p = fmaddSoa8(amount, toSoa8(loadAos8(refs[r].positions + 3 * k)), p);
    }
  }
  return p;
}

// Eight vertices' normals (at the first one's x in the blocked array) plus
// Σ A · normal field, as structure of arrays.
BULGEKIT_AVX2 inline Soa8 movedNormals8(const float* rest_at, const FieldRef* refs,
                                        std::uint32_t refs_count, const float* amounts,
                                        std::size_t k) {
  Soa8 n = loadBlocked8(rest_at);
  if (refs_count == 0) return n;  // as in movedPositions8
  for (std::uint32_t r = 0; r < refs_count; ++r) {
    n = fmaddSoa8(_mm256_broadcast_ss(amounts + refs[r].field),
                  toSoa8(loadAos8(refs[r].normals + 3 * k)), n);
  }
  return n;
}

// A group of eight vertices: `weights`, `positions` and `normals` at its
// first vertex in the blocked arrays, k its first vertex in the piece.
template <bool kNormals>
BULGEKIT_AVX2 inline void soaGroup8(const ExpandedMatrices<8>& matrices, const float* weights,
                                    const float* positions, const float* normals,
                                    const FieldRef* refs, std::uint32_t refs_count,
                                    const float* amounts, std::size_t k, float* out, float* nout) {
  __m256 slot[4];
  for (int s = 0; s < 4; ++s) slot[s] = _mm256_loadu_ps(weights + s * kBlock);
  const Soa8 p = movedPositions8(positions, refs, refs_count, amounts, k);
  if constexpr (!kNormals) {
    storeAos8(blendTransform8(matrices, slot, p), out);
  } else {
    Soa8 moved;
    Soa8 q;
    blendTransformBoth8(matrices, slot, p, movedNormals8(normals, refs, refs_count, amounts, k),
                        moved, q);
    storeAos8(moved, out);
    const __m256 length2 =
        _mm256_fmadd_ps(q.x, q.x, _mm256_fmadd_ps(q.y, q.y, _mm256_mul_ps(q.z, q.z)));
    const __m256 inverse = inverseSqrtAvx2(length2);
    storeAos8(
        {_mm256_mul_ps(q.x, inverse), _mm256_mul_ps(q.y, inverse), _mm256_mul_ps(q.z, inverse)},
        nout);
  }
}

// x y z of a vector of the blocked arrays (at its x), the fourth lane zero.
BULGEKIT_AVX2 inline __m128 loadBlocked1(const float* at) {
  return _mm_setr_ps(at[0], at[kBlock], at[2 * kBlock], 0.0f);
}

// One vertex: the blended matrix in two 256-bit halves, then the transform.
// `weights`, `positions` and `normals` at the vertex in the blocked arrays.
template <int kInfluences, bool kNormals>
BULGEKIT_AVX2 inline void vertexAvx2(const float* palette, const std::uint16_t* joints,
                                     const float* weights, const float* positions,
                                     const float* normals, const FieldRef* refs,
                                     std::uint32_t refs_count, const float* amounts, std::size_t k,
                                     bool last_vertex, float* out, float* nout) {
  __m128 v = loadBlocked1(positions);
  __m128 n = kNormals ? loadBlocked1(normals) : _mm_setzero_ps();
  const __m128 rest = v;
  for (std::uint32_t r = 0; r < refs_count; ++r) {
    const FieldRef& ref = refs[r];
    const __m128 a = _mm_broadcast_ss(amounts + ref.field);
    const __m128 delta = ref.compact ? compactDeltaAvx2(ref, rest, ref.positions + 2 * k)
                                     : _mm_loadu_ps(ref.positions + 3 * k);
    v = _mm_fmadd_ps(a, delta, v);
    if constexpr (kNormals) n = _mm_fmadd_ps(a, _mm_loadu_ps(ref.normals + 3 * k), n);
  }
  __m256 low;
  __m256 high;
  blendAvx2<kInfluences>(palette, joints, weights, low, high);
  store3Avx2(out, transformAvx2(low, high, v, _mm256_set1_ps(1.0f)), last_vertex);
  if constexpr (kNormals) {
    store3Avx2(nout, normaliseAvx2(transformAvx2(low, high, n, _mm256_setzero_ps())), last_vertex);
  }
}

template <int kInfluences, bool kNormals>
BULGEKIT_AVX2 void avx2Pieces(const FrameLayout& layout, const float* palette, const float* amounts,
                              std::size_t first, std::size_t last, float* positions_out,
                              float* normals_out) {
  ExpandedMatrices<8> matrices;
  for (std::size_t p = first; p < last; ++p) {
    const PieceArrays a = pieceArrays<kInfluences, kNormals>(layout, p, positions_out, normals_out);
    // Groups of eight that lie in one block (eight-aligned in internal
    // order) and share their joints; the other vertices one at a time.
    for (std::size_t k = 0; k < a.count;) {
      const std::size_t i = a.begin + k;
      const std::uint16_t* joints = a.joints + k * kInfluences;
      if (kInfluences == 4 && i % 8 == 0 && k + 8 <= a.count && sameJoints8(joints)) {
        soaGroup8<kNormals>(expandMatrices(matrices, palette, joints),
                            a.weights + weightAt(i, kInfluences), a.positions + vectorAt(i),
                            a.normals + vectorAt(i), a.refs, a.refs_count, amounts, k,
                            a.out + 3 * k, kNormals ? a.nout + 3 * k : nullptr);
        k += 8;
        continue;
      }
      const std::size_t stop = std::min(a.count, k + 8 - i % 8);
      for (; k < stop; ++k) {
        const std::size_t v = a.begin + k;
        vertexAvx2<kInfluences, kNormals>(
            palette, a.joints + k * kInfluences, a.weights + weightAt(v, kInfluences),
            a.positions + vectorAt(v), a.normals + vectorAt(v), a.refs, a.refs_count, amounts, k,
            k + 1 == a.count, a.out + 3 * k, kNormals ? a.nout + 3 * k : nullptr);
      }
    }
  }
}

}  // namespace

PiecesFn avx2Kernel(int influences, bool normals) {
  return choose<avx2Pieces<4, false>, avx2Pieces<4, true>, avx2Pieces<8, false>,
                avx2Pieces<8, true>>(influences, normals);
}

}  // namespace bulgekit::detail

#endif  // BULGEKIT_X86
