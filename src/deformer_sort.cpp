// The binding's pass over the vertices' slots and the internal order it
// sorts them into (docs/deformer.md, "Data layout"): one scan for what every
// field needs to know, then a counting sort that copies each vertex, its
// slots in canonical order, where the frame will read it.
#include <cstring>
#include <limits>

#include "deformer_bind.h"

namespace bulgekit::detail {

namespace {

// A vertex's influence slots in a canonical order: by joint, used slots
// before unused ones (weight 0), an unused slot naming the vertex's first
// used joint. Vertices that weigh on the same joints then have the same
// joint in every slot, which the SIMD kernels exploit; the sum is the same
// up to rounding. Unused slots may name any joint, even none of the skin's.
// Each slot is packed into one integer key (joint, unused, weight bits) and
// the keys sorted by a branch-free network: this runs once per vertex.
[[gnu::always_inline]] inline void canonicalSlots(const std::uint16_t* joints, const float* weights,
                                                  std::size_t influences, std::size_t joint_count,
                                                  std::uint16_t* joints_out, float* weights_out) {
  std::uint32_t lowest = std::numeric_limits<std::uint32_t>::max();
  for (std::size_t s = 0; s < influences; ++s) {
    if (weights[s] != 0) lowest = std::min<std::uint32_t>(lowest, joints[s]);
  }
  if (lowest >= joint_count) lowest = 0;
  std::uint64_t keys[8];
  for (std::size_t s = 0; s < influences; ++s) {
    const bool used = weights[s] != 0;
    const std::uint64_t joint = used ? joints[s] : lowest;
    std::uint32_t bits;
    std::memcpy(&bits, &weights[s], sizeof bits);
    keys[s] = joint << 33 | std::uint64_t{used ? 0u : 1u} << 32 | bits;
  }
  auto exchange = [&](int a, int b) {
    const std::uint64_t low = std::min(keys[a], keys[b]);
    keys[b] = std::max(keys[a], keys[b]);
    keys[a] = low;
  };
  if (influences == 4) {
    exchange(0, 1);
    exchange(2, 3);
    exchange(0, 2);
    exchange(1, 3);
    exchange(1, 2);
  } else {
    for (std::size_t s = 1; s < influences; ++s) {
      for (std::size_t at = s; at > 0 && keys[at - 1] > keys[at]; --at) {
        std::swap(keys[at - 1], keys[at]);
      }
    }
  }
  for (std::size_t s = 0; s < influences; ++s) {
    joints_out[s] = static_cast<std::uint16_t>(keys[s] >> 33);
    const auto bits = static_cast<std::uint32_t>(keys[s]);
    std::memcpy(&weights_out[s * kBlock], &bits, sizeof bits);
  }
}

// canonicalSlots for 4 influences, the usual case, without a branch: it runs
// once per vertex, and the float compares of the general version (which must
// treat NaN as used) cost two branches a slot. A weight is used when its bits
// are neither +0 nor −0, which is what `weight != 0` says, NaN included, so
// the result is the same.
void canonicalSlots4(const std::uint16_t* joints, const float* weights, std::size_t joint_count,
                     std::uint16_t* joints_out, float* weights_out) {
  std::uint32_t bits[4];
  std::memcpy(bits, weights, sizeof bits);
  bool used[4];
  std::uint32_t lowest = std::numeric_limits<std::uint32_t>::max();
  for (int s = 0; s < 4; ++s) {
    used[s] = (bits[s] << 1) != 0;
    lowest = std::min(
        lowest, used[s] ? std::uint32_t{joints[s]} : std::numeric_limits<std::uint32_t>::max());
  }
  if (lowest >= joint_count) lowest = 0;
  std::uint64_t keys[4];
  for (int s = 0; s < 4; ++s) {
    const std::uint64_t joint = used[s] ? joints[s] : lowest;
    keys[s] = joint << 33 | std::uint64_t{used[s] ? 0u : 1u} << 32 | bits[s];
  }
  auto exchange = [&](int a, int b) {
    const std::uint64_t low = std::min(keys[a], keys[b]);
    keys[b] = std::max(keys[a], keys[b]);
    keys[a] = low;
  };
  exchange(0, 1);
  exchange(2, 3);
  exchange(0, 2);
  exchange(1, 3);
  exchange(1, 2);
  for (int s = 0; s < 4; ++s) {
    joints_out[s] = static_cast<std::uint16_t>(keys[s] >> 33);
    const auto out = static_cast<std::uint32_t>(keys[s]);
    std::memcpy(&weights_out[s * kBlock], &out, sizeof out);
  }
}

// Vertices are scanned and sorted in chunks of this many, each chunk with
// its own counts, so that threads can share the sort.
constexpr std::size_t kSortChunk = 65536;

// scanVertices over vertices [first, last); kInfluences is the count of
// influences when it is the usual 4 (so the slot loop unrolls), 0 otherwise.
// Everything is read through local pointers: the byte stores may alias
// anything, and would otherwise make the compiler reload every vector's data
// pointer for every vertex. Returns whether a slot weighs on a joint the
// skeleton lacks.
template <std::size_t kInfluences>
bool scanChunk(const SkinnedMeshView& mesh, std::size_t first, std::size_t last,
               std::size_t influences, std::size_t joint_count, const std::uint8_t* is_bulged,
               VertexScan& scan, std::uint32_t* counts) {
  const std::size_t slots = kInfluences != 0 ? kInfluences : influences;
  const float* weights = mesh.weights.data();
  const std::uint16_t* joints = mesh.joints.data();
  std::uint16_t* dominant = scan.dominant.data();
  std::uint8_t* bulged = scan.bulged.data();
  const std::size_t sort_joints = scan.sort_joints;
  bool stray = false;
  for (std::size_t v = first; v < last; ++v) {
    const float* w = weights + v * slots;
    const std::uint16_t* j = joints + v * slots;
    std::size_t best = 0;
    std::uint8_t named = 0;
    for (std::size_t s = 0; s < slots; ++s) {
      if (w[s] > w[best]) best = s;
      named |= is_bulged[j[s]];
      std::uint32_t bits;
      std::memcpy(&bits, &w[s], sizeof bits);
      // (bits << 1) != 0 is w[s] != 0 (NaN included) without a branch.
      stray |= j[s] >= joint_count && (bits << 1) != 0;
    }
    const std::uint16_t joint = j[best] < sort_joints ? j[best] : 0;
    dominant[v] = joint;
    ++counts[joint];
    bulged[v] = named;
  }
  return stray;
}

}  // namespace

VertexScan scanVertices(const SkinnedMeshView& mesh, std::size_t joint_count,
                        const std::vector<std::uint8_t>& is_bulged, ThreadPool* pool) {
  const std::size_t n = mesh.vertexCount();
  const auto influences = static_cast<std::size_t>(mesh.influences);
  VertexScan scan;
  // Joints the skeleton lacks sort as joint 0 (a skeleton without joints
  // still has that one).
  scan.sort_joints = std::max<std::size_t>(joint_count, 1);
  scan.dominant = Buffer<std::uint16_t>(n);
  scan.bulged = Buffer<std::uint8_t>(n);
  const std::size_t chunks = (n + kSortChunk - 1) / kSortChunk;
  scan.counts.assign(chunks * scan.sort_joints, 0);
  std::vector<std::uint8_t> stray(chunks, 0);
  forChunks(pool, n, kSortChunk, [&](std::size_t first, std::size_t last) {
    std::uint32_t* counts = scan.counts.data() + first / kSortChunk * scan.sort_joints;
    const bool chunk_stray =
        influences == 4
            ? scanChunk<4>(mesh, first, last, 4, joint_count, is_bulged.data(), scan, counts)
            : scanChunk<0>(mesh, first, last, influences, joint_count, is_bulged.data(), scan,
                           counts);
    stray[first / kSortChunk] = chunk_stray ? 1 : 0;
  });
  scan.stray = std::find(stray.begin(), stray.end(), 1) != stray.end();
  return scan;
}

namespace {

// sortVertices over vertices [first, last), `slot` the chunk's next
// internal index per joint; kInfluences and the local pointers as in
// scanChunk (memcpy counts as a byte store).
template <std::size_t kInfluences>
void sortChunk(const SkinnedMeshView& mesh, std::size_t first, std::size_t last,
               std::size_t influences, std::size_t joint_count, const VertexScan& scan,
               const float* rest_normal_sums, std::uint32_t* slot, BoundData& data) {
  const std::size_t slots = kInfluences != 0 ? kInfluences : influences;
  const float* positions = mesh.positions.data();
  const float* normals = mesh.normals.empty() ? nullptr : mesh.normals.data();
  const std::uint16_t* joints = mesh.joints.data();
  const float* weights = mesh.weights.data();
  const std::uint16_t* dominant = scan.dominant.data();
  std::uint32_t* order = data.order.data();
  float* positions_out = data.positions.data();
  float* normals_out = data.normals.data();
  std::uint16_t* joints_out = data.joints.data();
  float* weights_out = data.weights.data();
  for (std::size_t v = first; v < last; ++v) {
    const std::size_t i = slot[dominant[v]]++;
    order[i] = static_cast<std::uint32_t>(v);
    const std::size_t at = vectorAt(i);
    storeBlocked(positions_out + at, load3(positions + 3 * v));
    Vec3 normal{};
    if (normals != nullptr) {
      normal = load3(normals + 3 * v);
    } else if (rest_normal_sums != nullptr) {
      normal = unit(load3(rest_normal_sums + 3 * v));
    }
    storeBlocked(normals_out + at, normal);
    if constexpr (kInfluences == 4) {
      canonicalSlots4(joints + 4 * v, weights + 4 * v, joint_count, joints_out + 4 * i,
                      weights_out + weightAt(i, 4));
    } else {
      canonicalSlots(joints + v * slots, weights + v * slots, slots, joint_count,
                     joints_out + i * slots, weights_out + weightAt(i, slots));
    }
  }
}

}  // namespace

// Internal order: vertices stably sorted by the joint they weigh on most, so
// that each bulged joint's vertices lie together and its field is stored as a
// few contiguous ranges. A counting sort (linear time) whose scatter also
// copies each vertex into internal order (positions, normals, canonical
// slots): the mesh is then read once, front to back, instead of gathered
// through the order afterwards. Each chunk of the scan starts each joint's
// vertices where the previous chunks' end, so the order is the same stable
// one for any thread count, and threads sort chunks of their own.
void sortVertices(const SkinnedMeshView& mesh, const VertexScan& scan, std::size_t joint_count,
                  const float* rest_normal_sums, ThreadPool* pool, BoundData& data) {
  const std::size_t n = mesh.vertexCount();
  const auto influences = static_cast<std::size_t>(mesh.influences);
  const std::size_t sort_joints = scan.sort_joints;
  const std::size_t chunks = (n + kSortChunk - 1) / kSortChunk;
  std::vector<std::uint32_t> next(chunks * sort_joints);
  std::uint32_t at = 0;
  for (std::size_t j = 0; j < sort_joints; ++j) {
    for (std::size_t c = 0; c < chunks; ++c) {
      next[c * sort_joints + j] = at;
      at += scan.counts[c * sort_joints + j];
    }
  }
  data.order = Buffer<std::uint32_t>(n);
  data.positions = Buffer<float>(blockedFloats(n, 3));
  data.normals = Buffer<float>(blockedFloats(n, 3));
  data.joints = Buffer<std::uint16_t>(influences * n);
  data.weights = Buffer<float>(blockedFloats(n, influences));
  // The last block's unused lanes, which whole-block loads read.
  const std::size_t last_block = n / kBlock * kBlock;
  if (last_block < n) {
    const std::size_t vectors = vectorAt(last_block);
    std::fill_n(data.positions.data() + vectors, data.positions.size() - vectors, 0.0f);
    std::fill_n(data.normals.data() + vectors, data.normals.size() - vectors, 0.0f);
    const std::size_t weights = weightAt(last_block, influences);
    std::fill_n(data.weights.data() + weights, data.weights.size() - weights, 0.0f);
  }
  forChunks(pool, n, kSortChunk, [&](std::size_t first, std::size_t last) {
    std::uint32_t* slot = next.data() + first / kSortChunk * sort_joints;
    if (influences == 4) {
      sortChunk<4>(mesh, first, last, 4, joint_count, scan, rest_normal_sums, slot, data);
    } else {
      sortChunk<0>(mesh, first, last, influences, joint_count, scan, rest_normal_sums, slot, data);
    }
  });
}

}  // namespace bulgekit::detail
