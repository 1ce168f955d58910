// bulgekit/scene.h: glTF 2.0 scenes in and out (docs/scenes.md; OBJ output: docs/baking.md).
//
// The scene layer reads a .gltf or .glb file into a SceneDocument, hands the
// deformer plain values (SkinnedMesh, Skeleton, Pose from bulgekit/rig.h),
// edits the joint attributes kept in node `extras`, and writes results back:
// the scene itself, a deformed static copy, an OBJ, or morph targets and their
// animated weights for a bake. It is built on tinygltf, but no tinygltf type
// appears here. docs/scenes.md lists every feature read, every output and
// every diagnostic.
//
// Conventions. Indices named `node`, `mesh`, `skin`, `animation` are glTF
// indices into the file's arrays. A "skinned primitive" is one triangle
// primitive of a mesh instantiated by a node that also has a skin; the
// functions below refer to it by its index in skinnedPrimitives(). Times are
// in seconds. Nothing here throws; failures are returned as Diagnostic values
// (line 0, the message naming the scene and what is wrong).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "bulgekit/diagnostic.h"
#include "bulgekit/rig.h"

namespace bulgekit {

// One glTF document and what was read from it. Copying makes an independent
// deep copy (buffers included); moving is cheap. A default-constructed
// document is an empty scene with no nodes, named "untitled".
class SceneDocument {
 public:
  SceneDocument();
  ~SceneDocument();
  SceneDocument(const SceneDocument& other);
  SceneDocument& operator=(const SceneDocument& other);
  SceneDocument(SceneDocument&& other) noexcept;
  SceneDocument& operator=(SceneDocument&& other) noexcept;

  // The name used in diagnostics: the path the document was read from, the
  // name given to loadSceneFromMemory, or the name of a built-in scene.
  [[nodiscard]] const std::string& name() const;

 private:
  // What the document holds, defined in the library (src/scene_impl.h) and reached only
  // through its friend there.
  struct Impl;
  friend struct SceneAccess;
  std::unique_ptr<Impl> impl_;
};

// What loadScene returns. `document` is empty when the file could not be read
// as a usable glTF scene; every reason is an error in `diagnostics`. Errors in
// joint attributes (a bad `bulge_*` value) leave the document present, with no
// bulge on that joint, so that `assign` and `unassign` can repair them; callers
// that deform must still check hasErrors(diagnostics). Warnings (weights
// renormalised, unsupported primitive modes skipped, ...) never remove it.
struct SceneLoadResult {
  std::optional<SceneDocument> document;
  std::vector<Diagnostic> diagnostics;
};

// Reads a .gltf (buffers external, beside it, or embedded as data URIs) or a
// .glb (chosen by the first four bytes, not the extension), then checks every
// index, range and number the scene layer relies on and extracts the skinned
// primitives, skins and animations. Never throws and never crashes on bad input.
// `path` must be a regular file (symbolic links followed) of at most 4 GiB; a
// FIFO or a device is an error at once. Every external buffer and image must
// resolve, with symbolic links followed, to a regular file inside the scene's
// folder or its project's root (docs/scenes.md, "Files a scene names"); no
// other file is opened.
[[nodiscard]] SceneLoadResult loadScene(const std::filesystem::path& path);

// The same from bytes in memory (a fuzzer, a browser upload). `name` is used in
// diagnostics. External buffers and images are resolved under the same rules,
// relative to `base_dir` and inside it or its project; when `base_dir` is
// empty, an external buffer is an error and an external image is kept unread
// (no file access).
[[nodiscard]] SceneLoadResult loadSceneFromMemory(std::span<const std::uint8_t> bytes,
                                                  std::string_view name,
                                                  const std::filesystem::path& base_dir = {});

// ---------------------------------------------------------------------------
// Reading

// One skinned triangle primitive, in bind space (the mesh's own space).
struct SkinnedPrimitive {
  int node = -1;       // the node that instantiates the mesh with a skin
  int mesh = -1;       // glTF mesh index
  int primitive = -1;  // index in that mesh's `primitives`
  int skin = -1;       // glTF skin index: geometry.joints index sceneSkins()[skin]
  std::string name;    // "MESH[PRIMITIVE]" (mesh name, or "mesh<i>"), for messages
  SkinnedMesh geometry;
};

// One glTF skin as the deformer sees it.
struct SceneSkin {
  std::string name;              // the skin's name, or "skin<i>"
  std::vector<int> joint_nodes;  // glTF node of each joint, in the skin's order
  Skeleton skeleton;             // RigJoint i is joint_nodes[i]; bulges from node extras
};

// Every skinned triangle primitive: nodes in index order, then primitives in
// order. Primitives of other modes are skipped (a warning at load).
[[nodiscard]] const std::vector<SkinnedPrimitive>& skinnedPrimitives(const SceneDocument& document);

// Every skin, in the file's order. RigJoint::parent is the nearest ancestor node
// that is a joint of the same skin; RigJoint::children are the joints whose
// parent it is, in depth-first node order (a node's `children` array order);
// names are node names, or "node<i>" when a node has none. Joint attributes
// are re-read after every assignBulge / unassignBulge.
[[nodiscard]] const std::vector<SceneSkin>& sceneSkins(const SceneDocument& document);

// The name the scene layer gives node `node`: its name, or "node<i>".
[[nodiscard]] std::string nodeName(const SceneDocument& document, int node);

// Number of nodes in the document.
[[nodiscard]] int nodeCount(const SceneDocument& document);

// ---------------------------------------------------------------------------
// Animation

struct AnimationInfo {
  std::string name;           // the animation's name, or "animation<i>"
  double start = 0;           // earliest keyframe time
  double duration = 0;        // latest keyframe time (glTF time 0 is the start of playback)
  std::vector<double> times;  // union of every sampler's keyframe times, sorted, unique
};

// Every animation in the file's order.
[[nodiscard]] std::vector<AnimationInfo> animations(const SceneDocument& document);

// The animation called `name_or_index`, else the one at that decimal index;
// nullopt when neither exists.
[[nodiscard]] std::optional<int> findAnimation(const SceneDocument& document,
                                               std::string_view name_or_index);

// Local transform of every node at `time` in `animation` (-1 = none: the rest
// pose from each node's matrix or translation/rotation/scale). Channels with
// LINEAR (slerp for rotations), STEP and CUBICSPLINE (cubic Hermite,
// quaternions normalised) samplers; before the first and after the last
// keyframe the end values are held. An out-of-range animation is the rest pose.
[[nodiscard]] std::vector<Mat4> nodeLocalTransforms(const SceneDocument& document, int animation,
                                                    double time);

// Global (world) transform of every node, from nodeLocalTransforms.
[[nodiscard]] std::vector<Mat4> nodeGlobalTransforms(const SceneDocument& document, int animation,
                                                     double time);

// The skinning matrices of skin `skin` for a mesh instantiated by `mesh_node`:
// inverse(global of mesh_node) * global of joint * inverse bind matrix. With
// animation -1 and the joints at their bind pose this is every matrix the
// identity. An out-of-range skin or node gives an empty Pose.
[[nodiscard]] Pose skinPose(const SceneDocument& document, int skin, int mesh_node, int animation,
                            double time);

// skinPose for skinned primitive `primitive` (its skin and node).
[[nodiscard]] Pose poseAt(const SceneDocument& document, std::size_t primitive, int animation,
                          double time);

// Morph-target weights of node `node` at `time`: the animation's "weights"
// channel when it has one, else node.weights, else mesh.weights, else zeros;
// one per target of the node's mesh (empty without a mesh or targets).
[[nodiscard]] std::vector<double> morphWeightsAt(const SceneDocument& document, int node,
                                                 int animation, double time);

// ---------------------------------------------------------------------------
// Joint attributes (docs/scenes.md, "Joint attributes"): flat keys in the joint node's `extras`:
// bulge_code (integer), bulge_factor (number), bulge_angle (number, degrees),
// bulge_mirror (boolean), bulge_driver (string).

// Writes `attributes` on the joint node named `joint_name` (a node name, or
// "node<i>"): bulge_code, bulge_factor, bulge_angle and bulge_mirror always,
// bulge_driver when the driver is not empty (an old one is removed when it is).
// Other extras are left as they were. Errors: no node of that name is a joint
// of any skin, the name is ambiguous, the code is outside 0..2147483647, factor
// or angle not finite, angle negative, or the driver not a joint of a skin
// that also holds this joint.
Status assignBulge(SceneDocument& document, std::string_view joint_name,
                   const BulgeAttributes& attributes);

// Removes every bulge_* key written by assignBulge from the joint node's
// extras (a joint without them is left as it is). Error when no node of that
// name is a joint of any skin, or the name is ambiguous.
Status unassignBulge(SceneDocument& document, std::string_view joint_name);

struct BulgeReference {
  std::string joint;  // joint name (node name or "node<i>")
  int node = -1;
  std::int32_t code = 0;
};

// Every joint (of any skin, each node once, in node order) whose extras hold a
// valid bulge_code, even when another bulge_* key is bad: what the project
// layer searches to find references.
[[nodiscard]] std::vector<BulgeReference> bulgeReferences(const SceneDocument& document);

// ---------------------------------------------------------------------------
// Saving

// Writes the document to `path`: GLB when the extension is .glb (any case),
// else glTF JSON. Atomic: a temporary file beside the target is written,
// flushed and renamed over it.
//  - Objects read from the file and not changed are written back exactly as
//    they were read (every property, extras and extensions included).
//  - .glb: every buffer is merged into the one BIN chunk.
//  - .gltf: a buffer that was an external file, is unchanged and resolves to
//    the same file from the target's folder keeps its uri (the file is not
//    rewritten); every other buffer is embedded as a base64 data URI. Images
//    keep their uri when it still resolves, else are embedded as data URIs.
Status saveScene(const SceneDocument& document, const std::filesystem::path& path);

// The bytes saveScene would write, without touching the disk: GLB when
// `binary`, else glTF JSON with every buffer embedded.
struct SceneBytes {
  std::vector<std::uint8_t> bytes;
  std::vector<Diagnostic> diagnostics;  // the error, when there is one
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};
[[nodiscard]] SceneBytes encodeScene(const SceneDocument& document, bool binary);

// ---------------------------------------------------------------------------
// Writing results

// New positions (and normals) for one skinned primitive, x y z per vertex, in
// the order of its POSITION accessor, in the mesh node's space at the pose.
struct DeformedPrimitive {
  std::size_t primitive = 0;  // index in skinnedPrimitives()
  std::vector<float> positions;
  std::vector<float> normals;  // empty: keep no normals
};

// Turns the document into a static snapshot of the pose at `time` in
// `animation` (-1 = rest): every node's transform and morph weights are set to
// their values at that time and the animations are removed; each node owning a
// listed primitive gets a new mesh (a copy of its own, the listed primitives
// with the new POSITION/NORMAL, without JOINTS_n/WEIGHTS_n, TANGENT and morph
// targets) and loses its skin. Other skinned nodes keep their skin (they show
// the frozen pose). The skinned-primitive list is read again afterwards.
Status replaceWithDeformedMeshes(SceneDocument& document,
                                 std::span<const DeformedPrimitive> deformed, int animation = -1,
                                 double time = 0);

// The same primitives in world space, as a glTF viewer shows a skinned mesh:
// positions and normals taken from the mesh node's space by the node's global
// transform at `time` in `animation` (which the deformed positions were
// computed at), so the result is the joints' world transforms applied to the
// mesh; the node's own transform has no effect, as glTF requires of skinned
// meshes. Normals are transformed by the inverse transpose and made unit.
[[nodiscard]] std::vector<DeformedPrimitive> deformedInWorldSpace(
    const SceneDocument& document, std::span<const DeformedPrimitive> deformed, int animation,
    double time);

// OBJ text for the listed primitives, in the order given: for each an `o NAME`
// line, its `v` lines in POSITION accessor order, `vn` lines when normals are
// given, then its faces (1-based, offset by the vertices before it). Numbers
// are written in the shortest form that reads back to the same float; they
// are in whatever space `deformed` is in.
[[nodiscard]] std::string formatObj(const SceneDocument& document,
                                    std::span<const DeformedPrimitive> deformed);

// formatObj written atomically to `path`.
Status writeObj(const SceneDocument& document, std::span<const DeformedPrimitive> deformed,
                const std::filesystem::path& path);

// One morph target: x y z per vertex of the primitive.
struct MorphTarget {
  std::string name;
  std::vector<float> position_deltas;
  std::vector<float> normal_deltas;  // empty: the target moves no normal; ignored when the
                                     // primitive has no NORMAL (glTF forbids it then)
};

// How addMorphTargets writes a target's accessors.
struct MorphTargetEncoding {
  bool sparse_positions = false;  // a sparse accessor: indices and values of the moved vertices
  bool sparse_normals = false;
  int index_component_type = 0;  // of the sparse indices: 5121, 5123 or 5125 (glTF codes)
  bool quantized = false;        // normalized int16 (KHR_mesh_quantization)
};

struct MorphTargetOptions {
  // Write the deltas as normalized int16 values, each target scaled by the
  // largest |component| of its position and normal deltas; the extension
  // KHR_mesh_quantization is added to extensionsUsed and extensionsRequired.
  bool quantize = false;
};

struct MorphTargetsAdded {
  int first_target = -1;  // index of the first new target in the mesh's targets
  int target_count = 0;   // targets of the mesh after the call
  std::vector<MorphTargetEncoding> encodings;  // one per target given
  // One per target given: the weight that applies the target's deltas at
  // full strength (1, or with quantize the scale the deltas were divided by).
  std::vector<double> weight_scales;
  std::vector<Diagnostic> diagnostics;  // the error, when there is one
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// Appends `targets` to the glTF mesh primitive behind skinned primitive
// `primitive`: POSITION (with min/max) and NORMAL accessors, mesh.weights
// extended with 0, extras.targetNames extended with the names. An attribute
// whose deltas are zero at most vertices is a sparse accessor (no bufferView,
// the non-zero elements as indices of the smallest type that holds them and
// values) whenever that is smaller than the dense one (docs/baking.md). The
// mesh's other primitives get as many all-zero targets (accessors without
// data), as glTF requires; existing "weights" animation channels of nodes
// using the mesh are padded with zeros. Errors: out-of-range primitive, wrong
// array sizes, non-finite values.
[[nodiscard]] MorphTargetsAdded addMorphTargets(SceneDocument& document, std::size_t primitive,
                                                std::span<const MorphTarget> targets,
                                                const MorphTargetOptions& options = {});

// Number of morph targets of mesh `mesh` (0 when out of range).
[[nodiscard]] int morphTargetCount(const SceneDocument& document, int mesh);

// The morph targets of skinned primitive `primitive` as read back from the
// document (names from extras.targetNames, or "target<i>"); missing attributes
// read as empty vectors.
[[nodiscard]] std::vector<MorphTarget> readMorphTargets(const SceneDocument& document,
                                                        std::size_t primitive);

struct MorphAnimationAdded {
  int animation = -1;
  std::vector<Diagnostic> diagnostics;  // the error, when there is one
  [[nodiscard]] bool ok() const { return !hasErrors(diagnostics); }
};

// Adds a LINEAR "weights" channel for node `mesh_node` (which must have a mesh
// with morph targets) to animation `animation`, or to a new animation named
// `new_name` when `animation` is -1. `weights` holds, for each time, one value
// per target of the mesh (times.size() * targets values, frame after frame).
// Errors: times empty, not finite, negative or not strictly increasing; wrong
// weights size or non-finite weights; the animation already animates this
// node's weights; out-of-range node or animation.
[[nodiscard]] MorphAnimationAdded addMorphWeightAnimation(SceneDocument& document, int mesh_node,
                                                          std::span<const double> times,
                                                          std::span<const float> weights,
                                                          int animation = -1,
                                                          std::string_view new_name = "bulges");

// Rewrites every WEIGHTS_n accessor whose weights do not sum to 1 as closely as
// the glTF validator demands (float32 sum within 2e-7 per non-zero weight) as
// float weights divided by their sum, so that what is saved is valid even
// when the file read was not. Returns the number of vertices changed.
[[nodiscard]] std::size_t normaliseSkinWeights(SceneDocument& document);

// ---------------------------------------------------------------------------
// Built-in scene

inline constexpr std::string_view kDemoArmName = "demo_arm";

// The demo arm (docs/scenes.md): a tapered tube, 48 segments around and 96
// along, closed at both ends, running along +X from "shoulder" (at the origin)
// through "elbow" (x = 0.30) and "wrist" (x = 0.56) to the end joint "hand"
// (x = 0.64), skinned smoothly across the elbow and the wrist. Every joint's
// local +Z is the front of the arm (theta = 0, the biceps side). Animation
// "elbow_bend" turns the elbow about its local -Y from 0 to 120 degrees and
// back over 2 s, folding the forearm forward. The mesh node is "arm".
[[nodiscard]] SceneDocument makeDemoArmScene();

// Adds the demo arm's second clip, "elbow_wave" (docs/scenes.md), to a scene
// made by makeDemoArmScene: the elbow bends 0-70-0-70-0 degrees and twists
// ±30 degrees about the forearm while the shoulder lifts 25 degrees, over 2 s.
// `bulge demo` bakes it for the example page that blends two clips. Returns
// the new animation's index, -1 when `document` lacks the arm's joints.
int addDemoArmWave(SceneDocument& document);

}  // namespace bulgekit
