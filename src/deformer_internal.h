// The deformer's bound data and the frame's layout (internal): what binding
// builds and the kernels read (docs/deformer.md, "Data layout"). Tests and
// benchmarks include it to look at the layout; it is not an API.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "bulgekit/deformer.h"
#include "deformer_buffer.h"

namespace bulgekit {
namespace detail {

// The kernels read 16 bytes at a time at the last vertex.
inline constexpr std::size_t kPadFloats = 4;

// Pieces are at most this long.
inline constexpr std::uint32_t kMaxPieceLength = 2048;

// Rest positions, normals and weights are stored in blocks of 16 vertices of
// internal order, each component (each weight slot) 16 consecutive floats,
// so that the kernels' groups of vertices on the same joints load them as
// structure of arrays with no transpose (docs/deformer.md, "Data layout").
inline constexpr std::size_t kBlock = 16;

// Where component 0 (x) of internal vertex i's position or normal is; y and
// z follow at + kBlock and + 2 · kBlock.
constexpr std::size_t vectorAt(std::size_t i) {
  return 3 * kBlock * (i / kBlock) + i % kBlock;
}

// Where slot 0 of internal vertex i's weights is; slot s at + s · kBlock.
constexpr std::size_t weightAt(std::size_t i, std::size_t influences) {
  return influences * kBlock * (i / kBlock) + i % kBlock;
}

// The floats of `count` vertices' 3-vectors (of `influences` weights) in
// blocks: whole blocks, the last one's unused lanes zero.
constexpr std::size_t blockedFloats(std::size_t count, std::size_t per_vertex) {
  return per_vertex * kBlock * ((count + kBlock - 1) / kBlock);
}

// A stretch of internal vertex order [begin, end) over which the same fields
// are non-zero: field_refs[refs_begin, refs_begin + refs_count). Its vertices
// map to consecutive original vertices from out_begin, or, when `scattered`,
// each to its own: vertex v to FrameLayout::order[v] (short runs of the
// original order gathered into one piece).
struct Piece {
  std::uint32_t begin = 0;
  std::uint32_t end = 0;
  std::uint32_t out_begin = 0;
  std::uint32_t refs_begin = 0;
  std::uint32_t refs_count = 0;
  std::uint32_t scattered = 0;
};

// One field over one piece. A full field stores its delta for the piece's
// vertex v as the 3 floats at positions + 3 · (v − piece.begin). A compact
// one stores 2 floats there (at 2 · (v − piece.begin)), β and γ, the delta
// being β · (v − origin) + γ · axis with v the rest position. Normal deltas
// are always 3 floats per vertex.
struct FieldRef {
  std::uint32_t field = 0;
  std::uint32_t compact = 0;  // 1: 2 floats per vertex (β, γ)
  const float* positions = nullptr;
  const float* normals = nullptr;
  float origin[3] = {};  // J, for compact fields
  float axis[3] = {};    // a, for compact fields
};

// The arrays a frame reads, in internal (bone-sorted) vertex order. The
// fields' arrays are padded with 4 floats, so that a 16-byte load at the last
// vertex stays inside them; the blocked arrays end with a whole block.
struct FrameLayout {
  std::size_t vertex_count = 0;
  std::size_t joint_count = 0;
  int influences = 4;
  const float* positions = nullptr;       // 3 per vertex, in blocks (vectorAt)
  const float* normals = nullptr;         // 3 per vertex, in blocks (vectorAt)
  const std::uint16_t* joints = nullptr;  // `influences` per vertex
  const float* weights = nullptr;         // `influences` per vertex, in blocks (weightAt)
  const std::uint32_t* order = nullptr;   // internal index -> original index
  std::size_t field_floats = 0;           // floats stored for all fields' position deltas
  std::span<const Piece> pieces;          // cover [0, vertex_count) in order
  std::span<const FieldRef> field_refs;
};

// A stretch of internal order over which one field is stored: vertex v is
// the store's vertex offset + (v − begin).
struct FieldRange {
  std::uint32_t begin = 0;
  std::uint32_t end = 0;
  std::size_t offset = 0;
};

struct FieldStore {
  bool compact = false;            // positions hold (β, γ) per vertex instead of a 3-vector
  Buffer<float> positions;         // the ranges' vertices one after another, padded
  Buffer<float> normals;           // 3 floats per vertex, padded
  std::vector<FieldRange> ranges;  // ascending, disjoint
  float origin[3] = {};
  float axis[3] = {};

  [[nodiscard]] std::size_t stride() const { return compact ? 2 : 3; }
};

}  // namespace detail

struct BoundData {
  std::size_t vertex_count = 0;
  int influences = 4;
  detail::Buffer<std::uint32_t> order;  // internal index -> original index
  detail::Buffer<float> positions;      // internal order, in blocks (detail::vectorAt)
  detail::Buffer<float> normals;        // internal order, in blocks
  detail::Buffer<std::uint16_t> joints;
  detail::Buffer<float> weights;  // internal order, in blocks (detail::weightAt)
  std::vector<detail::FieldStore> fields;
  std::size_t field_floats = 0;
  std::vector<detail::Piece> pieces;
  std::vector<detail::FieldRef> refs;
  mutable FrameScratch scratch;  // for the deformFrame overload without one
};

// The deformer's files reach a BoundMesh's data through this.
struct BoundMeshAccess {
  static const BoundData& data(const BoundMesh& bound) { return *bound.data_; }
  static void setData(BoundMesh& bound, std::unique_ptr<BoundData> data) {
    bound.data_ = std::move(data);
  }
};

namespace detail {

// The layout of a valid bound mesh (empty spans for an invalid one).
[[nodiscard]] FrameLayout frameLayout(const BoundMesh& bound);

// Runs `kernel` (not kAuto; it must be available) over pieces [first, last)
// of `layout`. `palette` holds 16 floats per joint: the skinning matrix,
// column-major, its bottom row zero. `normals_out` may be null.
void runKernel(Kernel kernel, const FrameLayout& layout, const float* palette, const float* amounts,
               std::size_t first, std::size_t last, float* positions_out, float* normals_out);

// A plain double-precision version of deformFrame over the same bound data,
// one vertex at a time on the calling thread, written straight from the
// formula: the yardstick for the kernels. Same contract as deformFrame.
[[nodiscard]] bool deformFrameReference(const BoundMesh& bound, const Pose& pose,
                                        std::span<const float> amounts,
                                        std::span<float> positions_out,
                                        std::span<float> normals_out);

}  // namespace detail
}  // namespace bulgekit
