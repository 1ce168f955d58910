// Private to the scene layer (src/scene*.cpp): what a SceneDocument holds.
#pragma once

#include <tiny_gltf.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bulgekit/scene.h"
#include "linear_algebra.h"
#include "naming.h"
#include "scene_uri.h"

namespace bulgekit {

using Json = nlohmann::json;

// Where a buffer read from the file came from; saveScene decides from this
// whether an external .bin can be left as it is.
enum class BufferOrigin { kGlbChunk, kDataUri, kExternal, kCreated };

// A sampler decoded once at load, so that evaluating a frame reads no accessor.
struct DecodedSampler {
  enum class Interpolation { kLinear, kStep, kCubicSpline };
  Interpolation interpolation = Interpolation::kLinear;
  std::vector<double> times;
  std::vector<double>
      values;     // per key: width values (CUBICSPLINE: in-tangent, value, out-tangent)
  int width = 0;  // components per value: 3, 4, or the number of morph targets
};

struct DecodedChannel {
  int node = -1;
  enum class Path { kTranslation, kRotation, kScale, kWeights };
  Path path = Path::kTranslation;
  int sampler = -1;  // index into DecodedAnimation::samplers
};

struct DecodedAnimation {
  std::vector<DecodedChannel> channels;
  std::vector<DecodedSampler> samplers;
};

struct NodeRest {
  bool has_matrix = false;
  Mat4 matrix = kIdentity;
  std::array<double, 3> translation{0, 0, 0};
  std::array<double, 4> rotation{0, 0, 0, 1};  // x y z w
  std::array<double, 3> scale{1, 1, 1};
};

// The document's private Impl, named inside the scene layer through its friend.
struct SceneAccess {
  using Impl = SceneDocument::Impl;
  static Impl& get(SceneDocument& document);
  static const Impl& get(const SceneDocument& document);
};
using SceneImpl = SceneAccess::Impl;

struct SceneDocument::Impl {
  std::string name = "untitled";
  tinygltf::Model model;

  // The JSON as read (null for a document built in memory). Objects read from
  // the file and never changed structurally are written back from here, so
  // that nothing tinygltf does not model is lost; edits of extras are applied
  // to it directly.
  Json source;
  std::filesystem::path source_dir;            // where external resources were found
  std::optional<SceneRoots> roots;             // where they may be (null: held in memory)
  std::vector<BufferOrigin> buffer_origin;     // per model buffer
  std::vector<std::string> buffer_uri;         // the external uri, per model buffer
  int own_buffer = -1;                         // buffer that new data is appended to
  std::map<std::string, std::set<int>> dirty;  // source objects changed structurally

  // Read from the model at load and after structural edits.
  std::vector<int> parent;      // per node, -1 for roots
  std::vector<int> node_order;  // parents before children
  std::vector<NodeRest> rest;
  std::vector<SkinnedPrimitive> primitives;
  std::vector<SceneSkin> skins;
  std::vector<DecodedAnimation> animations;
};

inline SceneImpl& SceneAccess::get(SceneDocument& document) {
  return *document.impl_;
}
inline const SceneImpl& SceneAccess::get(const SceneDocument& document) {
  return *document.impl_;
}

// --- shared helpers (scene.cpp) ---------------------------------------------

// Number of objects of `kind` ("nodes", "meshes", ...) that came from the file.
[[nodiscard]] std::size_t sourceCount(const SceneImpl& impl, const char* kind);
void markDirty(SceneImpl& impl, const char* kind, int index);

// The extras of an object as JSON (null when it has none): from the source
// JSON for objects read from the file, else from the tinygltf model.
[[nodiscard]] Json objectExtras(const SceneImpl& impl, const char* kind, int index);
// Sets (or, for null, removes) an object's extras in both places.
void setObjectExtras(SceneImpl& impl, const char* kind, int index, const Json& extras);

[[nodiscard]] tinygltf::Value jsonToValue(const Json& json);
[[nodiscard]] Json valueToJson(const tinygltf::Value& value);

// Decodes accessor `index` into doubles, `components` per element (normalized
// integers mapped as glTF says, sparse substitutions applied). Returns the
// error message when its data cannot be read.
[[nodiscard]] std::optional<std::string> decodeAccessor(const tinygltf::Model& model, int index,
                                                        std::vector<double>& out);
[[nodiscard]] int componentsOf(int type);

// Appends bytes to the document's own buffer in a new buffer view; returns the
// view. `target` 0 for none.
[[nodiscard]] int appendBufferView(SceneImpl& impl, const void* data, std::size_t size, int target);
// Adds a float accessor over new data (min/max set when `with_bounds`).
[[nodiscard]] int addFloatAccessor(SceneImpl& impl, const std::vector<float>& values, int type,
                                   bool with_bounds, int target);
// Adds to `animation` a LINEAR sampler from the accessors `input` (key times) and
// `output` (values), and the channel by which it drives `path` ("rotation",
// "weights", ...) of node `node`.
void addLinearChannel(tinygltf::Animation& animation, int input, int output, int node,
                      const std::string& path);
// Adds an accessor of `count` elements over `bytes` new bytes of
// `component_type` (TINYGLTF_COMPONENT_TYPE_*) and `type` (TINYGLTF_TYPE_*),
// without bounds: for joint indices and triangle indices.
[[nodiscard]] int addAccessor(SceneImpl& impl, const void* data, std::size_t bytes,
                              int component_type, int type, std::size_t count, int target);

// Reads nodes, skins, skinned primitives and animations into the caches.
// Appends diagnostics; returns false on an error that makes the document
// unusable.
bool readScene(SceneImpl& impl, std::vector<Diagnostic>& diagnostics);

// Decodes every animation (scene_animation.cpp); false on errors.
bool decodeAnimations(SceneImpl& impl, std::vector<Diagnostic>& diagnostics);
void decodeRestPose(SceneImpl& impl);
// Every node's transform at `time` in `animation` (-1 = rest), as TRS or matrix.
[[nodiscard]] std::vector<NodeRest> evaluateNodes(const SceneImpl& impl, int animation,
                                                  double time);
[[nodiscard]] std::vector<Mat4> globalTransforms(const SceneImpl& impl,
                                                 const std::vector<Mat4>& locals);
[[nodiscard]] std::vector<double> sampleChannel(const DecodedSampler& sampler, double time,
                                                bool is_rotation);

// The name the scene layer gives node `node` of `model`: its name, or "node<i>"
// (docs/scenes.md, "Names").
[[nodiscard]] inline std::string nodeNameIn(const tinygltf::Model& model, int node) {
  return nameOr(model.nodes[static_cast<std::size_t>(node)].name, "node", node);
}

[[nodiscard]] Diagnostic sceneError(const SceneImpl& impl, std::string message);
[[nodiscard]] Diagnostic sceneWarning(const SceneImpl& impl, std::string message);

// Writes `size` bytes to `path` through the one atomic writer (posix::writeFileAtomically,
// src/posix_file.h); the reason alone when it fails, for a message that names the path itself.
[[nodiscard]] std::optional<std::string> writeSceneBytes(const std::filesystem::path& path,
                                                         const void* data, std::size_t size);

}  // namespace bulgekit
