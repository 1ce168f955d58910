// bindMesh (bulgekit/deformer.h) in its phases: check the mesh, set up the
// bulged joints, scan and sort the vertices, the rest normals, then for each
// field its position deltas, its normal deltas and its store; last the
// pieces (docs/deformer.md, "Binding" and "Data layout").
#include <cstring>
#include <limits>

#include "deformer_bind.h"
#include "deformer_triangles.h"

namespace bulgekit {

namespace detail {
namespace {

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

// The bulged joints that can be bound, and the faults of those that cannot.
struct FieldSetups {
  std::vector<FieldSetup> setups;
  std::vector<Diagnostic> faults;
};

FieldSetups setupFields(const Skeleton& skeleton, const Catalogue& catalogue) {
  const std::size_t joint_count = skeleton.joints.size();
  std::vector<JointPose> poses(joint_count);
  for (std::size_t j = 0; j < joint_count; ++j) poses[j] = bindPose(skeleton.joints[j]);
  FieldSetups out;
  for (std::size_t j = 0; j < joint_count; ++j) {
    if (!skeleton.joints[j].bulge) continue;
    auto setup = setupField(skeleton, poses, catalogue, static_cast<int>(j));
    if (auto* fault = std::get_if<Diagnostic>(&setup)) {
      out.faults.push_back(std::move(*fault));
    } else {
      out.setups.push_back(std::move(std::get<FieldSetup>(setup)));
    }
  }
  return out;
}

constexpr std::size_t kGrain = 16384;

// Area-weighted normal sums of the rest mesh (original order): the base of
// every normal delta, and the normals of a mesh that has none. For a mesh
// with normals only the corners near a moved triangle need them, and each
// field sums them there (the rest of the array is never touched, so never
// faulted in).
struct RestNormals {
  Buffer<float> sums;       // empty when the mesh has no triangles or nothing needs them
  bool everywhere = false;  // summed over the whole mesh (it has no normals)
};

RestNormals restNormals(const SkinnedMeshView& mesh, bool any_field, ThreadPool* pool) {
  const std::size_t n = mesh.vertexCount();
  const bool has_triangles = triangleCount(mesh) > 0;
  RestNormals rest;
  rest.everywhere = has_triangles && mesh.normals.empty();
  if (!has_triangles || !(rest.everywhere || any_field)) return rest;
  rest.sums = Buffer<float>(3 * n);
  if (!rest.everywhere) return rest;
  float* sums = rest.sums.data();
  forChunks(pool, n, kGrain, [&](std::size_t first, std::size_t last) {
    std::fill(sums + 3 * first, sums + 3 * last, 0.0f);
  });
  forTrianglesByOwner(
      mesh, pool,
      [&](std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t low,
          std::uint32_t high) {
        addOwned(sums, low, high, {a, b, c}, faceNormal(mesh.positions.data(), a, b, c));
      });
  return rest;
}

// What the position pass finds of one chunk of vertices.
struct ChunkStats {
  std::size_t count = 0;
  double largest2 = 0;  // the largest |delta|²
  bool compact = true;
};

// The field's position deltas, written at the vertices it moves (marked
// kMoves in `state`, every other state cleared), with its vertex count and
// largest delta; returns whether the compact form holds at every vertex.
bool positionDeltas(const SkinnedMeshView& mesh, const VertexScan& scan, FieldSetup& setup,
                    float* positions, std::uint8_t* state, std::vector<ChunkStats>& chunk_stats,
                    ThreadPool* pool) {
  BulgeField& field = setup.field;
  const std::size_t n = mesh.vertexCount();
  const auto influences = static_cast<std::size_t>(mesh.influences);
  const auto joint = static_cast<std::uint16_t>(field.joint);
  const double origin_size = norm(field.origin);
  forChunks(pool, n, kGrain, [&](std::size_t first, std::size_t last) {
    ChunkStats stats;
    std::fill(state + first, state + last, std::uint8_t{0});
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
  return compact;
}

// Normal deltas: how the area-weighted normal of each corner of a moved
// triangle turns when the whole field is applied. Find the moved triangles
// and mark their corners (kTurns); find the triangles around those corners,
// which are all a corner's rest sum needs (unless the rest sums are known
// everywhere); over those lists only, gather the rest sums and, in `normals`
// itself, the sums of the change; then turn the sums into deltas. A vertex's
// sums are added in triangle order, as a scan of every triangle would add
// them. `zeroed`: `normals` is cleared already.
void normalDeltas(const SkinnedMeshView& mesh, const std::vector<Stretch>& stretches,
                  const float* positions, float* normals, bool zeroed, std::uint8_t* state,
                  RestNormals& rest_normals, ThreadPool* pool) {
  const std::size_t n = mesh.vertexCount();
  const bool rest_everywhere = rest_normals.everywhere;
  float* rest_sums = rest_normals.sums.data();
  const std::vector<std::uint32_t> moved = flaggedTriangles(mesh, stretches, state, kMoves, pool);
  // Marking a corner starts its sums: only marked corners' sums are ever
  // read (the finish below), so the triangles around them add to marked
  // corners only, and nothing else needs clearing.
  for (std::uint32_t t : moved) {
    for (std::uint32_t corner : corners(mesh, t)) {
      if (state[corner] & kTurns) continue;
      state[corner] |= kTurns;
      if (!zeroed) std::fill_n(&normals[3 * std::size_t{corner}], 3, 0.0f);
      if (!rest_everywhere) std::fill_n(&rest_sums[3 * std::size_t{corner}], 3, 0.0f);
    }
  }
  // Where the rest sums are known everywhere, only moved triangles add
  // anything; otherwise every triangle at a marked corner adds to its rest
  // sum.
  std::vector<std::uint32_t> around;
  if (!rest_everywhere) around = flaggedTriangles(mesh, stretches, state, kTurns, pool);
  forListedByOwner(
      mesh, rest_everywhere ? moved : around, pool,
      [&](std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t low,
          std::uint32_t high) {
        const Vec3 rest = faceNormal(mesh.positions.data(), a, b, c);
        if (!rest_everywhere) {
          for (std::uint32_t corner : {a, b, c}) {
            if (corner < low || corner >= high || !(state[corner] & kTurns)) continue;
            float* at = &rest_sums[3 * std::size_t{corner}];
            for (std::size_t k = 0; k < 3; ++k) at[k] += static_cast<float>(rest[k]);
          }
        }
        // A moved triangle's corners are all marked.
        if ((state[a] | state[b] | state[c]) & kMoves) {
          addOwned(
              normals, low, high, {a, b, c},
              sub(displacedFaceNormal(mesh.positions.data(), positions, state, a, b, c), rest));
        }
      });
  forChunks(pool, n, kGrain, [&](std::size_t first, std::size_t last) {
    for (std::size_t v = first; v < last; ++v) {
      if (!(state[v] & kTurns)) continue;
      const Vec3 rest = load3(&rest_sums[3 * v]);
      const Vec3 moved_sum = add(rest, load3(&normals[3 * v]));
      store3(&normals[3 * v], sub(unit(moved_sum), unit(rest)));
    }
  });
}

}  // namespace
}  // namespace detail

BindResult bindMesh(const Skeleton& skeleton, const SkinnedMeshView& mesh,
                    const Catalogue& catalogue, const BindOptions& options) {
  using namespace detail;
  BindResult result;
  std::vector<Stretch> stretches;
  if (std::optional<std::string> fault = checkMesh(skeleton, mesh, options.pool, stretches)) {
    result.diagnostics.push_back(error("cannot bind the mesh: " + *fault));
    return result;
  }
  ThreadPool* pool = options.pool;
  const std::size_t n = mesh.vertexCount();
  const std::size_t joint_count = skeleton.joints.size();
  FieldSetups fields = setupFields(skeleton, catalogue);
  std::vector<FieldSetup>& setups = fields.setups;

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
  result.diagnostics = std::move(fields.faults);

  RestNormals rest_normals = restNormals(mesh, !setups.empty(), pool);
  auto data = std::make_unique<BoundData>();
  data->vertex_count = n;
  data->influences = mesh.influences;
  sortVertices(mesh, scan, joint_count,
               rest_normals.sums.size() == 0 ? nullptr : rest_normals.sums.data(), pool, *data);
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
  std::vector<ChunkStats> chunk_stats((n + kGrain - 1) / kGrain);

  data->fields.resize(setups.size());
  for (std::size_t f = 0; f < setups.size(); ++f) {
    BulgeField& field = setups[f].field;
    float* positions = scratch_positions.data();
    float* normals = scratch_normals.data();
    if (options.dense_fields) {
      assignLarge(field.position_deltas, 3 * n, 0.0f);
      assignLarge(field.normal_deltas, 3 * n, 0.0f);
      positions = field.position_deltas.data();
      normals = field.normal_deltas.data();
    }
    const bool compact =
        positionDeltas(mesh, scan, setups[f], positions, state.data(), chunk_stats, pool);
    if (field.vertex_count == 0) {
      Diagnostic warning;
      warning.severity = Severity::kWarning;
      warning.message = "joint " +
                        quoted(skeleton.joints[static_cast<std::size_t>(field.joint)].name) +
                        " has a bulge but no vertex weighs on it";
      warning.code = field.code;
      result.diagnostics.push_back(std::move(warning));
    }
    if (rest_normals.sums.size() > 0 && field.vertex_count > 0) {
      normalDeltas(mesh, stretches, positions, normals, options.dense_fields, state.data(),
                   rest_normals, pool);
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
  BoundMeshAccess::setData(result.bound, std::move(data));
  return result;
}

}  // namespace bulgekit
