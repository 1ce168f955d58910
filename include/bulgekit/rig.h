// bulgekit/rig.h: skeletons, skinned meshes and bulge attributes as plain values.
//
// This is what the deformer works on. It knows nothing of glTF: the scene layer
// (bulgekit/scene.h) fills these structs from a file and writes results back.
// Matrices are 4x4, column-major, as in glTF. "Bind space" is the space of the
// mesh's vertices in its bind pose (glTF: the mesh's own space).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace bulgekit {

using Mat4 = std::array<double, 16>;  // column-major: element (row r, column c) is m[c * 4 + r]

inline constexpr Mat4 kIdentity = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};

// What a joint stores about its bulge (docs/scenes.md, "Joint attributes"): the code, never the
// shape.
struct BulgeAttributes {
  std::int32_t code = 0;
  double factor = 1.0;  // gain on the whole bulge
  double angle = 90.0;  // degrees of bend at which the bulge is full; 0 = always full
  bool mirror = false;  // read the sections at 360 - theta (for the opposite limb)
  std::string driver;   // joint whose bend drives the bulge; empty = the first child
  bool operator==(const BulgeAttributes&) const = default;
};

struct RigJoint {
  std::string name;
  int parent = -1;            // nearest ancestor that is a joint of the same skin, or -1
  std::vector<int> children;  // joints of the same skin whose parent this is, in node order
  Mat4 inverse_bind = kIdentity;
  std::optional<BulgeAttributes> bulge;
};

// The joints of one skin, in the skin's order: a mesh's joint indices point here.
struct Skeleton {
  std::vector<RigJoint> joints;
};

// One skinned triangle mesh in bind space.
struct SkinnedMesh {
  std::vector<float> positions;        // x y z per vertex
  std::vector<float> normals;          // x y z per vertex, or empty
  std::vector<std::uint32_t> indices;  // three per triangle; empty = non-indexed triangles
  int influences = 4;                  // joints per vertex: 4 (JOINTS_0) or 8 (with JOINTS_1)
  std::vector<std::uint16_t> joints;   // `influences` per vertex, indices into Skeleton::joints
  std::vector<float> weights;          // `influences` per vertex, summing to 1

  [[nodiscard]] std::size_t vertexCount() const { return positions.size() / 3; }
};

// The same mesh as views of arrays someone else owns (a numpy array, a
// mapped file, an engine's buffers), so that binding reads them in place. A
// SkinnedMesh converts to it implicitly; the arrays must outlive the call.
struct SkinnedMeshView {
  std::span<const float> positions;
  std::span<const float> normals;
  std::span<const std::uint32_t> indices;
  int influences = 4;
  std::span<const std::uint16_t> joints;
  std::span<const float> weights;

  SkinnedMeshView() = default;
  SkinnedMeshView(const SkinnedMesh& mesh)  // NOLINT(google-explicit-constructor): a view of it
      : positions(mesh.positions),
        normals(mesh.normals),
        indices(mesh.indices),
        influences(mesh.influences),
        joints(mesh.joints),
        weights(mesh.weights) {}
  [[nodiscard]] std::size_t vertexCount() const { return positions.size() / 3; }
};

// A pose: one skinning matrix per joint, mapping bind space to the posed mesh
// space (glTF: inverse(mesh global) * joint global * inverse bind matrix).
// The bind pose is every matrix the identity.
struct Pose {
  std::vector<Mat4> skinning;
};

}  // namespace bulgekit
