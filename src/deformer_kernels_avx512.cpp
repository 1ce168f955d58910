// The AVX-512 kernel (deformer_kernels.h): sixteen vertices at a time where
// they share their joints, four at a time elsewhere.
#include <immintrin.h>

#include <algorithm>
#include <cstdint>
#include <cstring>

#include "deformer_kernels.h"

#ifdef BULGEKIT_X86

namespace bulgekit::detail {
namespace {

// ---------------------------------------------------------------------------
// AVX-512: four vertices at a time. A matrix is one register; the four
// products M_i · (v_i spread over the columns) are summed column-wise with a
// transpose of 128-bit lanes, and the four results (x y z 0 each) are packed
// into 12 floats for one masked store.

// `weights` at the vertex's slot 0 in the blocked array (deformer_internal.h).
template <int kInfluences>
BULGEKIT_AVX512 inline __m512 blendAvx512(const float* palette, const std::uint16_t* joints,
                                          const float* weights) {
  __m512 m = _mm512_mul_ps(_mm512_load_ps(palette + 16 * std::size_t{joints[0]}),
                           _mm512_set1_ps(weights[0]));
  for (int s = 1; s < kInfluences; ++s) {
    m = _mm512_fmadd_ps(_mm512_load_ps(palette + 16 * std::size_t{joints[s]}),
                        _mm512_set1_ps(weights[s * kBlock]), m);
  }
  return m;
}

// 1 / sqrt(x) where x > 0, else 0: the 14-bit estimate and one Newton step
// (about 1e-8 relative), far cheaper than a square root and a division.
BULGEKIT_AVX512 inline __m512 inverseSqrtAvx512(__m512 x) {
  const __mmask16 positive = _mm512_cmp_ps_mask(x, _mm512_setzero_ps(), _CMP_GT_OQ);
  const __m512 y = _mm512_maskz_rsqrt14_ps(positive, x);
  // y · (1.5 − 0.5 · x · y²)
  const __m512 half_xy = _mm512_mul_ps(_mm512_mul_ps(_mm512_set1_ps(0.5f), x), y);
  return _mm512_mul_ps(y, _mm512_fnmadd_ps(half_xy, y, _mm512_set1_ps(1.5f)));
}

// Several unmasked AVX-512 intrinsics trip GCC 12's -Wuninitialized inside
// target("avx512f") functions (their "undefined" source register); the
// zero-masked forms with a full mask are the same instructions.
constexpr __mmask16 kAll = 0xFFFF;

template <int kImmediate>
BULGEKIT_AVX512 inline __m512 shuffleLanes(__m512 a, __m512 b) {
  return _mm512_maskz_shuffle_f32x4(kAll, a, b, kImmediate);
}

template <int kImmediate>
BULGEKIT_AVX512 inline __m512 permuteInLanes(__m512 a) {
  return _mm512_maskz_permute_ps(kAll, a, kImmediate);
}

BULGEKIT_AVX512 inline __m512 permute(__m512i index, __m512 a) {
  return _mm512_maskz_permutexvar_ps(kAll, index, a);
}

// Lane i of the result (128 bits) is the sum of the four lanes of r_i.
BULGEKIT_AVX512 inline __m512 sumLanes4(__m512 r0, __m512 r1, __m512 r2, __m512 r3) {
  const __m512 t01 = _mm512_add_ps(shuffleLanes<_MM_SHUFFLE(2, 0, 2, 0)>(r0, r1),
                                   shuffleLanes<_MM_SHUFFLE(3, 1, 3, 1)>(r0, r1));
  const __m512 t23 = _mm512_add_ps(shuffleLanes<_MM_SHUFFLE(2, 0, 2, 0)>(r2, r3),
                                   shuffleLanes<_MM_SHUFFLE(3, 1, 3, 1)>(r2, r3));
  return _mm512_add_ps(shuffleLanes<_MM_SHUFFLE(2, 0, 2, 0)>(t01, t23),
                       shuffleLanes<_MM_SHUFFLE(3, 1, 3, 1)>(t01, t23));
}

BULGEKIT_AVX512 inline __m512 normaliseAvx512(__m512 v) {
  const __m512 sq = _mm512_mul_ps(v, v);
  const __m512 pairs = _mm512_add_ps(sq, permuteInLanes<_MM_SHUFFLE(2, 3, 0, 1)>(sq));
  const __m512 length2 = _mm512_add_ps(pairs, permuteInLanes<_MM_SHUFFLE(1, 0, 3, 2)>(pairs));
  return _mm512_mul_ps(v, inverseSqrtAvx512(length2));
}

struct Avx512Constants {
  // Vertex i's x y z over the four column lanes, and lane 12 (the fourth
  // coordinate: 1 for a point, 0 for a normal) in the last.
  __m512i spread[4];
  __m512i pack;  // x y z of four vertices (x y z 0 each) into 12 consecutive floats
  // Four vertices' x (y) lanes of a blocked array into x y _ x y _ ..., then
  // their z lanes into the gaps: 12 consecutive floats, then zeros (a z lane
  // past the four).
  __m512i interleave_xy;
  __m512i interleave_z;
  // For compact fields: x y z repeated four times, and β (γ) of four (β, γ)
  // pairs, each repeated over its vertex's three lanes.
  __m512i repeat3;
  __m512i betas;
  __m512i gammas;
};

BULGEKIT_AVX512 inline Avx512Constants avx512Constants() {
  Avx512Constants c;
  for (int i = 0; i < 4; ++i) {
    const int b = 3 * i;
    c.spread[i] = _mm512_setr_epi32(b, b, b, b, b + 1, b + 1, b + 1, b + 1, b + 2, b + 2, b + 2,
                                    b + 2, 12, 12, 12, 12);
  }
  c.pack = _mm512_setr_epi32(0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, 0, 0, 0, 0);
  c.interleave_xy = _mm512_setr_epi32(0, 16, 0, 1, 17, 0, 2, 18, 0, 3, 19, 0, 0, 0, 0, 0);
  c.interleave_z = _mm512_setr_epi32(0, 1, 16, 3, 4, 17, 6, 7, 18, 9, 10, 19, 31, 31, 31, 31);
  c.repeat3 = _mm512_setr_epi32(0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 0, 0, 0);
  c.betas = _mm512_setr_epi32(0, 0, 0, 2, 2, 2, 4, 4, 4, 6, 6, 6, 0, 0, 0, 0);
  c.gammas = _mm512_setr_epi32(1, 1, 1, 3, 3, 3, 5, 5, 5, 7, 7, 7, 1, 1, 1, 1);
  return c;
}

// compactDelta for up to four vertices given as 12 packed floats (x y z ...),
// the result packed the same way. `pairs` masks the (β, γ) floats present.
BULGEKIT_AVX512 inline __m512 compactDeltaAvx512(const Avx512Constants& c, const FieldRef& ref,
                                                 __m512 rest, const float* beta_gamma,
                                                 __mmask16 pairs) {
  const __m512 origin = permute(c.repeat3, _mm512_maskz_loadu_ps(0x7, ref.origin));
  const __m512 axis = permute(c.repeat3, _mm512_maskz_loadu_ps(0x7, ref.axis));
  const __m512 bg = _mm512_maskz_loadu_ps(pairs, beta_gamma);
  return _mm512_fmadd_ps(permute(c.betas, bg), _mm512_sub_ps(rest, origin),
                         _mm512_mul_ps(permute(c.gammas, bg), axis));
}

// `count` vertices (1 to 4) of one block, as 12 packed floats x y z ...,
// from a blocked array at the first one's x; the rest zero.
BULGEKIT_AVX512 inline __m512 loadPacked4(const Avx512Constants& c, const float* at,
                                          __mmask16 lanes) {
  const __m512 xy = _mm512_permutex2var_ps(_mm512_maskz_loadu_ps(lanes, at), c.interleave_xy,
                                           _mm512_maskz_loadu_ps(lanes, at + kBlock));
  return _mm512_permutex2var_ps(xy, c.interleave_z, _mm512_maskz_loadu_ps(lanes, at + 2 * kBlock));
}

// One to four vertices of one block (`count`; `mask` covers 3 floats per
// vertex). `weights`, `positions` and `normals` at the first one in the
// blocked arrays, k its index in the piece. Beyond `count` the last
// vertex's joints and weights are blended again, so that nothing past the
// arrays is read; those lanes are not stored.
template <int kInfluences, bool kNormals>
BULGEKIT_AVX512 inline void groupAvx512(const Avx512Constants& c, const float* palette,
                                        const std::uint16_t* joints, const float* weights,
                                        const float* positions, const float* normals,
                                        const FieldRef* refs, std::uint32_t refs_count,
                                        const float* amounts, std::size_t k, std::size_t count,
                                        float* out, float* nout) {
  const auto mask = static_cast<__mmask16>((1u << (3 * count)) - 1);
  const auto pairs = static_cast<__mmask16>((1u << (2 * count)) - 1);
  const auto lanes = static_cast<__mmask16>((1u << count) - 1);
  __m512 v = loadPacked4(c, positions, lanes);
  __m512 n = kNormals ? loadPacked4(c, normals, lanes) : _mm512_setzero_ps();
  const __m512 rest = v;
  for (std::uint32_t r = 0; r < refs_count; ++r) {
    const FieldRef& ref = refs[r];
    const __m512 a = _mm512_set1_ps(amounts[ref.field]);
    const __m512 delta = ref.compact
                             ? compactDeltaAvx512(c, ref, rest, ref.positions + 2 * k, pairs)
                             : _mm512_maskz_loadu_ps(mask, ref.positions + 3 * k);
    v = _mm512_fmadd_ps(a, delta, v);
    if constexpr (kNormals) {
      n = _mm512_fmadd_ps(a, _mm512_maskz_loadu_ps(mask, ref.normals + 3 * k), n);
    }
  }
  auto blend = [&](std::size_t g) BULGEKIT_AVX512 {
    g = std::min(g, count - 1);
    return blendAvx512<kInfluences>(palette, joints + g * kInfluences, weights + g);
  };
  const __m512 m0 = blend(0);
  const __m512 m1 = blend(1);
  const __m512 m2 = blend(2);
  const __m512 m3 = blend(3);
  // Lanes 12..15 are zero (masked loads): a point's fourth coordinate is 1.
  const __m512 point = _mm512_mask_mov_ps(v, static_cast<__mmask16>(0xF000), _mm512_set1_ps(1.0f));
  const __m512 result = sumLanes4(_mm512_mul_ps(m0, permute(c.spread[0], point)),
                                  _mm512_mul_ps(m1, permute(c.spread[1], point)),
                                  _mm512_mul_ps(m2, permute(c.spread[2], point)),
                                  _mm512_mul_ps(m3, permute(c.spread[3], point)));
  _mm512_mask_storeu_ps(out, mask, permute(c.pack, result));
  if constexpr (kNormals) {
    const __m512 normal = sumLanes4(
        _mm512_mul_ps(m0, permute(c.spread[0], n)), _mm512_mul_ps(m1, permute(c.spread[1], n)),
        _mm512_mul_ps(m2, permute(c.spread[2], n)), _mm512_mul_ps(m3, permute(c.spread[3], n)));
    _mm512_mask_storeu_ps(nout, mask, permute(c.pack, normaliseAvx512(normal)));
  }
}

// ---------------------------------------------------------------------------
// AVX-512, sixteen vertices that weigh on the same four joints (slot by slot;
// binding puts every vertex's slots in a canonical order so that vertices with
// the same joints match). Then each matrix element is one broadcast for all
// sixteen, and the vertices are processed as structure-of-arrays: x, y, z and
// each weight one register of sixteen lanes, loaded as they are stored (a
// group is one block of the blocked arrays). The transform-then-blend
//   out = Σ_s w_s · (P_s · v)
// is 12 FMAs per slot for sixteen vertices, against 4 per slot per vertex
// (plus lane shuffles) above.

struct SoaConstants {
  __m512i gather_ab[3];   // component c of vertices 0..10 from the first 32 floats
  __m512i gather_c[3];    // ... completed from the last 16
  __m512i scatter_xy[3];  // output block b: x and y lanes
  __m512i scatter_z[3];   // ... completed with z
  __m512i evens;          // β of sixteen (β, γ) pairs
  __m512i odds;           // γ
};

BULGEKIT_AVX512 inline SoaConstants soaConstants() {
  SoaConstants c;
  alignas(64) std::int32_t index[16];
  for (int component = 0; component < 3; ++component) {
    for (int k = 0; k < 16; ++k) {
      const int at = 3 * k + component;
      index[k] = at < 32 ? at : 0;
    }
    c.gather_ab[component] = _mm512_load_si512(index);
    for (int k = 0; k < 16; ++k) {
      const int at = 3 * k + component;
      index[k] = at < 32 ? k : 16 + (at - 32);
    }
    c.gather_c[component] = _mm512_load_si512(index);
  }
  for (int block = 0; block < 3; ++block) {
    for (int lane = 0; lane < 16; ++lane) {
      const int at = 16 * block + lane;
      const int k = at / 3;
      const int component = at % 3;
      index[lane] = component == 0 ? k : component == 1 ? 16 + k : 0;
    }
    c.scatter_xy[block] = _mm512_load_si512(index);
    for (int lane = 0; lane < 16; ++lane) {
      const int at = 16 * block + lane;
      index[lane] = at % 3 == 2 ? 16 + at / 3 : lane;
    }
    c.scatter_z[block] = _mm512_load_si512(index);
  }
  for (int lane = 0; lane < 16; ++lane) index[lane] = 2 * lane;
  c.evens = _mm512_load_si512(index);
  for (int lane = 0; lane < 16; ++lane) index[lane] = 2 * lane + 1;
  c.odds = _mm512_load_si512(index);
  return c;
}

// Whether vertices [0, 16) of `joints` (4 per vertex) all have vertex 0's joints.
BULGEKIT_AVX512 inline bool sameJoints16(const std::uint16_t* joints) {
  std::uint64_t first;
  std::memcpy(&first, joints, sizeof first);
  const __m512i expected = _mm512_set1_epi64(static_cast<long long>(first));
  const __mmask8 a = _mm512_cmpeq_epi64_mask(_mm512_loadu_si512(joints), expected);
  const __mmask8 b = _mm512_cmpeq_epi64_mask(_mm512_loadu_si512(joints + 32), expected);
  return (a & b) == 0xFF;
}

struct Soa3 {
  __m512 x, y, z;
};

BULGEKIT_AVX512 inline Soa3 toSoa(const SoaConstants& c, __m512 a, __m512 b, __m512 d) {
  Soa3 r;
  r.x = _mm512_permutex2var_ps(_mm512_permutex2var_ps(a, c.gather_ab[0], b), c.gather_c[0], d);
  r.y = _mm512_permutex2var_ps(_mm512_permutex2var_ps(a, c.gather_ab[1], b), c.gather_c[1], d);
  r.z = _mm512_permutex2var_ps(_mm512_permutex2var_ps(a, c.gather_ab[2], b), c.gather_c[2], d);
  return r;
}

BULGEKIT_AVX512 inline void storeAos(const SoaConstants& c, const Soa3& v, float* out) {
  for (int block = 0; block < 3; ++block) {
    const __m512 xy = _mm512_permutex2var_ps(v.x, c.scatter_xy[block], v.y);
    _mm512_storeu_ps(out + 16 * block, _mm512_permutex2var_ps(xy, c.scatter_z[block], v.z));
  }
}

// Sixteen vertices' vectors from a blocked array, at the first one's x.
BULGEKIT_AVX512 inline Soa3 loadBlocked16(const float* at) {
  return {_mm512_loadu_ps(at), _mm512_loadu_ps(at + kBlock), _mm512_loadu_ps(at + 2 * kBlock)};
}

// Sixteen vertices' interleaved deltas (x y z per vertex) of a field.
BULGEKIT_AVX512 inline Soa3 loadDeltas16(const SoaConstants& c, const float* at) {
  return toSoa(c, _mm512_loadu_ps(at), _mm512_loadu_ps(at + 16), _mm512_loadu_ps(at + 32));
}

BULGEKIT_AVX512 inline Soa3 fmaddSoa(__m512 amount, const Soa3& delta, const Soa3& v) {
  return {_mm512_fmadd_ps(amount, delta.x, v.x), _mm512_fmadd_ps(amount, delta.y, v.y),
          _mm512_fmadd_ps(amount, delta.z, v.z)};
}

// Sixteen vertices' normals (at the first one's x in the blocked array) plus
// Σ A · normal field, as structure of arrays.
BULGEKIT_AVX512 inline Soa3 loadNormalsSoa(const SoaConstants& c, const float* at,
                                           const FieldRef* refs, std::uint32_t refs_count,
                                           const float* amounts, std::size_t k) {
  Soa3 n = loadBlocked16(at);
  if (refs_count == 0) return n;  // as in loadPositionsSoa
  for (std::uint32_t r = 0; r < refs_count; ++r) {
    n = fmaddSoa(_mm512_set1_ps(amounts[refs[r].field]), loadDeltas16(c, refs[r].normals + 3 * k),
                 n);
  }
  return n;
}

// Sixteen vertices' rest positions (at the first one's x in the blocked
// array) plus Σ A · field, as structure of arrays. A compact field is
// evaluated at the rest positions, lane-parallel.
BULGEKIT_AVX512 inline Soa3 loadPositionsSoa(const SoaConstants& c, const float* at,
                                             const FieldRef* refs, std::uint32_t refs_count,
                                             const float* amounts, std::size_t k) {
  const Soa3 rest = loadBlocked16(at);
  // Away from bulges (most groups) the loads are the result: this return
  // keeps GCC 12 from copying them through the stack for the loop below.
  if (refs_count == 0) return rest;
  Soa3 p = rest;
  for (std::uint32_t r = 0; r < refs_count; ++r) {
    const FieldRef& ref = refs[r];
    const __m512 amount = _mm512_set1_ps(amounts[ref.field]);
    Soa3 delta;
    if (ref.compact) {
      const float* pairs = ref.positions + 2 * k;
      const __m512 first = _mm512_loadu_ps(pairs);
      const __m512 second = _mm512_loadu_ps(pairs + 16);
      const __m512 beta = _mm512_permutex2var_ps(first, c.evens, second);
      const __m512 gamma = _mm512_permutex2var_ps(first, c.odds, second);
      delta = {_mm512_fmadd_ps(beta, _mm512_sub_ps(rest.x, _mm512_set1_ps(ref.origin[0])),
                               _mm512_mul_ps(gamma, _mm512_set1_ps(ref.axis[0]))),
               _mm512_fmadd_ps(beta, _mm512_sub_ps(rest.y, _mm512_set1_ps(ref.origin[1])),
                               _mm512_mul_ps(gamma, _mm512_set1_ps(ref.axis[1]))),
               _mm512_fmadd_ps(beta, _mm512_sub_ps(rest.z, _mm512_set1_ps(ref.origin[2])),
                               _mm512_mul_ps(gamma, _mm512_set1_ps(ref.axis[2])))};
    } else {
      delta = loadDeltas16(c, ref.positions + 3 * k);
    }
    p = fmaddSoa(amount, delta, p);
  }
  return p;
}

// Σ_s w_s · (P_s · v) for sixteen vertices on the same four joints, with
// P_s's translation: 48 FMAs, where blending the matrix first takes 57.
BULGEKIT_AVX512 inline Soa3 blendTransform16(const float* palette, const std::uint16_t* joints,
                                             const __m512 slot[4], const Soa3& v) {
  Soa3 o{};
  for (int s = 0; s < 4; ++s) {
    const float* m = palette + 16 * std::size_t{joints[s]};
    auto e = [m](int i) BULGEKIT_AVX512 { return _mm512_set1_ps(m[4 * (i / 3) + i % 3]); };
    // Row r of P_s · (x, y, z, 1), then weighted into the sum.
    __m512 row[3];
    for (int r = 0; r < 3; ++r) {
      const __m512 zt = _mm512_fmadd_ps(e(6 + r), v.z, e(9 + r));
      row[r] = _mm512_fmadd_ps(e(r), v.x, _mm512_fmadd_ps(e(3 + r), v.y, zt));
    }
    if (s == 0) {
      o = {_mm512_mul_ps(slot[0], row[0]), _mm512_mul_ps(slot[0], row[1]),
           _mm512_mul_ps(slot[0], row[2])};
    } else {
      o = {_mm512_fmadd_ps(slot[s], row[0], o.x), _mm512_fmadd_ps(slot[s], row[1], o.y),
           _mm512_fmadd_ps(slot[s], row[2], o.z)};
    }
  }
  return o;
}

// With normals the matrices are blended once, Σ_s w_s · P_s element by
// element (48 FMAs), and shared by the point and the normal (15 more), where
// blendTransform16 twice would take 96.
BULGEKIT_AVX512 inline void blendTransformBoth16(const float* palette, const std::uint16_t* joints,
                                                 const __m512 slot[4], const Soa3& p, const Soa3& n,
                                                 Soa3& p_out, Soa3& n_out) {
  __m512 element[12];  // column c, row r at 3 c + r
  for (int s = 0; s < 4; ++s) {
    const float* m = palette + 16 * std::size_t{joints[s]};
    for (int i = 0; i < 12; ++i) {
      const __m512 e = _mm512_set1_ps(m[4 * (i / 3) + i % 3]);
      element[i] = s == 0 ? _mm512_mul_ps(slot[0], e) : _mm512_fmadd_ps(slot[s], e, element[i]);
    }
  }
  __m512* p_rows[3] = {&p_out.x, &p_out.y, &p_out.z};
  __m512* n_rows[3] = {&n_out.x, &n_out.y, &n_out.z};
  for (int r = 0; r < 3; ++r) {
    *p_rows[r] = _mm512_fmadd_ps(
        element[r], p.x,
        _mm512_fmadd_ps(element[3 + r], p.y, _mm512_fmadd_ps(element[6 + r], p.z, element[9 + r])));
    *n_rows[r] = _mm512_fmadd_ps(
        element[r], n.x, _mm512_fmadd_ps(element[3 + r], n.y, _mm512_mul_ps(element[6 + r], n.z)));
  }
}

// A block of sixteen vertices' inputs as structure of arrays: each slot's
// weights, the moved rest positions and (with normals) the moved normals.
struct BlockInputs {
  __m512 slot[4];
  Soa3 p;
  Soa3 n;
};

// Loads block i of internal order (k in the piece) and adds its fields.
template <bool kNormals>
BULGEKIT_AVX512 inline BlockInputs loadBlock(const SoaConstants& c, const PieceArrays& a,
                                             const float* amounts, std::size_t i, std::size_t k) {
  const float* weights = a.weights + weightAt(i, 4);
  BlockInputs in;
  for (int s = 0; s < 4; ++s) in.slot[s] = _mm512_loadu_ps(weights + s * kBlock);
  in.p = loadPositionsSoa(c, a.positions + vectorAt(i), a.refs, a.refs_count, amounts, k);
  // Without normals n is a copy the compiler drops.
  in.n = kNormals ? loadNormalsSoa(c, a.normals + vectorAt(i), a.refs, a.refs_count, amounts, k)
                  : in.p;
  return in;
}

// The block's arithmetic and stores, at its first vertex's outputs.
template <bool kNormals>
BULGEKIT_AVX512 inline void finishBlock(const SoaConstants& c, const float* palette,
                                        const std::uint16_t* joints, const BlockInputs& in,
                                        float* out, float* nout) {
  if constexpr (!kNormals) {
    storeAos(c, blendTransform16(palette, joints, in.slot, in.p), out);
  } else {
    Soa3 moved;
    Soa3 q;
    blendTransformBoth16(palette, joints, in.slot, in.p, in.n, moved, q);
    storeAos(c, moved, out);
    const __m512 length2 =
        _mm512_fmadd_ps(q.x, q.x, _mm512_fmadd_ps(q.y, q.y, _mm512_mul_ps(q.z, q.z)));
    const __m512 inverse = inverseSqrtAvx512(length2);
    storeAos(
        c, {_mm512_mul_ps(q.x, inverse), _mm512_mul_ps(q.y, inverse), _mm512_mul_ps(q.z, inverse)},
        nout);
  }
}

// How far ahead, in vertices of internal order, the positions-only block
// path prefetches (docs/deformer.md, "Kernels").
constexpr std::size_t kPrefetchAhead = 256;

// Prefetches the block kPrefetchAhead vertices past block i (or the last
// block) of the positions and 4-influence weights and joints: the lines the
// positions-only path will load there. Always inlined: GCC 12 finds a
// function of prefetches alone free of side effects and drops its calls.
[[gnu::always_inline]] BULGEKIT_AVX512 inline void prefetchBlock(const FrameLayout& layout,
                                                                 std::size_t i) {
  const std::size_t ahead = std::min(i + kPrefetchAhead, layout.vertex_count - 1) / kBlock * kBlock;
  const auto* positions = reinterpret_cast<const char*>(layout.positions + vectorAt(ahead));
  const auto* weights = reinterpret_cast<const char*>(layout.weights + weightAt(ahead, 4));
  const auto* joints = reinterpret_cast<const char*>(layout.joints + 4 * ahead);
  for (int line = 0; line < 3; ++line) _mm_prefetch(positions + kCacheLine * line, _MM_HINT_T0);
  for (int line = 0; line < 4; ++line) _mm_prefetch(weights + kCacheLine * line, _MM_HINT_T0);
  for (int line = 0; line < 2; ++line) _mm_prefetch(joints + kCacheLine * line, _MM_HINT_T0);
}

template <int kInfluences, bool kNormals>
BULGEKIT_AVX512 void avx512Pieces(const FrameLayout& layout, const float* palette,
                                  const float* amounts, std::size_t first, std::size_t last,
                                  float* positions_out, float* normals_out) {
  const Avx512Constants c = avx512Constants();
  const SoaConstants soa = soaConstants();
  for (std::size_t p = first; p < last; ++p) {
    const PieceArrays a = pieceArrays<kInfluences, kNormals>(layout, p, positions_out, normals_out);
    // Blocks of sixteen that lie in the piece and share their joints; the
    // other vertices four at a time, in runs that stay inside one block
    // (four-aligned in internal order). Without normals, each block
    // prefetches one further on (docs/deformer.md, "Kernels").
    for (std::size_t k = 0; k < a.count;) {
      const std::size_t i = a.begin + k;
      const std::uint16_t* joints = a.joints + k * kInfluences;
      if (kInfluences == 4 && i % kBlock == 0 && k + kBlock <= a.count && sameJoints16(joints)) {
        if constexpr (!kNormals) {
          // Two blocks in a row are both loaded, their fields added, before
          // either's arithmetic, so that the second's loads overlap the
          // first's FMAs; with normals 32 registers are too few for two.
          prefetchBlock(layout, i);
          const BlockInputs first = loadBlock<false>(soa, a, amounts, i, k);
          if (k + 2 * kBlock <= a.count && sameJoints16(joints + 4 * kBlock)) {
            prefetchBlock(layout, i + kBlock);
            const BlockInputs second = loadBlock<false>(soa, a, amounts, i + kBlock, k + kBlock);
            finishBlock<false>(soa, palette, joints, first, a.out + 3 * k, nullptr);
            finishBlock<false>(soa, palette, joints + 4 * kBlock, second, a.out + 3 * (k + kBlock),
                               nullptr);
            k += 2 * kBlock;
            continue;
          }
          finishBlock<false>(soa, palette, joints, first, a.out + 3 * k, nullptr);
        } else {
          finishBlock<true>(soa, palette, joints, loadBlock<true>(soa, a, amounts, i, k),
                            a.out + 3 * k, a.nout + 3 * k);
        }
        k += kBlock;
        continue;
      }
      const std::size_t count = std::min(a.count - k, 4 - i % 4);
      groupAvx512<kInfluences, kNormals>(c, palette, joints, a.weights + weightAt(i, kInfluences),
                                         a.positions + vectorAt(i), a.normals + vectorAt(i), a.refs,
                                         a.refs_count, amounts, k, count, a.out + 3 * k,
                                         kNormals ? a.nout + 3 * k : nullptr);
      k += count;
    }
  }
}

}  // namespace

PiecesFn avx512Kernel(int influences, bool normals) {
  return choose<avx512Pieces<4, false>, avx512Pieces<4, true>, avx512Pieces<8, false>,
                avx512Pieces<8, true>>(influences, normals);
}

}  // namespace bulgekit::detail

#endif  // BULGEKIT_X86
