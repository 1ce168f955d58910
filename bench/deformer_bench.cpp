// The deformer's figures (docs/deformer.md, "Performance"), as ratios within one
// run. Every frame benchmark runs once per kernel tier the CPU has (TIER is
// scalar, avx2 or avx512), so a machine with AVX-512 shows the AVX2 figures too:
//
//   BM_FrameNoBulge/TIER/threads:N      one frame, 1M vertices, 4 influences, 64 joints,
//                                       no bulge, positions only
//   BM_FrameNoBulgeNormals/TIER/...     the same with normals
//   BM_FrameNoBulgeMixedJoints/TIER/... the same where no 8 neighbours share their joints
//                                       (the kernels' general path; same bytes)
//   BM_FrameBulge16/TIER/...            the first mesh and pose with 16 bulged joints
//   BM_FrameBound/TIER/...              the no-bulge frame's bytes (positions, joint
//                                       indices, weights in; positions out) moved with
//                                       trivial arithmetic, compiled for the same tier
//   BM_FrameBoundNormals/TIER/...       the same plus the normals in and out
//   BM_FrameBoundMixedJoints/TIER/...   the mixed mesh's bytes (its order is cut into
//                                       short runs, so they include each vertex's original
//                                       index)
//   BM_FrameBoundBulge16/TIER/...       the bound plus the 16 bulge fields' bytes in
//   BM_Bind/threads:N                   binding 1M vertices, one bulged joint, freed pages kept
//   BM_BindColdPages/threads:N          the same with fresh pages from the kernel every time
//   BM_BindAllVertices/threads:N        the same when every vertex is under the bulge
//
// Targets, for every tier: NoBulge >= 0.8 x Bound in speed (0.7 with normals);
// Bulge16 >= 0.75 x BoundBulge16 and <= 1.25 x NoBulge in time; two threads >=
// 0.8 x the two-thread bound; MixedJoints >= 0.7 x its bound; Bind < 50 ms.
// Compare the Time column (wall clock): the CPU column counts the main thread
// only, not the pool's worker.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <memory>
#include <numbers>
#include <span>
#include <string>
#include <vector>

#include "bench_support.h"
#include "bulgekit/deformer.h"
#include "bulgekit/thread_pool.h"
#include "deformer_internal.h"
#include "tube_triangles.h"

namespace {

using namespace bulgekit;

constexpr std::size_t kVertices = std::size_t{1} << 20;
constexpr int kJoints = 64;
constexpr int kSegments = 64;  // vertices per ring
constexpr float kRadius = 0.3f;

ThreadPool& pool(std::int64_t threads) {
  static ThreadPool one(1);
  static ThreadPool two(2);
  return threads >= 2 ? two : one;
}

Definition generic() {
  return {"Generic",
          5,
          {Section{0, {{0, 0, 0.008335}, {0.5, 0.5, 0.25}, {1, 1, 0}}},
           Section{180, {{0, 0, 0}, {1, 1, 0}}}}};
}

Catalogue catalogue() {
  Catalogue c;
  c.definitions.push_back(generic());
  return c;
}

// A chain of joints one unit apart along +Y, local axes the world's.
Skeleton chainSkeleton(int joints) {
  Skeleton skeleton;
  for (int j = 0; j < joints; ++j) {
    RigJoint joint;
    joint.name = "joint" + std::to_string(j);
    joint.parent = j - 1;
    if (j + 1 < joints) joint.children = {j + 1};
    joint.inverse_bind = kIdentity;
    joint.inverse_bind[13] = -static_cast<double>(j);
    skeleton.joints.push_back(joint);
  }
  return skeleton;
}

// A tube of `vertices` vertices in rings along the chain (ring by ring, as a
// modeller would build it), with indexed triangles and radial normals. Vertex
// weights: `weigh(y, joints, weights)` fills 4 slots.
template <class Weigh>
SkinnedMesh tube(std::size_t vertices, double height, Weigh weigh) {
  SkinnedMesh mesh;
  const std::size_t rings = vertices / kSegments;
  mesh.positions.reserve(3 * vertices);
  mesh.normals.reserve(3 * vertices);
  mesh.joints.reserve(4 * vertices);
  mesh.weights.reserve(4 * vertices);
  for (std::size_t r = 0; r < rings; ++r) {
    const double y = height * (static_cast<double>(r) + 0.5) / static_cast<double>(rings);
    std::uint16_t joints[4];
    float weights[4];
    weigh(y, joints, weights);
    for (int s = 0; s < kSegments; ++s) {
      const double angle = 2 * std::numbers::pi * s / kSegments;
      const auto c = static_cast<float>(std::cos(angle));
      const auto n = static_cast<float>(std::sin(angle));
      mesh.positions.insert(mesh.positions.end(),
                            {kRadius * n, static_cast<float>(y), kRadius * c});
      mesh.normals.insert(mesh.normals.end(), {n, 0.0f, c});
      mesh.joints.insert(mesh.joints.end(), joints, joints + 4);
      mesh.weights.insert(mesh.weights.end(), weights, weights + 4);
    }
  }
  bulgekit::fixtures::appendTubeTriangles(mesh.indices, static_cast<std::uint32_t>(rings),
                                          static_cast<std::uint32_t>(kSegments));
  return mesh;
}

// The frame mesh: every vertex has four non-zero weights, on the joints
// before, at, after and two after the bone it sits on.
SkinnedMesh frameMesh() {
  return tube(kVertices, kJoints, [](double y, std::uint16_t* joints, float* weights) {
    const int k = std::min(kJoints - 1, static_cast<int>(y));
    const double f = y - k;
    const double raw[4] = {0.15 * (1 - f) + 0.02, 0.6 * (1 - f) + 0.2, 0.6 * f + 0.2,
                           0.15 * f + 0.02};
    const double total = raw[0] + raw[1] + raw[2] + raw[3];
    for (int s = 0; s < 4; ++s) {
      joints[s] = static_cast<std::uint16_t>(std::clamp(k - 1 + s, 0, kJoints - 1));
      weights[s] = static_cast<float>(raw[s] / total);
    }
  });
}

// A pose that bends every joint a little about Z, accumulating down the
// chain as an animation would: joint j's global rotation is R_j and its
// position P_j = P_{j-1} + R_{j-1} · (0, 1, 0); its skinning matrix is the
// global transform times the inverse bind (a translation by -j along Y).
Pose framePose() {
  Pose pose;
  double angle = 0;
  double x = 0;
  double y = 0;
  for (int j = 0; j < kJoints; ++j) {
    const double c = std::cos(angle);
    const double s = std::sin(angle);
    const double jy = static_cast<double>(j);
    pose.skinning.push_back({c, s, 0, 0, -s, c, 0, 0, 0, 0, 1, 0, x + s * jy, y - c * jy, 0, 1});
    x -= s;
    y += c;
    angle += 0.05 * std::sin(j * 0.7);
  }
  return pose;
}

// The frame mesh with every other vertex of a ring on the joints one before
// (so that no 16 neighbours share their joints): the kernels' general path.
SkinnedMesh mixedMesh() {
  SkinnedMesh mesh = frameMesh();
  for (std::size_t v = 1; v < mesh.vertexCount(); v += 2) {
    for (std::size_t s = 0; s < 4; ++s) {
      std::uint16_t& joint = mesh.joints[4 * v + s];
      if (joint > 0) --joint;
    }
  }
  return mesh;
}

struct FrameRig {
  BoundMesh plain;
  BoundMesh mixed;
  BoundMesh bulged;
  Pose pose;
  std::vector<float> amounts;
  std::vector<float> positions;
  std::vector<float> normals;
};

FrameRig& frameRig() {
  static FrameRig* rig = [] {
    auto* r = new FrameRig;
    const SkinnedMesh mesh = frameMesh();
    Skeleton skeleton = chainSkeleton(kJoints);
    BindOptions options;
    options.pool = &pool(2);
    options.dense_fields = false;
    r->plain = bindMesh(skeleton, mesh, catalogue(), options).bound;
    r->mixed = bindMesh(skeleton, mixedMesh(), catalogue(), options).bound;
    // Every fourth joint bulged: 2, 6, ..., 62 (16 joints, each with a child).
    for (int j = 2; j < kJoints; j += 4) {
      BulgeAttributes bulge;
      bulge.code = 5;
      skeleton.joints[static_cast<std::size_t>(j)].bulge = bulge;
    }
    r->bulged = bindMesh(skeleton, mesh, catalogue(), options).bound;
    r->pose = framePose();
    r->amounts.assign(r->bulged.fields.size(), 0.7f);
    r->positions.resize(3 * kVertices);
    r->normals.resize(3 * kVertices);
    return r;
  }();
  return *rig;
}

// The kernel tiers this CPU can run, each measured in the same run so that a
// machine with AVX-512 also shows the AVX2 figures (docs/deformer.md).
struct Tier {
  Kernel kernel;
  const char* name;
};
constexpr Tier kTiers[] = {
    {Kernel::kScalar, "scalar"}, {Kernel::kAvx2, "avx2"}, {Kernel::kAvx512, "avx512"}};

// Positions, joint indices, weights in, positions out; the fields; the
// normals in and out; and the original index of each vertex of a scattered
// piece.
std::int64_t frameBytes(const detail::FrameLayout& layout, bool fields, bool normals) {
  const auto n = static_cast<std::int64_t>(layout.vertex_count);
  std::int64_t bytes = n * (3 * 4 + 4 * 2 + 4 * 4 + 3 * 4);
  if (fields) bytes += static_cast<std::int64_t>(layout.field_floats) * 4;
  if (normals) bytes += n * (3 * 4 + 3 * 4);
  for (const detail::Piece& piece : layout.pieces) {
    if (piece.scattered) bytes += 4 * static_cast<std::int64_t>(piece.end - piece.begin);
  }
  return bytes;
}

// Bytes moved per second of wall-clock time (SetBytesProcessed would divide by
// the main thread's CPU time, which leaves out the pool's other thread).
void reportBytes(benchmark::State& state, std::chrono::steady_clock::time_point start,
                 std::int64_t bytes_per_iteration) {
  const std::chrono::duration<double> wall = std::chrono::steady_clock::now() - start;
  state.counters["GB/s"] = static_cast<double>(bytes_per_iteration) *
                           static_cast<double>(state.iterations()) / wall.count() / 1e9;
}

void runFrame(benchmark::State& state, Kernel kernel, const BoundMesh& bound,
              std::span<const float> amounts, bool normals) {
  FrameRig& rig = frameRig();
  ThreadPool& threads = pool(state.range(0));
  FrameScratch scratch;
  std::span<float> normals_out;
  if (normals) normals_out = rig.normals;
  const auto start = std::chrono::steady_clock::now();
  for (auto _ : state) {
    const bool ok = deformFrameWith(kernel, bound, rig.pose, amounts, rig.positions, normals_out,
                                    threads, scratch);
    benchmark::DoNotOptimize(ok);
    benchmark::ClobberMemory();
  }
  reportBytes(state, start, frameBytes(detail::frameLayout(bound), !amounts.empty(), normals));
}

// The bound: the same pieces, reading every byte the frame reads and writing
// what it writes, with an add where the frame has its arithmetic. Joint
// indices and weights are summed as integers so that the compiler vectorises
// the loop without reassociating floats. Compiled once per tier, so that each
// tier is compared with a probe that uses the same instructions. A piece's
// vertices in the blocked arrays (deformer_internal.h) lie within the blocks
// around [3·begin, 3·end) and [4·begin, 4·end); the probe reads those ranges,
// as many bytes as the frame, in the same stretch of memory.
template <bool kNormals>
[[gnu::always_inline]] inline void boundPiecesBody(const detail::FrameLayout& layout,
                                                   const float* amounts, std::size_t first,
                                                   std::size_t last, float* out, float* nout) {
  for (std::size_t p = first; p < last; ++p) {
    const detail::Piece& piece = layout.pieces[p];
    const std::size_t begin = piece.begin;
    const std::size_t count = piece.end - piece.begin;
    const std::uint16_t* joints = layout.joints + 4 * begin;
    std::uint32_t sum = 0;
    const float* weights = layout.weights + 4 * begin;
    for (std::size_t i = 0; i < 4 * count; ++i) {
      sum += joints[i] + (std::bit_cast<std::uint32_t>(weights[i]) >> 16);
    }
    const float bias = static_cast<float>(sum & 1) * 1e-30f;
    const float* positions = layout.positions + 3 * begin;
    // A scattered piece goes through a buffer and the order, as in the frame.
    alignas(64) float buffer[3 * detail::kMaxPieceLength];
    alignas(64) float normal_buffer[3 * detail::kMaxPieceLength];
    float* o = piece.scattered ? buffer : out + 3 * std::size_t{piece.out_begin};
    float* no = kNormals
                    ? (piece.scattered ? normal_buffer : nout + 3 * std::size_t{piece.out_begin})
                    : nullptr;
    const detail::FieldRef* refs = layout.field_refs.data() + piece.refs_begin;
    // One pass over the piece, as the frame makes, for the usual one field.
    // A compact field (2 floats a vertex) is summed like the weights.
    float field_bias = 0;
    for (std::uint32_t r = 0; r < piece.refs_count; ++r) {
      if (!refs[r].compact) continue;
      std::uint32_t bits = 0;
      for (std::size_t i = 0; i < 2 * count; ++i) {
        bits += std::bit_cast<std::uint32_t>(refs[r].positions[i]) >> 16;
      }
      field_bias += static_cast<float>(bits & 1) * 1e-30f;
    }
    const detail::FieldRef* full = nullptr;
    std::uint32_t full_count = 0;
    for (std::uint32_t r = 0; r < piece.refs_count; ++r) {
      if (refs[r].compact) continue;
      if (full == nullptr) full = &refs[r];
      ++full_count;
    }
    if (full_count == 0) {
      for (std::size_t i = 0; i < 3 * count; ++i) o[i] = positions[i] + bias + field_bias;
    } else if (full_count == 1) {
      const float a = amounts[full->field];
      const float* field = full->positions;
      for (std::size_t i = 0; i < 3 * count; ++i) {
        o[i] = positions[i] + bias + field_bias + a * field[i];
      }
    } else {
      for (std::size_t i = 0; i < 3 * count; ++i) o[i] = positions[i] + bias + field_bias;
      for (std::uint32_t r = 0; r < piece.refs_count; ++r) {
        if (refs[r].compact) continue;
        const float a = amounts[refs[r].field];
        const float* field = refs[r].positions;
        for (std::size_t i = 0; i < 3 * count; ++i) o[i] += a * field[i];
      }
    }
    if constexpr (kNormals) {
      const float* normals = layout.normals + 3 * begin;
      for (std::size_t i = 0; i < 3 * count; ++i) no[i] = normals[i] + bias;
    }
    if (piece.scattered) {
      for (std::size_t i = 0; i < count; ++i) {
        std::memcpy(out + 3 * std::size_t{layout.order[begin + i]}, buffer + 3 * i,
                    3 * sizeof(float));
        if constexpr (kNormals) {
          std::memcpy(nout + 3 * std::size_t{layout.order[begin + i]}, normal_buffer + 3 * i,
                      3 * sizeof(float));
        }
      }
    }
  }
}

using BoundFn = void (*)(const detail::FrameLayout&, const float*, std::size_t, std::size_t, float*,
                         float*);

template <bool kNormals>
void boundScalar(const detail::FrameLayout& layout, const float* amounts, std::size_t first,
                 std::size_t last, float* out, float* nout) {
  boundPiecesBody<kNormals>(layout, amounts, first, last, out, nout);
}
template <bool kNormals>
__attribute__((target("avx2,fma"))) void boundAvx2(const detail::FrameLayout& layout,
                                                   const float* amounts, std::size_t first,
                                                   std::size_t last, float* out, float* nout) {
  boundPiecesBody<kNormals>(layout, amounts, first, last, out, nout);
}
template <bool kNormals>
__attribute__((target("avx512f,avx512bw,avx2,fma"))) void boundAvx512(
    const detail::FrameLayout& layout, const float* amounts, std::size_t first, std::size_t last,
    float* out, float* nout) {
  boundPiecesBody<kNormals>(layout, amounts, first, last, out, nout);
}

BoundFn boundFor(Kernel kernel, bool normals) {
  switch (kernel) {
    case Kernel::kAvx512:
      return normals ? boundAvx512<true> : boundAvx512<false>;
    case Kernel::kAvx2:
      return normals ? boundAvx2<true> : boundAvx2<false>;
    default:
      return normals ? boundScalar<true> : boundScalar<false>;
  }
}

void runBound(benchmark::State& state, Kernel kernel, const BoundMesh& bound,
              std::span<const float> amounts, bool normals) {
  FrameRig& rig = frameRig();
  ThreadPool& threads = pool(state.range(0));
  const detail::FrameLayout layout = detail::frameLayout(bound);
  const std::size_t grain = std::max<std::size_t>(1, layout.pieces.size() * 16384 / kVertices);
  float* out = rig.positions.data();
  float* nout = normals ? rig.normals.data() : nullptr;
  const BoundFn probe = boundFor(kernel, normals);
  const auto start = std::chrono::steady_clock::now();
  for (auto _ : state) {
    threads.parallelFor(layout.pieces.size(), grain, [&](std::size_t first, std::size_t last) {
      probe(layout, amounts.data(), first, last, out, nout);
    });
    benchmark::ClobberMemory();
  }
  reportBytes(state, start, frameBytes(layout, !amounts.empty(), normals));
}

// Each frame benchmark and its bound: the rig's mesh, whether its bulges are
// on (the 16 bulged joints' amounts) and whether normals are wanted.
enum class RigMesh { kPlain, kMixed, kBulged };
struct FrameCase {
  const char* frame;
  const char* bound;
  RigMesh mesh;
  bool normals;
};
constexpr FrameCase kFrameCases[] = {
    {"BM_FrameNoBulge", "BM_FrameBound", RigMesh::kPlain, false},
    {"BM_FrameNoBulgeNormals", "BM_FrameBoundNormals", RigMesh::kPlain, true},
    // The same bytes as the no-bulge frame, but no sixteen neighbours share
    // their joints.
    {"BM_FrameNoBulgeMixedJoints", "BM_FrameBoundMixedJoints", RigMesh::kMixed, false},
    {"BM_FrameBulge16", "BM_FrameBoundBulge16", RigMesh::kBulged, false},
};

void frameCase(benchmark::State& state, Kernel kernel, FrameCase c, bool bound) {
  FrameRig& rig = frameRig();
  const BoundMesh& mesh = c.mesh == RigMesh::kPlain   ? rig.plain
                          : c.mesh == RigMesh::kMixed ? rig.mixed
                                                      : rig.bulged;
  std::span<const float> amounts;
  if (c.mesh == RigMesh::kBulged) {
    if (rig.bulged.fields.size() != 16) {
      state.SkipWithError("the rig did not bind 16 bulged joints");
      return;
    }
    amounts = rig.amounts;
  }
  if (bound) {
    runBound(state, kernel, mesh, amounts, c.normals);
    return;
  }
  runFrame(state, kernel, mesh, amounts, c.normals);
  if (!amounts.empty()) {
    // Field bytes read per vertex (12 per full field, 8 per compact one).
    state.counters["field_bytes_per_vertex"] =
        4.0 * static_cast<double>(detail::frameLayout(mesh).field_floats) / kVertices;
  }
}

// Binds `mesh` to `skeleton`, whose one bulged joint must come out as one
// field (over `vertices` vertices, unless 0), once per iteration.
void bindEachIteration(benchmark::State& state, const SkinnedMesh& mesh, const Skeleton& skeleton,
                       std::size_t vertices) {
  static const Catalogue definitions = catalogue();
  BindOptions options;
  options.pool = &pool(state.range(0));
  for (auto _ : state) {
    BindResult result = bindMesh(skeleton, mesh, definitions, options);
    if (result.bound.fields.size() != 1 ||
        (vertices != 0 && result.bound.fields[0].vertex_count != vertices)) {
      state.SkipWithError("binding did not give the one field expected");
      return;
    }
    benchmark::DoNotOptimize(result);
  }
}

// Binding the frame's mesh (1M vertices, 64 joints, 2M triangles) with one
// bulged joint, as a bake would: dense morph-target fields are produced. The
// joint's bulge covers the vertices that weigh on it (1/16 of the mesh).
void runBind(benchmark::State& state) {
  static const SkinnedMesh mesh = frameMesh();
  static const Skeleton skeleton = [] {
    Skeleton s = chainSkeleton(kJoints);
    BulgeAttributes bulge;
    bulge.code = 5;
    s.joints[30].bulge = bulge;
    return s;
  }();
  bindEachIteration(state, mesh, skeleton, 0);
}

// Binding as a long-running process (bulge serve) rebinds: the allocator
// keeps the pages an earlier bind freed, as in the format benchmarks.
void BM_Bind(benchmark::State& state) {
  const bench::KeepFreedPages keep;
  runBind(state);
}

// The same with every bind's ~80 MB of output supplied by the kernel anew, as
// in a one-shot `bulge bake`: on a virtual machine, page faults and zeroing
// cost about as much as the binding itself, and vary with the host's load.
void BM_BindColdPages(benchmark::State& state) {
  runBind(state);
}

// The worst case: every one of the 1M vertices weighs on the bulged joint,
// whose definition has two sections (so θ is computed for each), and all 2M
// triangles move (so every vertex gets a normal delta).
void BM_BindAllVertices(benchmark::State& state) {
  static const SkinnedMesh mesh =
      tube(kVertices, 1.0, [](double y, std::uint16_t* joints, float* weights) {
        const auto f = static_cast<float>(y);
        const std::uint16_t j[4] = {0, 1, 2, 0};
        const float w[4] = {0.6f + 0.3f * (1 - f), 0.3f * f, 0.1f, 0.0f};
        std::memcpy(joints, j, sizeof j);
        std::memcpy(weights, w, sizeof w);
      });
  static const Skeleton skeleton = [] {
    Skeleton s = chainSkeleton(3);
    BulgeAttributes bulge;
    bulge.code = 5;
    s.joints[0].bulge = bulge;
    return s;
  }();
  bindEachIteration(state, mesh, skeleton, kVertices);
}

void threadArgs(benchmark::internal::Benchmark* b) {
  // No UseRealTime(): it would add "/real_time" to the names. The Time column
  // is wall-clock time all the same; compare that one (CPU is the main
  // thread's only).
  b->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
}

BENCHMARK(BM_Bind)->Apply(threadArgs);
BENCHMARK(BM_BindColdPages)->Apply(threadArgs);
BENCHMARK(BM_BindAllVertices)->Apply(threadArgs);

// Every frame benchmark once per tier, named BM_Frame<What>/<tier>/threads:N.
[[maybe_unused]] const bool kFramesRegistered = [] {
  for (const Tier& tier : kTiers) {
    if (!kernelAvailable(tier.kernel)) continue;
    for (const FrameCase& c : kFrameCases) {
      for (const bool bound : {true, false}) {
        const std::string name = std::string(bound ? c.bound : c.frame) + "/" + tier.name;
        benchmark::RegisterBenchmark(name.c_str(), frameCase, tier.kernel, c, bound)
            ->Apply(threadArgs);
      }
    }
  }
  return true;
}();

}  // namespace
