#include "bulgekit/deformer.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <new>
#include <numbers>
#include <optional>
#include <string>
#include <utility>
#include <variant>

#if defined(__linux__)
#include <sys/mman.h>
#endif

#include "bulgekit/profile.h"

namespace bulgekit {

namespace {

constexpr std::size_t kHugePage = std::size_t{2} << 20;

// Binding a million vertices touches about a hundred megabytes of fresh
// memory; faulting that in 4 KiB pages can cost more than the binding's
// arithmetic (on a loaded virtual machine, tens of microseconds a page).
// Large blocks therefore ask for transparent huge pages where Linux offers them.
void adviseHugePages(void* data, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  const auto address = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t first = (address + kHugePage - 1) / kHugePage * kHugePage;
  const std::uintptr_t last = (address + bytes) / kHugePage * kHugePage;
  if (last > first) {
    // Only advice: without huge pages the memory works the same.
    (void)madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
  }
#else
  (void)data;
  (void)bytes;
#endif
}

// `vector` holding `size` copies of `value`, its storage advised as above.
template <class T>
void assignLarge(std::vector<T>& vector, std::size_t size, T value) {
  if (vector.capacity() < size) {
    std::vector<T> fresh;
    fresh.reserve(size);  // allocates without touching the pages
    adviseHugePages(fresh.data(), size * sizeof(T));
    vector.swap(fresh);
  }
  vector.assign(size, value);
}

}  // namespace

namespace detail {

// An array of a binding's, left uninitialised (binding writes every element
// before anything reads it, and threads share the first touch), in huge pages
// when it is large. Move-only.
template <class T>
class Buffer {
 public:
  Buffer() = default;
  explicit Buffer(std::size_t size) : size_(size) {
    const std::size_t bytes = std::max<std::size_t>(size * sizeof(T), 1);
    void* block = nullptr;
    if (bytes >= 2 * kHugePage) {
      block = std::aligned_alloc(kHugePage, (bytes + kHugePage - 1) / kHugePage * kHugePage);
      if (block != nullptr) adviseHugePages(block, bytes);
    }
    if (block == nullptr) block = std::malloc(bytes);
    if (block == nullptr) throw std::bad_alloc();  // as a std::vector would
    data_ = static_cast<T*>(block);
  }
  ~Buffer() { std::free(data_); }
  Buffer(Buffer&& other) noexcept
      : data_(std::exchange(other.data_, nullptr)), size_(std::exchange(other.size_, 0)) {}
  Buffer& operator=(Buffer&& other) noexcept {
    std::swap(data_, other.data_);
    std::swap(size_, other.size_);
    return *this;
  }

  [[nodiscard]] T* data() { return data_; }
  [[nodiscard]] const T* data() const { return data_; }
  [[nodiscard]] std::size_t size() const { return size_; }
  T& operator[](std::size_t i) { return data_[i]; }
  const T& operator[](std::size_t i) const { return data_[i]; }

 private:
  T* data_ = nullptr;
  std::size_t size_ = 0;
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

struct BoundData {
  std::size_t vertex_count = 0;
  int influences = 4;
  Buffer<std::uint32_t> order;  // internal index -> original index
  Buffer<float> positions;      // internal order, padded
  Buffer<float> normals;        // internal order, padded
  Buffer<std::uint16_t> joints;
  Buffer<float> weights;
  std::vector<FieldStore> fields;
  std::size_t field_floats = 0;
  std::vector<Piece> pieces;
  std::vector<FieldRef> refs;
  mutable FrameScratch scratch;  // for the deformFrame overload without one
};

}  // namespace detail

namespace {

using detail::BoundData;
using detail::Buffer;
using detail::FieldRange;
using detail::FieldRef;
using detail::FieldStore;
using detail::Piece;

// The kernels read 16 bytes at a time at the last vertex.
constexpr std::size_t kPadFloats = 4;
// Internal pieces are at most this long, so that a frame splits into enough
// parts for the threads to share.
constexpr std::uint32_t kPieceLength = detail::kMaxPieceLength;
// A run of the original order shorter than this is not worth a piece of its
// own (each costs a call and a tail); such runs are gathered into scattered
// pieces, whose outputs go through the order array.
constexpr std::uint32_t kMinRun = 64;
// Inside one field, a run of this many untouched vertices ends a range: up to
// it, storing zeros is cheaper than another piece.
constexpr std::uint32_t kRangeGap = 32;
// Vertices this close to the bone's axis (relative to its length) are on it:
// floats place them no closer, and their outward direction is undefined.
constexpr double kOnAxis = 1e-6;
constexpr double kDegrees = 180.0 / std::numbers::pi;
// A vertex's state while one field is bound: it has a position delta (its
// weight on the joint is positive), and it is a corner of a triangle that
// moves, so it has a normal delta.
constexpr std::uint8_t kMoves = 1;
constexpr std::uint8_t kTurns = 2;

Vec3 sub(const Vec3& a, const Vec3& b) {
  return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}
Vec3 add(const Vec3& a, const Vec3& b) {
  return {a[0] + b[0], a[1] + b[1], a[2] + b[2]};
}
Vec3 scale(const Vec3& a, double s) {
  return {a[0] * s, a[1] * s, a[2] * s};
}
double dot(const Vec3& a, const Vec3& b) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double norm(const Vec3& a) {
  return std::sqrt(dot(a, a));
}

void forChunks(ThreadPool* pool, std::size_t count, std::size_t grain, RangeFunctionRef fn) {
  if (pool != nullptr) {
    pool->parallelFor(count, grain, fn);
    return;
  }
  grain = std::max<std::size_t>(grain, 1);
  for (std::size_t begin = 0; begin < count; begin += grain)
    fn(begin, std::min(count, begin + grain));
}

Diagnostic error(std::string message, std::optional<std::int32_t> code = std::nullopt,
                 std::optional<std::string> bulge = std::nullopt) {
  Diagnostic d;
  d.severity = Severity::kError;
  d.message = std::move(message);
  d.code = code;
  d.bulge = std::move(bulge);
  return d;
}

std::string quoted(const std::string& name) {
  return "'" + name + "'";
}

// A joint's bind pose (the inverse of its inverse bind matrix), when it has one.
struct JointPose {
  bool valid = false;
  Vec3 position{};
  Vec3 x_axis{};
  Vec3 z_axis{};
};

JointPose bindPose(const RigJoint& joint) {
  const Eigen::Map<const Eigen::Matrix4d> inverse_bind(joint.inverse_bind.data());
  const Eigen::FullPivLU<Eigen::Matrix4d> lu(inverse_bind);
  JointPose pose;
  if (!lu.isInvertible()) return pose;
  const Eigen::Matrix4d bind = lu.inverse();
  if (!bind.allFinite()) return pose;
  pose.valid = true;
  for (int r = 0; r < 3; ++r) {
    pose.x_axis[r] = bind(r, 0);
    pose.z_axis[r] = bind(r, 2);
    pose.position[r] = bind(r, 3);
  }
  return pose;
}

int findJoint(const Skeleton& skeleton, const std::string& name) {
  for (std::size_t i = 0; i < skeleton.joints.size(); ++i) {
    if (skeleton.joints[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

int firstChild(const Skeleton& skeleton, int joint) {
  for (int child : skeleton.joints[static_cast<std::size_t>(joint)].children) {
    if (child >= 0 && static_cast<std::size_t>(child) < skeleton.joints.size()) return child;
  }
  return -1;
}

// Everything a field needs to be evaluated at a vertex.
struct FieldSetup {
  BulgeField field;
  CompiledDefinition definition;
};

// Triangles are visited in stretches of kStretch consecutive triangles; a
// stretch's bounds are the lowest and highest index of its corners.
constexpr std::size_t kStretch = 4096;
struct Stretch {
  std::uint32_t low = 0;
  std::uint32_t high = 0;  // inclusive
};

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

// Checks the mesh's sizes and indices; `stretches` gets the bounds of every
// stretch of triangles, found in the pass that checks the indices anyway.
std::optional<std::string> checkMesh(const Skeleton& skeleton, const SkinnedMeshView& mesh,
                                     ThreadPool* pool, std::vector<Stretch>& stretches) {
  if (mesh.positions.size() % 3 != 0) return "the mesh's positions are not 3 floats per vertex";
  const std::size_t n = mesh.vertexCount();
  if (n >= std::numeric_limits<std::uint32_t>::max()) return "the mesh has too many vertices";
  if (mesh.influences != 4 && mesh.influences != 8) {
    return "the mesh has " + std::to_string(mesh.influences) +
           " influences per vertex; 4 or 8 are supported";
  }
  const std::size_t slots = n * static_cast<std::size_t>(mesh.influences);
  if (mesh.joints.size() != slots || mesh.weights.size() != slots) {
    return "the mesh's joints and weights are not " + std::to_string(mesh.influences) +
           " per vertex";
  }
  if (!mesh.normals.empty() && mesh.normals.size() != mesh.positions.size()) {
    return "the mesh's normals are not 3 floats per vertex";
  }
  if (mesh.indices.size() % 3 != 0) return "the mesh's indices are not 3 per triangle";
  // Reductions without early exits, so that the compiler vectorises them:
  // a million-vertex mesh has millions of indices.
  const std::size_t triangles = mesh.indices.empty() ? n / 3 : mesh.indices.size() / 3;
  stretches.resize((triangles + kStretch - 1) / kStretch);
  forChunks(pool, stretches.size(), 16, [&](std::size_t first_stretch, std::size_t last_stretch) {
    for (std::size_t k = first_stretch; k < last_stretch; ++k) {
      const std::size_t first = 3 * k * kStretch;
      const std::size_t last = 3 * std::min(triangles, (k + 1) * kStretch);
      stretches[k] = mesh.indices.empty() ? Stretch{static_cast<std::uint32_t>(first),
                                                    static_cast<std::uint32_t>(last - 1)}
                                          : indexBounds(mesh.indices.data() + first, last - first);
    }
  });
  std::uint32_t largest = 0;
  for (const Stretch& stretch : stretches) largest = std::max(largest, stretch.high);
  if (!mesh.indices.empty() && largest >= n) return "the mesh has a triangle index out of range";
  if (skeleton.joints.size() > 65536) return "the skeleton has more than 65536 joints";
  // Slots that weigh on a joint the skeleton lacks are found by scanVertices,
  // which reads every slot anyway (see strayJoint).
  return std::nullopt;
}

// The fault for the first slot with a non-zero weight on a joint the
// skeleton lacks; only called once scanVertices has seen that there is one.
std::string strayJoint(const Skeleton& skeleton, const SkinnedMeshView& mesh) {
  const std::size_t joints = skeleton.joints.size();
  for (std::size_t s = 0; s < mesh.joints.size(); ++s) {
    if (mesh.joints[s] >= joints && mesh.weights[s] != 0) {
      return "vertex " + std::to_string(s / static_cast<std::size_t>(mesh.influences)) +
             " weighs on joint " + std::to_string(mesh.joints[s]) + ", which the skeleton lacks";
    }
  }
  return "a vertex weighs on a joint the skeleton lacks";
}

// The bulge of joint `j` resolved against the skeleton and catalogue, or the
// error that keeps it out.
std::variant<FieldSetup, Diagnostic> setupField(const Skeleton& skeleton,
                                                const std::vector<JointPose>& poses,
                                                const Catalogue& catalogue, int j) {
  const RigJoint& joint = skeleton.joints[static_cast<std::size_t>(j)];
  const BulgeAttributes& attributes = *joint.bulge;
  const std::int32_t code = attributes.code;
  const std::string name = quoted(joint.name);
  const Definition* definition = findDefinition(catalogue, code);
  if (definition == nullptr) {
    return error("joint " + name + " references bulge code " + std::to_string(code) +
                     ", which the catalogue lacks",
                 code);
  }
  const int child = firstChild(skeleton, j);
  if (child < 0) {
    return error("joint " + name + " has a bulge but no child joint, so its bone has no end", code,
                 definition->name);
  }
  const JointPose& at = poses[static_cast<std::size_t>(j)];
  const JointPose& end = poses[static_cast<std::size_t>(child)];
  if (!at.valid || !end.valid) {
    const std::string& which =
        at.valid ? skeleton.joints[static_cast<std::size_t>(child)].name : joint.name;
    return error("joint " + name + " cannot be bound: joint " + quoted(which) +
                     " has a singular inverse bind matrix",
                 code, definition->name);
  }
  int driver = child;
  if (!attributes.driver.empty()) {
    driver = findJoint(skeleton, attributes.driver);
    if (driver < 0) {
      return error("joint " + name + " names driver " + quoted(attributes.driver) +
                       ", which is not a joint of the skin",
                   code, definition->name);
    }
  }
  const Vec3 bone = sub(end.position, at.position);
  const double length = norm(bone);
  const double extent = std::max({1.0, norm(at.position), norm(end.position)});
  if (!(length > 1e-12 * extent)) {
    return error("joint " + name + " has a bone of zero length: its child " +
                     quoted(skeleton.joints[static_cast<std::size_t>(child)].name) +
                     " sits on it in the bind pose",
                 code, definition->name);
  }

  FieldSetup setup;
  BulgeField& field = setup.field;
  field.joint = j;
  field.child = child;
  field.driver = driver;
  field.code = code;
  field.factor = attributes.factor;
  field.angle = attributes.angle;
  field.mirror = attributes.mirror;
  field.length = length;
  field.origin = at.position;
  field.axis = scale(bone, 1 / length);
  // The reference is J's local +Z, or +X where +Z runs along the bone.
  for (const Vec3& candidate : {at.z_axis, at.x_axis}) {
    const Vec3 perpendicular = sub(candidate, scale(field.axis, dot(candidate, field.axis)));
    const double size = norm(perpendicular);
    if (size > 1e-6 * norm(candidate)) {
      field.reference = scale(perpendicular, 1 / size);
      break;
    }
  }
  field.binormal = cross(field.axis, field.reference);

  const RigJoint& driver_joint = skeleton.joints[static_cast<std::size_t>(driver)];
  if (driver_joint.parent >= 0 &&
      static_cast<std::size_t>(driver_joint.parent) < skeleton.joints.size()) {
    field.driver_parent = driver_joint.parent;
  }
  const int driver_child = firstChild(skeleton, driver);
  if (driver_child >= 0 && poses[static_cast<std::size_t>(driver)].valid &&
      poses[static_cast<std::size_t>(driver_child)].valid) {
    const Vec3 driver_bone = sub(poses[static_cast<std::size_t>(driver_child)].position,
                                 poses[static_cast<std::size_t>(driver)].position);
    const double driver_length = norm(driver_bone);
    if (driver_length > 1e-12 * extent) {
      field.driver_has_child = true;
      field.driver_axis = scale(driver_bone, 1 / driver_length);
    }
  }
  setup.definition = compileDefinition(*definition);
  return setup;
}

// A field at one vertex: the displacement at A = 1 and its parts.
struct FieldValue {
  Vec3 delta{};
  double outward = 0;  // β, the length along d / ρ (0 on the axis)
  double rho = 0;      // ρ
};

// The field's displacement at A = 1 for a vertex with weight `w` on its joint.
FieldValue evaluateField(const FieldSetup& setup, const Vec3& vertex, double w) {
  const BulgeField& f = setup.field;
  const Vec3 e = sub(vertex, f.origin);
  const double along_bone = dot(e, f.axis);
  const double p = along_bone / f.length;
  const Vec3 d = sub(e, scale(f.axis, along_bone));
  const double rho = norm(d);
  const bool on_axis = rho <= kOnAxis * f.length;
  double theta = 0;
  // θ only matters between sections; a single section skips the atan2.
  if (setup.definition.sections.size() > 1 && !on_axis) {
    theta = std::atan2(dot(d, f.binormal), dot(d, f.reference)) * kDegrees;
    if (theta < 0) theta += 360;
    if (theta >= 360) theta = 0;
    if (f.mirror) theta = mirrorAngle(theta);
  }
  const ShapeSample shape = sampleDefinition(setup.definition, p, theta);
  const double gain = w * f.length;
  FieldValue value;
  value.rho = rho;
  value.delta = scale(f.axis, gain * shape.along);
  if (!on_axis) {
    value.outward = gain * shape.out;
    value.delta = add(value.delta, scale(d, value.outward / rho));
  }
  return value;
}

// Whether the compact form (β, γ) reproduces the delta within a few times
// the rounding the frame's float skinning makes at this vertex anyway. With
// β = out/ρ and γ = along − β · t, evaluating β · (v − J) + γ · a in floats
// errs by about ε · |out| · (|v| + |J|) / ρ, against ε · (|v| + L) for the
// skinning: only vertices very near the axis (but not on it) fail.
bool compactEnough(const FieldValue& value, const Vec3& vertex, double origin_size, double length) {
  if (value.outward == 0) return true;
  const double size = norm(vertex);
  return std::abs(value.outward) * (size + origin_size) <= 4 * value.rho * (size + length);
}

Vec3 load3(const float* at) {
  return {at[0], at[1], at[2]};
}
void store3(float* at, const Vec3& v) {
  for (int c = 0; c < 3; ++c) at[c] = static_cast<float>(v[c]);
}

// Calls fn(a, b, c) for every triangle, by original vertex index.
template <class F>
void forTriangles(const SkinnedMeshView& mesh, std::size_t first, std::size_t last, F&& fn) {
  if (mesh.indices.empty()) {
    for (std::size_t t = first; t < last; ++t) {
      const auto base = static_cast<std::uint32_t>(3 * t);
      fn(base, base + 1, base + 2);
    }
  } else {
    for (std::size_t t = first; t < last; ++t) {
      fn(mesh.indices[3 * t], mesh.indices[3 * t + 1], mesh.indices[3 * t + 2]);
    }
  }
}

std::size_t triangleCount(const SkinnedMeshView& mesh) {
  return mesh.indices.empty() ? mesh.vertexCount() / 3 : mesh.indices.size() / 3;
}

// Calls fn(a, b, c, low, high) for every triangle with a corner in
// [low, high), where threads own disjoint ranges [low, high) of the vertices
// and each scans every triangle: fn writes only to corners it owns (see
// addOwned), so no two threads write one vertex and no locks are needed.
template <class Fn>
void forTrianglesByOwner(const SkinnedMeshView& mesh, ThreadPool* pool, Fn&& fn) {
  const std::size_t n = mesh.vertexCount();
  const std::size_t triangles = triangleCount(mesh);
  const std::size_t parts = pool != nullptr ? pool->threadCount() : 1;
  forChunks(pool, parts, 1, [&](std::size_t first_part, std::size_t last_part) {
    for (std::size_t part = first_part; part < last_part; ++part) {
      const auto low = static_cast<std::uint32_t>(n * part / parts);
      const auto high = static_cast<std::uint32_t>(n * (part + 1) / parts);
      forTriangles(mesh, 0, triangles, [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
        const bool mine =
            (a >= low && a < high) || (b >= low && b < high) || (c >= low && c < high);
        if (mine) fn(a, b, c, low, high);
      });
    }
  });
}

// Adds `value` to the sums of the corners in [low, high).
void addOwned(float* sums, std::uint32_t low, std::uint32_t high,
              std::initializer_list<std::uint32_t> corners, const Vec3& value) {
  for (std::uint32_t corner : corners) {
    if (corner < low || corner >= high) continue;
    float* at = sums + 3 * std::size_t{corner};
    for (int k = 0; k < 3; ++k) at[k] += static_cast<float>(value[static_cast<std::size_t>(k)]);
  }
}

// A triangle's corners, by original vertex index.
std::array<std::uint32_t, 3> corners(const SkinnedMeshView& mesh, std::size_t t) {
  if (mesh.indices.empty()) {
    const auto base = static_cast<std::uint32_t>(3 * t);
    return {base, base + 1, base + 2};
  }
  return {mesh.indices[3 * t], mesh.indices[3 * t + 1], mesh.indices[3 * t + 2]};
}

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

// The triangles with a corner whose flags have any of `bits`, ascending.
// These passes were most of a field's normal work: each thread scanned every
// triangle, though most are far from any one bulge. Now a stretch of
// triangles is skipped when no vertex between its bounds is flagged (none of
// its triangles can then have a flagged corner, so the list is unchanged);
// on a mesh whose triangles reference nearby vertices, as modellers' and
// exporters' meshes do, that is all stretches but those around the bulge. A
// stretch that is scanned costs three index loads, three byte loads and a
// well-predicted branch per triangle. Threads take disjoint stretches and
// the stretches' lists are joined in order, so the list is the same for any
// thread count.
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

// Calls fn(a, b, c, low, high) for the listed triangles (ascending) with a
// corner in [low, high), threads owning disjoint vertex ranges, like
// forTrianglesByOwner: each vertex's sums are still added in triangle order
// by one thread, so the bits do not depend on the thread count (nor on where
// the ranges split). The splits are taken at the list's quantiles (the first
// corner of its k-th part's first triangle) rather than at n · k / parts: a
// bulge covers some stretch of the mesh, and even splits of the whole mesh
// would leave one thread most of the work.
template <class Fn>
void forListedByOwner(const SkinnedMeshView& mesh, const std::vector<std::uint32_t>& list,
                      ThreadPool* pool, Fn&& fn) {
  const auto n = static_cast<std::uint32_t>(mesh.vertexCount());
  // Short lists are not worth waking a thread for.
  const std::size_t parts = pool != nullptr && list.size() >= 4096 ? pool->threadCount() : 1;
  std::vector<std::uint32_t> splits(parts + 1, n);
  splits[0] = 0;
  for (std::size_t k = 1; k < parts; ++k) {
    splits[k] = std::clamp(corners(mesh, list[k * list.size() / parts])[0], splits[k - 1], n);
  }
  forChunks(parts > 1 ? pool : nullptr, parts, 1,
            [&](std::size_t first_part, std::size_t last_part) {
              for (std::size_t part = first_part; part < last_part; ++part) {
                const std::uint32_t low = splits[part];
                const std::uint32_t high = splits[part + 1];
                for (std::uint32_t t : list) {
                  const auto [a, b, c] = corners(mesh, t);
                  const bool mine =
                      (a >= low && a < high) || (b >= low && b < high) || (c >= low && c < high);
                  if (mine) fn(a, b, c, low, high);
                }
              }
            });
}

Vec3 faceNormal(const float* positions, std::uint32_t a, std::uint32_t b, std::uint32_t c) {
  const Vec3 pa = load3(positions + 3 * std::size_t{a});
  return cross(sub(load3(positions + 3 * std::size_t{b}), pa),
               sub(load3(positions + 3 * std::size_t{c}), pa));
}

// `deltas` is read only where `state` has kMoves (elsewhere the field is
// zero and the array may be unwritten); +0 is added there, as a cleared array
// would add.
Vec3 displacedFaceNormal(const float* positions, const float* deltas, const std::uint8_t* state,
                         std::uint32_t a, std::uint32_t b, std::uint32_t c) {
  auto at = [&](std::uint32_t v) {
    const Vec3 delta = state[v] & kMoves ? load3(deltas + 3 * std::size_t{v}) : Vec3{};
    return add(load3(positions + 3 * std::size_t{v}), delta);
  };
  const Vec3 pa = at(a);
  return cross(sub(at(b), pa), sub(at(c), pa));
}

Vec3 unit(const Vec3& v) {
  const double size = norm(v);
  return size > 0 ? scale(v, 1 / size) : Vec3{};
}

// Maximal stretches of internal order over which `flag` (original order) is
// non-zero, merging stretches less than kRangeGap apart.
std::vector<FieldRange> flaggedRanges(const Buffer<std::uint32_t>& order,
                                      const std::uint8_t* flag) {
  std::vector<FieldRange> ranges;
  const auto n = static_cast<std::uint32_t>(order.size());
  std::size_t offset = 0;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (!flag[order[i]]) continue;
    if (!ranges.empty() && i - ranges.back().end < kRangeGap) {
      offset += i + 1 - ranges.back().end;
      ranges.back().end = i + 1;
    } else {
      ranges.push_back({i, i + 1, offset});
      offset += 1;
    }
  }
  return ranges;
}

// A vertex's influence slots in a canonical order: by joint, used slots
// before unused ones (weight 0), an unused slot naming the vertex's first
// used joint. Vertices that weigh on the same joints then have the same
// joint in every slot, which the AVX-512 kernel exploits; the sum is the same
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
    std::memcpy(&weights_out[s], &bits, sizeof bits);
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
    std::memcpy(&weights_out[s], &out, sizeof out);
  }
}

// Vertices are scanned and sorted in chunks of this many, each chunk with
// its own counts, so that threads can share the sort.
constexpr std::size_t kSortChunk = 65536;

// What one pass over every vertex's slots finds: the joint each vertex weighs
// on most and how many vertices of each chunk weigh most on each joint (for
// the internal order), whether it names a bulged joint in any slot, and
// whether any slot weighs on a joint the skeleton lacks. One pass instead of
// three (the mesh check, the sort and each field's search for its vertices),
// because on a million-vertex mesh each pass over the 24 bytes of slots per
// vertex costs several milliseconds.
struct VertexScan {
  std::size_t sort_joints = 1;  // joints the sort counts: the skeleton's, at least 1
  Buffer<std::uint16_t> dominant;
  std::vector<std::uint32_t> counts;  // chunk c, joint j at c · sort_joints + j
  // Non-zero where some slot names a bulged joint: a superset of the vertices
  // any field moves (a field's weight sums its joint's slots, so a vertex
  // that names none of them has weight 0 on all), so the fields' passes only
  // evaluate these.
  Buffer<std::uint8_t> bulged;
  bool stray = false;
};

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

// sortVertices over vertices [first, last), `slot` the chunk's next
// internal index per joint; kInfluences and the local pointers as in
// scanChunk (memcpy counts as a byte store).
template <std::size_t kInfluences, class RestNormal>
void sortChunk(const SkinnedMeshView& mesh, std::size_t first, std::size_t last,
               std::size_t influences, std::size_t joint_count, const VertexScan& scan,
               const RestNormal& restNormal, std::uint32_t* slot, BoundData& data) {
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
    std::memcpy(positions_out + 3 * i, positions + 3 * v, 3 * sizeof(float));
    if (normals != nullptr) {
      std::memcpy(normals_out + 3 * i, normals + 3 * v, 3 * sizeof(float));
    } else {
      store3(normals_out + 3 * i, restNormal(v));
    }
    if constexpr (kInfluences == 4) {
      canonicalSlots4(joints + 4 * v, weights + 4 * v, joint_count, joints_out + 4 * i,
                      weights_out + 4 * i);
    } else {
      canonicalSlots(joints + v * slots, weights + v * slots, slots, joint_count,
                     joints_out + i * slots, weights_out + i * slots);
    }
  }
}

// Internal order: vertices stably sorted by the joint they weigh on most, so
// that each bulged joint's vertices lie together and its field is stored as a
// few contiguous ranges. A counting sort (linear time) whose scatter also
// copies each vertex into internal order (positions, normals, canonical
// slots): the mesh is then read once, front to back, instead of gathered
// through the order afterwards. Each chunk of the scan starts each joint's
// vertices where the previous chunks' end, so the order is the same stable
// one for any thread count, and threads sort chunks of their own.
template <class RestNormal>
void sortVertices(const SkinnedMeshView& mesh, const VertexScan& scan, std::size_t joint_count,
                  const RestNormal& restNormal, ThreadPool* pool, BoundData& data) {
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
  data.positions = Buffer<float>(3 * n + kPadFloats);
  data.normals = Buffer<float>(3 * n + kPadFloats);
  data.joints = Buffer<std::uint16_t>(influences * n);
  data.weights = Buffer<float>(influences * n);
  std::fill_n(data.positions.data() + 3 * n, kPadFloats, 0.0f);
  std::fill_n(data.normals.data() + 3 * n, kPadFloats, 0.0f);
  forChunks(pool, n, kSortChunk, [&](std::size_t first, std::size_t last) {
    std::uint32_t* slot = next.data() + first / kSortChunk * sort_joints;
    if (influences == 4) {
      sortChunk<4>(mesh, first, last, 4, joint_count, scan, restNormal, slot, data);
    } else {
      sortChunk<0>(mesh, first, last, influences, joint_count, scan, restNormal, slot, data);
    }
  });
}

// Splits internal order into pieces over which the original order is
// consecutive and the set of stored fields is constant.
void buildPieces(BoundData& data) {
  const auto n = static_cast<std::uint32_t>(data.vertex_count);
  struct Span {
    std::uint32_t field;
    const FieldRange* range;
  };
  std::vector<Span> spans;
  std::vector<std::uint32_t> cuts = {0, n};
  for (std::size_t f = 0; f < data.fields.size(); ++f) {
    for (const FieldRange& range : data.fields[f].ranges) {
      spans.push_back({static_cast<std::uint32_t>(f), &range});
      cuts.push_back(range.begin);
      cuts.push_back(range.end);
    }
  }
  std::sort(cuts.begin(), cuts.end());
  cuts.erase(std::unique(cuts.begin(), cuts.end()), cuts.end());
  std::stable_sort(spans.begin(), spans.end(),
                   [](const Span& a, const Span& b) { return a.range->begin < b.range->begin; });

  std::vector<Span> active;
  std::size_t next_span = 0;
  for (std::size_t c = 0; c + 1 < cuts.size(); ++c) {
    const std::uint32_t begin = cuts[c];
    const std::uint32_t end = cuts[c + 1];
    std::erase_if(active, [&](const Span& span) { return span.range->end <= begin; });
    while (next_span < spans.size() && spans[next_span].range->begin <= begin) {
      active.push_back(spans[next_span++]);
    }
    // Fields are added in field order in every piece, so every kernel and
    // thread count rounds the same way.
    std::sort(active.begin(), active.end(),
              [](const Span& a, const Span& b) { return a.field < b.field; });
    // Long runs of consecutive original indices become pieces of their own;
    // short ones are gathered into scattered pieces.
    std::vector<std::pair<std::uint32_t, std::uint32_t>> runs;  // [begin, end)
    for (std::uint32_t at = begin; at < end;) {
      std::uint32_t stop = at + 1;
      while (stop < end && data.order[stop] == data.order[stop - 1] + 1) ++stop;
      runs.emplace_back(at, stop);
      at = stop;
    }
    std::vector<std::pair<std::uint32_t, bool>> splits;  // piece begin, scattered
    for (std::size_t r = 0; r < runs.size();) {
      const auto [run_begin, run_end] = runs[r];
      if (run_end - run_begin >= kMinRun) {
        for (std::uint32_t at = run_begin; at < run_end; at += kPieceLength) {
          splits.emplace_back(at, false);
        }
        ++r;
        continue;
      }
      std::size_t last = r;
      while (last + 1 < runs.size() && runs[last + 1].second - runs[last + 1].first < kMinRun &&
             runs[last + 1].second - run_begin <= kPieceLength) {
        ++last;
      }
      splits.emplace_back(run_begin, true);
      r = last + 1;
    }
    for (std::size_t k = 0; k < splits.size(); ++k) {
      const std::uint32_t at = splits[k].first;
      Piece piece;
      piece.begin = at;
      piece.end = k + 1 < splits.size() ? splits[k + 1].first : end;
      piece.scattered = splits[k].second ? 1 : 0;
      piece.out_begin = data.order[at];
      piece.refs_begin = static_cast<std::uint32_t>(data.refs.size());
      for (const Span& span : active) {
        const FieldStore& store = data.fields[span.field];
        const std::size_t vertex = span.range->offset + (at - span.range->begin);
        FieldRef ref;
        ref.field = span.field;
        ref.compact = store.compact ? 1 : 0;
        ref.positions = store.positions.data() + store.stride() * vertex;
        ref.normals = store.normals.data() + 3 * vertex;
        std::copy_n(store.origin, 3, ref.origin);
        std::copy_n(store.axis, 3, ref.axis);
        data.refs.push_back(ref);
      }
      piece.refs_count = static_cast<std::uint32_t>(data.refs.size() - piece.refs_begin);
      data.pieces.push_back(piece);
    }
  }
}

// Copies the ranges of a field (original order) into its store. A
// compact store keeps (β, γ) per vertex, found back from the delta Δ:
// α = Δ · a along the bone, the rest outward along d = e − (e · a) a
// (e = v − J), β = that / |d| and γ = α − β (e · a), so that
// Δ = β e + γ a. `positions` and `normals` are read only where `state` has
// kMoves and kTurns: elsewhere the delta is zero, which is all a range's gaps
// hold, so the scratch arrays of a binding without dense fields need not be
// cleared over the whole mesh. A zero delta goes through the same formula (β
// can come out as −0), so the bits are those of a cleared array.
void storeField(const Buffer<std::uint32_t>& order, std::vector<FieldRange> ranges,
                const float* positions, const float* normals, const std::uint8_t* state,
                const SkinnedMeshView& mesh, const BulgeField& field, ThreadPool* pool,
                FieldStore& store) {
  std::size_t vertices = 0;
  for (const FieldRange& range : ranges) vertices += range.end - range.begin;
  const std::size_t stride = store.stride();
  store.positions = Buffer<float>(stride * vertices + kPadFloats);
  store.normals = Buffer<float>(3 * vertices + kPadFloats);
  std::fill_n(store.positions.data() + stride * vertices, kPadFloats, 0.0f);
  std::fill_n(store.normals.data() + 3 * vertices, kPadFloats, 0.0f);
  for (int c = 0; c < 3; ++c) {
    store.origin[c] = static_cast<float>(field.origin[static_cast<std::size_t>(c)]);
    store.axis[c] = static_cast<float>(field.axis[static_cast<std::size_t>(c)]);
  }
  // Hand the copy out in pieces of at most 16k vertices.
  struct Part {
    const FieldRange* range;
    std::uint32_t begin;
    std::uint32_t end;
  };
  std::vector<Part> parts;
  for (const FieldRange& range : ranges) {
    for (std::uint32_t at = range.begin; at < range.end; at += 16384) {
      parts.push_back({&range, at, std::min(range.end, at + 16384)});
    }
  }
  forChunks(pool, parts.size(), 1, [&](std::size_t first, std::size_t last) {
    for (std::size_t p = first; p < last; ++p) {
      const Part& part = parts[p];
      std::size_t vertex = part.range->offset + (part.begin - part.range->begin);
      for (std::uint32_t i = part.begin; i < part.end; ++i, ++vertex) {
        const std::uint8_t flags = state[order[i]];
        const std::size_t from = 3 * std::size_t{order[i]};
        if (flags & kTurns) {
          std::memcpy(&store.normals[3 * vertex], normals + from, 3 * sizeof(float));
        } else {
          std::fill_n(&store.normals[3 * vertex], 3, 0.0f);
        }
        if (!store.compact) {
          if (flags & kMoves) {
            std::memcpy(&store.positions[3 * vertex], positions + from, 3 * sizeof(float));
          } else {
            std::fill_n(&store.positions[3 * vertex], 3, 0.0f);
          }
          continue;
        }
        const Vec3 delta = flags & kMoves ? load3(positions + from) : Vec3{};
        const double along = dot(delta, field.axis);
        const Vec3 e = sub(load3(&mesh.positions[from]), field.origin);
        const double t = dot(e, field.axis);
        const Vec3 d = sub(e, scale(field.axis, t));
        const double rho2 = dot(d, d);
        const double beta = rho2 > 0 ? dot(sub(delta, scale(field.axis, along)), d) / rho2 : 0.0;
        store.positions[2 * vertex] = static_cast<float>(beta);
        store.positions[2 * vertex + 1] = static_cast<float>(along - beta * t);
      }
    }
  });
  store.ranges = std::move(ranges);
}

}  // namespace

BoundMesh::BoundMesh() = default;
BoundMesh::~BoundMesh() = default;
BoundMesh::BoundMesh(BoundMesh&&) noexcept = default;
BoundMesh& BoundMesh::operator=(BoundMesh&&) noexcept = default;

FrameScratch::FrameScratch() = default;
FrameScratch::~FrameScratch() = default;
FrameScratch::FrameScratch(FrameScratch&&) noexcept = default;
FrameScratch& FrameScratch::operator=(FrameScratch&&) noexcept = default;

float* FrameScratch::palette(std::size_t joints) {
  const std::size_t needed = 16 * joints + 16;
  if (storage_.size() < needed) storage_.resize(needed);
  const auto address = reinterpret_cast<std::uintptr_t>(storage_.data());
  const std::size_t skip = ((64 - address % 64) % 64) / sizeof(float);
  return storage_.data() + skip;
}

BindResult bindMesh(const Skeleton& skeleton, const SkinnedMeshView& mesh,
                    const Catalogue& catalogue, const BindOptions& options) {
  BindResult result;
  std::vector<Stretch> stretches;
  if (std::optional<std::string> fault = checkMesh(skeleton, mesh, options.pool, stretches)) {
    result.diagnostics.push_back(error("cannot bind the mesh: " + *fault));
    return result;
  }
  ThreadPool* pool = options.pool;
  const std::size_t n = mesh.vertexCount();
  const std::size_t joint_count = skeleton.joints.size();
  const auto influences = static_cast<std::size_t>(mesh.influences);
  constexpr std::size_t kGrain = 16384;

  std::vector<JointPose> poses(joint_count);
  for (std::size_t j = 0; j < joint_count; ++j) poses[j] = bindPose(skeleton.joints[j]);
  std::vector<FieldSetup> setups;
  std::vector<Diagnostic> faults;
  for (std::size_t j = 0; j < joint_count; ++j) {
    if (!skeleton.joints[j].bulge) continue;
    auto setup = setupField(skeleton, poses, catalogue, static_cast<int>(j));
    if (auto* fault = std::get_if<Diagnostic>(&setup)) {
      faults.push_back(std::move(*fault));
    } else {
      setups.push_back(std::move(std::get<FieldSetup>(setup)));
    }
  }

  // Indexed by any slot's joint (16 bits), so the scan needs no bounds check.
  std::vector<std::uint8_t> is_bulged(std::size_t{1} << 16, 0);
  for (const FieldSetup& setup : setups) is_bulged[static_cast<std::size_t>(setup.field.joint)] = 1;
  VertexScan scan = scanVertices(mesh, joint_count, is_bulged, pool);
  if (scan.stray) {
    // A mesh fault is the binding's only diagnostic, as for the other faults
    // of checkMesh.
    result.diagnostics.push_back(error("cannot bind the mesh: " + strayJoint(skeleton, mesh)));
    return result;
  }
  result.diagnostics = std::move(faults);

  // Area-weighted normal sums of the rest mesh (original order): the base of
  // every normal delta, and the normals of a mesh that has none. For a mesh
  // with normals only the corners near a moved triangle need them, and each
  // field sums them there (the rest of the array is never touched, so never
  // faulted in).
  const bool has_triangles = triangleCount(mesh) > 0;
  Buffer<float> rest_normals;
  const bool rest_everywhere = has_triangles && mesh.normals.empty();
  if (has_triangles && (rest_everywhere || !setups.empty())) {
    rest_normals = Buffer<float>(3 * n);
    if (rest_everywhere) {
      forChunks(pool, n, kGrain, [&](std::size_t first, std::size_t last) {
        std::fill(rest_normals.data() + 3 * first, rest_normals.data() + 3 * last, 0.0f);
      });
      forTrianglesByOwner(mesh, pool,
                          [&](std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t low,
                              std::uint32_t high) {
                            addOwned(rest_normals.data(), low, high, {a, b, c},
                                     faceNormal(mesh.positions.data(), a, b, c));
                          });
    }
  }
  auto restNormal = [&](std::size_t v) {
    return rest_normals.size() == 0 ? Vec3{} : unit(load3(&rest_normals[3 * v]));
  };

  auto data = std::make_unique<BoundData>();
  data->vertex_count = n;
  data->influences = mesh.influences;
  sortVertices(mesh, scan, joint_count, restNormal, pool, *data);
  scan.dominant = Buffer<std::uint16_t>();  // the fields still read scan.bulged
  const Buffer<std::uint32_t>& order = data->order;
  // Dense scratch (original order) for fields that are not exported. Only the
  // vertices whose state says so are written and read (see storeField).
  Buffer<float> scratch_positions;
  Buffer<float> scratch_normals;
  if (!options.dense_fields && !setups.empty()) {
    scratch_positions = Buffer<float>(3 * n);
    scratch_normals = Buffer<float>(3 * n);
  }
  Buffer<std::uint8_t> state(setups.empty() ? 0 : n);  // kMoves, kTurns, for the current field
  struct ChunkStats {
    std::size_t count = 0;
    double largest2 = 0;  // the largest |delta|²
    bool compact = true;
  };
  std::vector<ChunkStats> chunk_stats((n + kGrain - 1) / kGrain);

  data->fields.resize(setups.size());
  for (std::size_t f = 0; f < setups.size(); ++f) {
    FieldSetup& setup = setups[f];
    BulgeField& field = setup.field;
    float* positions = scratch_positions.data();
    float* normals = scratch_normals.data();
    if (options.dense_fields) {
      assignLarge(field.position_deltas, 3 * n, 0.0f);
      assignLarge(field.normal_deltas, 3 * n, 0.0f);
      positions = field.position_deltas.data();
      normals = field.normal_deltas.data();
    }
    const auto joint = static_cast<std::uint16_t>(field.joint);
    const bool zeroed = options.dense_fields;
    const double origin_size = norm(field.origin);

    forChunks(pool, n, kGrain, [&](std::size_t first, std::size_t last) {
      ChunkStats stats;
      std::fill(state.data() + first, state.data() + last, std::uint8_t{0});
      auto visit = [&](std::size_t v) {
        if (!scan.bulged[v]) return;
        double w = 0;
        for (std::size_t s = 0; s < influences; ++s) {
          if (mesh.joints[v * influences + s] == joint) w += mesh.weights[v * influences + s];
        }
        if (!(w > 0)) return;
        state[v] = kMoves;
        const Vec3 vertex = load3(&mesh.positions[3 * v]);
        const FieldValue value = evaluateField(setup, vertex, w);
        store3(&positions[3 * v], value.delta);
        ++stats.count;
        stats.largest2 = std::max(stats.largest2, dot(value.delta, value.delta));
        stats.compact = stats.compact && compactEnough(value, vertex, origin_size, field.length);
      };
      // Most vertices name no bulged joint: skip them eight at a time.
      for (std::size_t v = first; v < last;) {
        std::uint64_t eight = 1;
        if (v + 8 <= last) std::memcpy(&eight, &scan.bulged[v], sizeof eight);
        if (eight == 0) {
          v += 8;
          continue;
        }
        for (const std::size_t stop = std::min(last, v + 8); v < stop; ++v) visit(v);
      }
      chunk_stats[first / kGrain] = stats;
    });
    bool compact = true;
    double largest2 = 0;
    for (const ChunkStats& stats : chunk_stats) {
      field.vertex_count += stats.count;
      largest2 = std::max(largest2, stats.largest2);
      compact = compact && stats.compact;
    }
    field.max_delta = static_cast<float>(std::sqrt(largest2));
    if (field.vertex_count == 0) {
      Diagnostic warning;
      warning.severity = Severity::kWarning;
      warning.message = "joint " + quoted(skeleton.joints[joint].name) +
                        " has a bulge but no vertex weighs on it";
      warning.code = field.code;
      result.diagnostics.push_back(std::move(warning));
    }

    // Normal deltas: how the area-weighted normal of each corner of a moved
    // triangle turns when the whole field is applied. Find the moved
    // triangles and mark their corners (kTurns); find the triangles around
    // those corners, which are all a corner's rest sum needs (unless the
    // rest sums are known everywhere); over those lists only, gather the rest
    // sums and, in `normals` itself, the sums of the change; then turn the
    // sums into deltas. A vertex's sums are added in triangle order, as a
    // scan of every triangle would add them.
    if (rest_normals.size() > 0 && field.vertex_count > 0) {
      const std::vector<std::uint32_t> moved =
          flaggedTriangles(mesh, stretches, state.data(), kMoves, pool);
      // Marking a corner starts its sums: only marked corners' sums are
      // ever read (the finish below), so the triangles around them add to
      // marked corners only, and nothing else needs clearing.
      for (std::uint32_t t : moved) {
        for (std::uint32_t corner : corners(mesh, t)) {
          if (state[corner] & kTurns) continue;
          state[corner] |= kTurns;
          if (!zeroed) std::fill_n(&normals[3 * std::size_t{corner}], 3, 0.0f);
          if (!rest_everywhere) std::fill_n(&rest_normals[3 * std::size_t{corner}], 3, 0.0f);
        }
      }
      // Where the rest sums are known everywhere, only moved triangles add
      // anything; otherwise every triangle at a marked corner adds to its
      // rest sum.
      std::vector<std::uint32_t> around;
      if (!rest_everywhere) around = flaggedTriangles(mesh, stretches, state.data(), kTurns, pool);
      forListedByOwner(mesh, rest_everywhere ? moved : around, pool,
                       [&](std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t low,
                           std::uint32_t high) {
                         const Vec3 rest = faceNormal(mesh.positions.data(), a, b, c);
                         if (!rest_everywhere) {
                           for (std::uint32_t corner : {a, b, c}) {
                             if (corner < low || corner >= high || !(state[corner] & kTurns))
                               continue;
                             float* at = &rest_normals[3 * std::size_t{corner}];
                             for (std::size_t k = 0; k < 3; ++k)
                               at[k] += static_cast<float>(rest[k]);
                           }
                         }
                         // A moved triangle's corners are all marked.
                         if ((state[a] | state[b] | state[c]) & kMoves) {
                           addOwned(normals, low, high, {a, b, c},
                                    sub(displacedFaceNormal(mesh.positions.data(), positions,
                                                            state.data(), a, b, c),
                                        rest));
                         }
                       });
      forChunks(pool, n, kGrain, [&](std::size_t first, std::size_t last) {
        for (std::size_t v = first; v < last; ++v) {
          if (!(state[v] & kTurns)) continue;
          const Vec3 rest = load3(&rest_normals[3 * v]);
          const Vec3 moved_sum = add(rest, load3(&normals[3 * v]));
          store3(&normals[3 * v], sub(unit(moved_sum), unit(rest)));
        }
      });
    }
    data->fields[f].compact = compact;
    storeField(order, flaggedRanges(order, state.data()), positions, normals, state.data(), mesh,
               field, pool, data->fields[f]);
    data->field_floats += data->fields[f].positions.size() - kPadFloats;
  }
  buildPieces(*data);

  result.bound.vertex_count = n;
  result.bound.joint_count = joint_count;
  result.bound.influences = mesh.influences;
  result.bound.fields.reserve(setups.size());
  for (FieldSetup& setup : setups) result.bound.fields.push_back(std::move(setup.field));
  result.bound.data = std::move(data);
  return result;
}

double bulgeAmount(double bend_degrees, double factor, double angle_degrees) {
  if (angle_degrees == 0) return factor;
  return factor * std::clamp(bend_degrees / angle_degrees, 0.0, 1.0);
}

double bendAngle(const BulgeField& field, const Pose& pose) {
  const auto have = [&](int joint) {
    return joint >= 0 && static_cast<std::size_t>(joint) < pose.skinning.size();
  };
  if (!have(field.driver) || (field.driver_parent >= 0 && !have(field.driver_parent))) return 0;
  auto linear = [&](int joint) {
    Eigen::Matrix3d m = Eigen::Matrix3d::Identity();
    if (joint < 0) return m;
    const Mat4& s = pose.skinning[static_cast<std::size_t>(joint)];
    for (int c = 0; c < 3; ++c) {
      for (int r = 0; r < 3; ++r) m(r, c) = s[static_cast<std::size_t>(c * 4 + r)];
    }
    return m;
  };
  const Eigen::Matrix3d parent = linear(field.driver_parent);
  const Eigen::FullPivLU<Eigen::Matrix3d> lu(parent);
  if (!lu.isInvertible()) return 0;
  const Eigen::Matrix3d q = lu.inverse() * linear(field.driver);
  if (!q.allFinite()) return 0;
  if (field.driver_has_child) {
    const Eigen::Vector3d a(field.driver_axis[0], field.driver_axis[1], field.driver_axis[2]);
    const Eigen::Vector3d swung = q * a;
    // atan2 of |a × b| and a · b stays accurate near 0 and 180, where acos does not.
    return std::atan2(a.cross(swung).norm(), a.dot(swung)) * kDegrees;
  }
  // The nearest rotation to Q (its polar factor), then its angle.
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(q, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d u = svd.matrixU();
  const Eigen::Matrix3d v = svd.matrixV();
  if ((u * v.transpose()).determinant() < 0) u.col(2) = -u.col(2);
  const Eigen::Matrix3d rotation = u * v.transpose();
  const double sine2 =
      Eigen::Vector3d(rotation(2, 1) - rotation(1, 2), rotation(0, 2) - rotation(2, 0),
                      rotation(1, 0) - rotation(0, 1))
          .norm();
  return std::atan2(sine2, rotation.trace() - 1) * kDegrees;
}

std::vector<BulgeAmount> computeAmounts(const BoundMesh& bound, const Pose& pose) {
  std::vector<BulgeAmount> amounts;
  amounts.reserve(bound.fields.size());
  for (const BulgeField& field : bound.fields) {
    const double bend = bendAngle(field, pose);
    amounts.push_back({bend, bulgeAmount(bend, field.factor, field.angle)});
  }
  return amounts;
}

bool computeAmounts(const BoundMesh& bound, const Pose& pose, std::span<float> amounts) {
  if (amounts.size() != bound.fields.size()) return false;
  for (std::size_t f = 0; f < amounts.size(); ++f) {
    const BulgeField& field = bound.fields[f];
    amounts[f] = static_cast<float>(bulgeAmount(bendAngle(field, pose), field.factor, field.angle));
  }
  return true;
}

namespace detail {

FrameLayout frameLayout(const BoundMesh& bound) {
  FrameLayout layout;
  if (!bound.valid()) return layout;
  const BoundData& data = *bound.data;
  layout.vertex_count = data.vertex_count;
  layout.joint_count = bound.joint_count;
  layout.influences = data.influences;
  layout.positions = data.positions.data();
  layout.normals = data.normals.data();
  layout.joints = data.joints.data();
  layout.weights = data.weights.data();
  layout.order = data.order.data();
  layout.field_floats = data.field_floats;
  layout.pieces = data.pieces;
  layout.field_refs = data.refs;
  return layout;
}

namespace {

bool frameArgumentsFit(const BoundMesh& bound, const Pose& pose, std::span<const float> amounts,
                       std::span<float> positions_out, std::span<float> normals_out) {
  return bound.valid() && pose.skinning.size() >= bound.joint_count &&
         amounts.size() == bound.fields.size() && positions_out.size() == 3 * bound.vertex_count &&
         (normals_out.empty() || normals_out.size() == 3 * bound.vertex_count);
}

}  // namespace

bool deformFrameWith(Kernel kernel, const BoundMesh& bound, const Pose& pose,
                     std::span<const float> amounts, std::span<float> positions_out,
                     std::span<float> normals_out, ThreadPool& pool, FrameScratch& scratch) {
  if (!frameArgumentsFit(bound, pose, amounts, positions_out, normals_out)) return false;
  if (kernel == Kernel::kAuto) kernel = autoKernel();
  if (!kernelAvailable(kernel)) return false;
  // Unused slots name joint 0, so a skeleton without joints still needs one
  // (zero) matrix for them.
  float* palette = scratch.palette(std::max<std::size_t>(bound.joint_count, 1));
  std::fill_n(palette, 16, 0.0f);
  for (std::size_t j = 0; j < bound.joint_count; ++j) {
    const Mat4& m = pose.skinning[j];
    for (std::size_t e = 0; e < 16; ++e) {
      // The bottom row is left out: it is (0 0 0 1) for an affine skinning matrix.
      palette[16 * j + e] = e % 4 == 3 ? 0.0f : static_cast<float>(m[e]);
    }
  }
  const FrameLayout layout = frameLayout(bound);
  const std::size_t pieces = layout.pieces.size();
  // About 16k vertices per hand-out: few enough to balance two busy threads.
  const std::size_t grain =
      std::max<std::size_t>(1, pieces * 16384 / std::max<std::size_t>(layout.vertex_count, 1));
  float* normals = normals_out.empty() ? nullptr : normals_out.data();
  pool.parallelFor(pieces, grain, [&](std::size_t first, std::size_t last) {
    runKernel(kernel, layout, palette, amounts.data(), first, last, positions_out.data(), normals);
  });
  return true;
}

bool deformFrameReference(const BoundMesh& bound, const Pose& pose, std::span<const float> amounts,
                          std::span<float> positions_out, std::span<float> normals_out) {
  if (!frameArgumentsFit(bound, pose, amounts, positions_out, normals_out)) return false;
  const BoundData& data = *bound.data;
  const auto influences = static_cast<std::size_t>(data.influences);
  // Each field's ranges are sorted; walk them alongside the vertices.
  std::vector<std::size_t> cursor(data.fields.size(), 0);
  for (std::size_t i = 0; i < data.vertex_count; ++i) {
    Vec3 x = load3(&data.positions[3 * i]);
    Vec3 normal = load3(&data.normals[3 * i]);
    for (std::size_t f = 0; f < data.fields.size(); ++f) {
      const FieldStore& store = data.fields[f];
      std::size_t& r = cursor[f];
      while (r < store.ranges.size() && store.ranges[r].end <= i) ++r;
      if (r >= store.ranges.size() || store.ranges[r].begin > i) continue;
      const std::size_t vertex = store.ranges[r].offset + (i - store.ranges[r].begin);
      Vec3 delta;
      if (store.compact) {
        const Vec3 axis = {store.axis[0], store.axis[1], store.axis[2]};
        const Vec3 e =
            sub(load3(&data.positions[3 * i]), {store.origin[0], store.origin[1], store.origin[2]});
        delta = add(scale(e, store.positions[2 * vertex]),
                    scale(axis, store.positions[2 * vertex + 1]));
      } else {
        delta = load3(&store.positions[3 * vertex]);
      }
      x = add(x, scale(delta, amounts[f]));
      normal = add(normal, scale(load3(&store.normals[3 * vertex]), amounts[f]));
    }
    Vec3 skinned{};
    Vec3 skinned_normal{};
    for (std::size_t s = 0; s < influences; ++s) {
      const double w = data.weights[i * influences + s];
      const Mat4& m = pose.skinning[data.joints[i * influences + s]];
      for (std::size_t r = 0; r < 3; ++r) {
        skinned[r] += w * (m[r] * x[0] + m[4 + r] * x[1] + m[8 + r] * x[2] + m[12 + r]);
        skinned_normal[r] += w * (m[r] * normal[0] + m[4 + r] * normal[1] + m[8 + r] * normal[2]);
      }
    }
    const std::size_t o = data.order[i];
    store3(&positions_out[3 * o], skinned);
    if (!normals_out.empty()) store3(&normals_out[3 * o], unit(skinned_normal));
  }
  return true;
}

}  // namespace detail

bool deformFrame(const BoundMesh& bound, const Pose& pose, std::span<const float> amounts,
                 std::span<float> positions_out, std::span<float> normals_out, ThreadPool& pool,
                 FrameScratch& scratch) {
  return detail::deformFrameWith(detail::Kernel::kAuto, bound, pose, amounts, positions_out,
                                 normals_out, pool, scratch);
}

bool deformFrame(const BoundMesh& bound, const Pose& pose, std::span<const float> amounts,
                 std::span<float> positions_out, std::span<float> normals_out, ThreadPool& pool) {
  if (!bound.valid()) return false;
  return deformFrame(bound, pose, amounts, positions_out, normals_out, pool, bound.data->scratch);
}

bool allFinite(std::span<const float> values) {
  return std::all_of(values.begin(), values.end(), [](float v) { return std::isfinite(v); });
}

}  // namespace bulgekit
