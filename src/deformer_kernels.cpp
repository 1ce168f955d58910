// The per-frame skinning kernels: one portable, one for AVX2 + FMA, one for
// AVX-512, all built into every binary and picked at run time
// (docs/deformer.md, "Kernels"), so the build needs no -march flag.
//
// Every kernel computes, per vertex v of a piece (internal order),
//   M   = Σ_s w_s · palette[joint_s]
//   out = M · (v + Σ_f A_f · field_f(v))
// and writes it at the piece's original-order position. The palette's
// matrices are 16 floats, column-major, bottom row zero, so a whole matrix is
// one 512-bit register or two 256-bit ones and the blend is one FMA per
// influence per register.
#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>

#include "bulgekit/deformer.h"

namespace bulgekit::detail {
namespace {

// ---------------------------------------------------------------------------
// Portable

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
      for (int c = 0; c < 3; ++c) {
        x[c] = layout.positions[3 * std::size_t{v} + c];
        if constexpr (kNormals) n[c] = layout.normals[3 * std::size_t{v} + c];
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
      const float* weights = layout.weights + std::size_t{v} * kInfluences;
      for (int s = 0; s < kInfluences; ++s) {
        const float* matrix = palette + 16 * std::size_t{joints[s]};
        const float w = weights[s];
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

#if defined(__x86_64__) || defined(__i386__)
#define BULGEKIT_X86 1
#define BULGEKIT_AVX2 __attribute__((target("avx2,fma")))
#define BULGEKIT_AVX512 __attribute__((target("avx512f,avx2,fma")))

// ---------------------------------------------------------------------------
// AVX2 + FMA: one vertex at a time, a matrix in two 256-bit halves
// ([c0 c1] and [c2 c3]).

template <int kInfluences>
BULGEKIT_AVX2 inline void blendAvx2(const float* palette, const std::uint16_t* joints,
                                    const float* weights, __m256& low, __m256& high) {
  const float* m = palette + 16 * std::size_t{joints[0]};
  __m256 w = _mm256_broadcast_ss(weights);
  low = _mm256_mul_ps(_mm256_load_ps(m), w);
  high = _mm256_mul_ps(_mm256_load_ps(m + 8), w);
  for (int s = 1; s < kInfluences; ++s) {
    m = palette + 16 * std::size_t{joints[s]};
    w = _mm256_broadcast_ss(weights + s);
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
// register of eight lanes. The transform-then-blend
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

BULGEKIT_AVX2 inline Aos8 fmaddAos8(__m256 amount, Aos8 delta, Aos8 v) {
  return {_mm256_fmadd_ps(amount, delta.a, v.a), _mm256_fmadd_ps(amount, delta.b, v.b),
          _mm256_fmadd_ps(amount, delta.c, v.c)};
}

// Vertices 0..3 in the low 128-bit lanes and 4..7 in the high ones.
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

// Slot s's weight of eight vertices (4 weights each) in register s.
BULGEKIT_AVX2 inline void slotWeights8(const float* weights, __m256 slot[4]) {
  auto pair = [weights](int low, int high) BULGEKIT_AVX2 {
    return _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(weights + 4 * low)),
                                _mm_loadu_ps(weights + 4 * high), 1);
  };
  const __m256 w0 = pair(0, 4);
  const __m256 w1 = pair(1, 5);
  const __m256 w2 = pair(2, 6);
  const __m256 w3 = pair(3, 7);
  const __m256 t0 = _mm256_unpacklo_ps(w0, w1);  // v0s0 v1s0 v0s1 v1s1 | v4 v5 ...
  const __m256 t1 = _mm256_unpackhi_ps(w0, w1);  // v0s2 v1s2 v0s3 v1s3 | ...
  const __m256 t2 = _mm256_unpacklo_ps(w2, w3);
  const __m256 t3 = _mm256_unpackhi_ps(w2, w3);
  slot[0] = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(1, 0, 1, 0));
  slot[1] = _mm256_shuffle_ps(t0, t2, _MM_SHUFFLE(3, 2, 3, 2));
  slot[2] = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(1, 0, 1, 0));
  slot[3] = _mm256_shuffle_ps(t1, t3, _MM_SHUFFLE(3, 2, 3, 2));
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

// Σ_s w_s · (P_s · v), with P_s's translation when `kPoint`.
template <bool kPoint>
BULGEKIT_AVX2 inline Soa8 blendTransform8(const ExpandedMatrices<8>& matrices, const __m256 slot[4],
                                          Soa8 v) {
  Soa8 o{};
  for (int s = 0; s < 4; ++s) {
    const float(*m)[8] = matrices.element + 12 * s;
    auto e = [m](int i) BULGEKIT_AVX2 { return _mm256_load_ps(m[i]); };
    __m256 row[3];
    for (int r = 0; r < 3; ++r) {
      const __m256 zt =
          kPoint ? _mm256_fmadd_ps(e(6 + r), v.z, e(9 + r)) : _mm256_mul_ps(e(6 + r), v.z);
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

template <bool kNormals>
BULGEKIT_AVX2 inline void soaGroup8(const ExpandedMatrices<8>& matrices, const float* weights,
                                    const float* positions, const float* normals,
                                    const FieldRef* refs, std::uint32_t refs_count,
                                    const float* amounts, std::size_t k, float* out, float* nout) {
  __m256 slot[4];
  slotWeights8(weights, slot);
  // Full fields are added in the positions' own interleaved layout (three
  // FMAs for eight vertices), before the one transpose; compact ones need the
  // rest positions, lane-parallel.
  const Aos8 rest = loadAos8(positions);
  Aos8 sum = rest;
  bool compact = false;
  for (std::uint32_t r = 0; r < refs_count; ++r) {
    if (refs[r].compact) {
      compact = true;
      continue;
    }
    sum = fmaddAos8(_mm256_broadcast_ss(amounts + refs[r].field),
                    loadAos8(refs[r].positions + 3 * k), sum);
  }
  Soa8 p = toSoa8(sum);
  if (compact) {
    const Soa8 rest_soa = toSoa8(rest);
    for (std::uint32_t r = 0; r < refs_count; ++r) {
      if (!refs[r].compact) continue;
      p = addCompact8(p, rest_soa, refs[r], _mm256_broadcast_ss(amounts + refs[r].field),
                      refs[r].positions + 2 * k);
    }
  }
  storeAos8(blendTransform8<true>(matrices, slot, p), out);

  if constexpr (kNormals) {
    Aos8 n = loadAos8(normals);
    for (std::uint32_t r = 0; r < refs_count; ++r) {
      n = fmaddAos8(_mm256_broadcast_ss(amounts + refs[r].field), loadAos8(refs[r].normals + 3 * k),
                    n);
    }
    const Soa8 q = blendTransform8<false>(matrices, slot, toSoa8(n));
    const __m256 length2 =
        _mm256_fmadd_ps(q.x, q.x, _mm256_fmadd_ps(q.y, q.y, _mm256_mul_ps(q.z, q.z)));
    const __m256 inverse = inverseSqrtAvx2(length2);
    storeAos8(
        {_mm256_mul_ps(q.x, inverse), _mm256_mul_ps(q.y, inverse), _mm256_mul_ps(q.z, inverse)},
        nout);
  }
}

// One vertex: the blended matrix in two 256-bit halves, then the transform.
template <int kInfluences, bool kNormals>
BULGEKIT_AVX2 inline void vertexAvx2(const float* palette, const std::uint16_t* joints,
                                     const float* weights, const float* positions,
                                     const float* normals, const FieldRef* refs,
                                     std::uint32_t refs_count, const float* amounts, std::size_t k,
                                     bool last_vertex, float* out, float* nout) {
  __m128 v = _mm_loadu_ps(positions);
  __m128 n = kNormals ? _mm_loadu_ps(normals) : _mm_setzero_ps();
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
    const Piece& piece = layout.pieces[p];
    const FieldRef* refs = layout.field_refs.data() + piece.refs_begin;
    const std::size_t count = piece.end - piece.begin;
    const float* positions = layout.positions + 3 * std::size_t{piece.begin};
    const float* normals = layout.normals + 3 * std::size_t{piece.begin};
    const std::uint16_t* joints = layout.joints + std::size_t{piece.begin} * kInfluences;
    const float* weights = layout.weights + std::size_t{piece.begin} * kInfluences;
    float* out = positions_out + 3 * std::size_t{piece.out_begin};
    float* nout = kNormals ? normals_out + 3 * std::size_t{piece.out_begin} : nullptr;
    // Groups of eight from the piece's start; a group whose vertices do not
    // share their joints (and the piece's last few) go one vertex at a time.
    for (std::size_t k = 0; k < count;) {
      const std::size_t group_end = std::min(count, k + 8);
      if (kInfluences == 4 && group_end == k + 8 && sameJoints8(joints + k * kInfluences)) {
        soaGroup8<kNormals>(expandMatrices(matrices, palette, joints + k * kInfluences),
                            weights + k * kInfluences, positions + 3 * k, normals + 3 * k, refs,
                            piece.refs_count, amounts, k, out + 3 * k,
                            kNormals ? nout + 3 * k : nullptr);
        k = group_end;
        continue;
      }
      for (; k < group_end; ++k) {
        vertexAvx2<kInfluences, kNormals>(
            palette, joints + k * kInfluences, weights + k * kInfluences, positions + 3 * k,
            normals + 3 * k, refs, piece.refs_count, amounts, k, k + 1 == count, out + 3 * k,
            kNormals ? nout + 3 * k : nullptr);
      }
    }
  }
}

// ---------------------------------------------------------------------------
// AVX-512: four vertices at a time. A matrix is one register; the four
// products M_i · (v_i spread over the columns) are summed column-wise with a
// transpose of 128-bit lanes, and the four results (x y z 0 each) are packed
// into 12 floats for one masked store.

template <int kInfluences>
BULGEKIT_AVX512 inline __m512 blendAvx512(const float* palette, const std::uint16_t* joints,
                                          const float* weights) {
  __m512 m = _mm512_mul_ps(_mm512_load_ps(palette + 16 * std::size_t{joints[0]}),
                           _mm512_set1_ps(weights[0]));
  for (int s = 1; s < kInfluences; ++s) {
    m = _mm512_fmadd_ps(_mm512_load_ps(palette + 16 * std::size_t{joints[s]}),
                        _mm512_set1_ps(weights[s]), m);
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
  c.repeat3 = _mm512_setr_epi32(0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 0, 0, 0);
  c.betas = _mm512_setr_epi32(0, 0, 0, 2, 2, 2, 4, 4, 4, 6, 6, 6, 0, 0, 0, 0);
  c.gammas = _mm512_setr_epi32(1, 1, 1, 3, 3, 3, 5, 5, 5, 7, 7, 7, 1, 1, 1, 1);
  return c;
}

// Four vertices (fewer at a piece's end: `mask` covers 3 floats per vertex,
// and the joints and weights beyond them are padding with weight 0).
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

template <int kInfluences, bool kNormals>
BULGEKIT_AVX512 inline void groupAvx512(const Avx512Constants& c, const float* palette,
                                        const std::uint16_t* joints, const float* weights,
                                        const float* positions, const float* normals,
                                        const FieldRef* refs, std::uint32_t refs_count,
                                        const float* amounts, std::size_t k, std::size_t count,
                                        float* out, float* nout) {
  const auto mask = static_cast<__mmask16>((1u << (3 * count)) - 1);
  const auto pairs = static_cast<__mmask16>((1u << (2 * count)) - 1);
  __m512 v = _mm512_maskz_loadu_ps(mask, positions);
  __m512 n = kNormals ? _mm512_maskz_loadu_ps(mask, normals) : _mm512_setzero_ps();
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
  const __m512 m0 = blendAvx512<kInfluences>(palette, joints, weights);
  const __m512 m1 = blendAvx512<kInfluences>(palette, joints + kInfluences, weights + kInfluences);
  const __m512 m2 =
      blendAvx512<kInfluences>(palette, joints + 2 * kInfluences, weights + 2 * kInfluences);
  const __m512 m3 =
      blendAvx512<kInfluences>(palette, joints + 3 * kInfluences, weights + 3 * kInfluences);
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
// each weight one register of sixteen lanes. The transform-then-blend
//   out = Σ_s w_s · (P_s · v)
// is 12 FMAs per slot for sixteen vertices, against 4 per slot per vertex
// (plus lane shuffles) above.

struct SoaConstants {
  __m512i gather_ab[3];   // component c of vertices 0..10 from the first 32 floats
  __m512i gather_c[3];    // ... completed from the last 16
  __m512i scatter_xy[3];  // output block b: x and y lanes
  __m512i scatter_z[3];   // ... completed with z
  __m512i slots_01;       // weights: slots 0 and 1 of eight vertices
  __m512i slots_23;       // slots 2 and 3
  __m512i low_halves;     // lanes 0..7 of two registers
  __m512i high_halves;    // lanes 8..15 of two registers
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
  for (int first_slot : {0, 2}) {
    for (int lane = 0; lane < 16; ++lane) {
      const int slot = first_slot + lane / 8;
      const int v = lane % 8;  // vertex within the pair of registers
      index[lane] = (v < 4 ? 0 : 16) + 4 * (v % 4) + slot;
    }
    (first_slot == 0 ? c.slots_01 : c.slots_23) = _mm512_load_si512(index);
  }
  for (int lane = 0; lane < 16; ++lane) index[lane] = lane < 8 ? lane : 16 + lane - 8;
  c.low_halves = _mm512_load_si512(index);
  for (int lane = 0; lane < 16; ++lane) index[lane] = lane < 8 ? 8 + lane : 24 + lane - 8;
  c.high_halves = _mm512_load_si512(index);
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

// Loads 16 vertices' normals (AoS) plus Σ A · normal field, as structure of arrays.
BULGEKIT_AVX512 inline Soa3 loadNormalsSoa(const SoaConstants& c, const float* at,
                                           const FieldRef* refs, std::uint32_t refs_count,
                                           const float* amounts, std::size_t k) {
  __m512 a = _mm512_loadu_ps(at);
  __m512 b = _mm512_loadu_ps(at + 16);
  __m512 d = _mm512_loadu_ps(at + 32);
  for (std::uint32_t r = 0; r < refs_count; ++r) {
    const __m512 amount = _mm512_set1_ps(amounts[refs[r].field]);
    const float* field = refs[r].normals + 3 * k;
    a = _mm512_fmadd_ps(amount, _mm512_loadu_ps(field), a);
    b = _mm512_fmadd_ps(amount, _mm512_loadu_ps(field + 16), b);
    d = _mm512_fmadd_ps(amount, _mm512_loadu_ps(field + 32), d);
  }
  return toSoa(c, a, b, d);
}

// Loads 16 vertices' positions plus Σ A · field, as structure of arrays. A
// compact field is evaluated at the rest positions, lane-parallel.
BULGEKIT_AVX512 inline Soa3 loadPositionsSoa(const SoaConstants& c, const float* at,
                                             const FieldRef* refs, std::uint32_t refs_count,
                                             const float* amounts, std::size_t k) {
  const Soa3 rest =
      toSoa(c, _mm512_loadu_ps(at), _mm512_loadu_ps(at + 16), _mm512_loadu_ps(at + 32));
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
      const float* field = ref.positions + 3 * k;
      delta = toSoa(c, _mm512_loadu_ps(field), _mm512_loadu_ps(field + 16),
                    _mm512_loadu_ps(field + 32));
    }
    p = {_mm512_fmadd_ps(amount, delta.x, p.x), _mm512_fmadd_ps(amount, delta.y, p.y),
         _mm512_fmadd_ps(amount, delta.z, p.z)};
  }
  return p;
}

template <bool kNormals>
BULGEKIT_AVX512 inline void soaGroup16(const SoaConstants& c, const float* palette,
                                       const std::uint16_t* joints, const float* weights,
                                       const float* positions, const float* normals,
                                       const FieldRef* refs, std::uint32_t refs_count,
                                       const float* amounts, std::size_t k, float* out,
                                       float* nout) {
  // Slot s of the sixteen vertices, one register per slot.
  const __m512 w0 = _mm512_loadu_ps(weights);
  const __m512 w1 = _mm512_loadu_ps(weights + 16);
  const __m512 w2 = _mm512_loadu_ps(weights + 32);
  const __m512 w3 = _mm512_loadu_ps(weights + 48);
  const __m512 u = _mm512_permutex2var_ps(w0, c.slots_01, w1);
  const __m512 v = _mm512_permutex2var_ps(w0, c.slots_23, w1);
  const __m512 u2 = _mm512_permutex2var_ps(w2, c.slots_01, w3);
  const __m512 v2 = _mm512_permutex2var_ps(w2, c.slots_23, w3);
  const __m512 slot[4] = {
      _mm512_permutex2var_ps(u, c.low_halves, u2), _mm512_permutex2var_ps(u, c.high_halves, u2),
      _mm512_permutex2var_ps(v, c.low_halves, v2), _mm512_permutex2var_ps(v, c.high_halves, v2)};

  const Soa3 p = loadPositionsSoa(c, positions, refs, refs_count, amounts, k);
  Soa3 o{};
  for (int s = 0; s < 4; ++s) {
    const float* m = palette + 16 * std::size_t{joints[s]};
    auto e = [m](int i) BULGEKIT_AVX512 { return _mm512_set1_ps(m[4 * (i / 3) + i % 3]); };
    // Row r of P_s · (x, y, z, 1), then weighted into the sum.
    __m512 row[3];
    for (int r = 0; r < 3; ++r) {
      row[r] = _mm512_fmadd_ps(
          e(r), p.x, _mm512_fmadd_ps(e(3 + r), p.y, _mm512_fmadd_ps(e(6 + r), p.z, e(9 + r))));
    }
    if (s == 0) {
      o = {_mm512_mul_ps(slot[0], row[0]), _mm512_mul_ps(slot[0], row[1]),
           _mm512_mul_ps(slot[0], row[2])};
    } else {
      o = {_mm512_fmadd_ps(slot[s], row[0], o.x), _mm512_fmadd_ps(slot[s], row[1], o.y),
           _mm512_fmadd_ps(slot[s], row[2], o.z)};
    }
  }
  storeAos(c, o, out);

  if constexpr (kNormals) {
    const Soa3 n = loadNormalsSoa(c, normals, refs, refs_count, amounts, k);
    Soa3 q{};
    for (int s = 0; s < 4; ++s) {
      const float* m = palette + 16 * std::size_t{joints[s]};
      auto e = [m](int i) BULGEKIT_AVX512 { return _mm512_set1_ps(m[4 * (i / 3) + i % 3]); };
      __m512 row[3];
      for (int r = 0; r < 3; ++r) {
        row[r] = _mm512_fmadd_ps(e(r), n.x,
                                 _mm512_fmadd_ps(e(3 + r), n.y, _mm512_mul_ps(e(6 + r), n.z)));
      }
      if (s == 0) {
        q = {_mm512_mul_ps(slot[0], row[0]), _mm512_mul_ps(slot[0], row[1]),
             _mm512_mul_ps(slot[0], row[2])};
      } else {
        q = {_mm512_fmadd_ps(slot[s], row[0], q.x), _mm512_fmadd_ps(slot[s], row[1], q.y),
             _mm512_fmadd_ps(slot[s], row[2], q.z)};
      }
    }
    const __m512 length2 =
        _mm512_fmadd_ps(q.x, q.x, _mm512_fmadd_ps(q.y, q.y, _mm512_mul_ps(q.z, q.z)));
    const __m512 inverse = inverseSqrtAvx512(length2);
    storeAos(
        c, {_mm512_mul_ps(q.x, inverse), _mm512_mul_ps(q.y, inverse), _mm512_mul_ps(q.z, inverse)},
        nout);
  }
}

template <int kInfluences, bool kNormals>
BULGEKIT_AVX512 void avx512Pieces(const FrameLayout& layout, const float* palette,
                                  const float* amounts, std::size_t first, std::size_t last,
                                  float* positions_out, float* normals_out) {
  const Avx512Constants c = avx512Constants();
  const SoaConstants soa = soaConstants();
  for (std::size_t p = first; p < last; ++p) {
    const Piece& piece = layout.pieces[p];
    const FieldRef* refs = layout.field_refs.data() + piece.refs_begin;
    const std::size_t count = piece.end - piece.begin;
    const float* positions = layout.positions + 3 * std::size_t{piece.begin};
    const float* normals = layout.normals + 3 * std::size_t{piece.begin};
    const std::uint16_t* joints = layout.joints + std::size_t{piece.begin} * kInfluences;
    const float* weights = layout.weights + std::size_t{piece.begin} * kInfluences;
    float* out = positions_out + 3 * std::size_t{piece.out_begin};
    float* nout = kNormals ? normals_out + 3 * std::size_t{piece.out_begin} : nullptr;
    auto group4 = [&](std::size_t k) BULGEKIT_AVX512 {
      groupAvx512<kInfluences, kNormals>(c, palette, joints + k * kInfluences,
                                         weights + k * kInfluences, positions + 3 * k,
                                         normals + 3 * k, refs, piece.refs_count, amounts, k, 4,
                                         out + 3 * k, kNormals ? nout + 3 * k : nullptr);
    };
    std::size_t k = 0;
    while (k + 16 <= count) {
      if (kInfluences == 4 && sameJoints16(joints + k * kInfluences)) {
        soaGroup16<kNormals>(soa, palette, joints + k * kInfluences, weights + k * kInfluences,
                             positions + 3 * k, normals + 3 * k, refs, piece.refs_count, amounts, k,
                             out + 3 * k, kNormals ? nout + 3 * k : nullptr);
      } else {
        for (std::size_t g = 0; g < 16; g += 4) group4(k + g);
      }
      k += 16;
    }
    for (; k + 4 <= count; k += 4) group4(k);
    if (k < count) {
      // The last one to three vertices: pad their influences with weight 0 on
      // joint 0 rather than read past the arrays.
      const std::size_t rest = count - k;
      std::uint16_t tail_joints[4 * kInfluences] = {};
      float tail_weights[4 * kInfluences] = {};
      std::memcpy(tail_joints, joints + k * kInfluences,
                  rest * kInfluences * sizeof(std::uint16_t));
      std::memcpy(tail_weights, weights + k * kInfluences, rest * kInfluences * sizeof(float));
      groupAvx512<kInfluences, kNormals>(c, palette, tail_joints, tail_weights, positions + 3 * k,
                                         normals + 3 * k, refs, piece.refs_count, amounts, k, rest,
                                         out + 3 * k, kNormals ? nout + 3 * k : nullptr);
    }
  }
}

#endif  // x86

using PiecesFn = void (*)(const FrameLayout&, const float*, const float*, std::size_t, std::size_t,
                          float*, float*);

template <template <int, bool> class Family>
PiecesFn choose(int influences, bool normals) {
  if (influences == 8) return normals ? Family<8, true>::fn : Family<8, false>::fn;
  return normals ? Family<4, true>::fn : Family<4, false>::fn;
}

template <int kInfluences, bool kNormals>
struct ScalarFamily {
  static constexpr PiecesFn fn = scalarPieces<kInfluences, kNormals>;
};
#ifdef BULGEKIT_X86
template <int kInfluences, bool kNormals>
struct Avx2Family {
  static constexpr PiecesFn fn = avx2Pieces<kInfluences, kNormals>;
};
template <int kInfluences, bool kNormals>
struct Avx512Family {
  static constexpr PiecesFn fn = avx512Pieces<kInfluences, kNormals>;
};
#endif

}  // namespace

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

void runKernel(Kernel kernel, const FrameLayout& layout, const float* palette, const float* amounts,
               std::size_t first, std::size_t last, float* positions_out, float* normals_out) {
  const bool normals = normals_out != nullptr;
  PiecesFn fn = choose<ScalarFamily>(layout.influences, normals);
#ifdef BULGEKIT_X86
  if (kernel == Kernel::kAvx512) fn = choose<Avx512Family>(layout.influences, normals);
  if (kernel == Kernel::kAvx2) fn = choose<Avx2Family>(layout.influences, normals);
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
