// Private to the scene layer's reading (src/scene*.cpp): the parts of loadScene, one file each.
//
//   scene.cpp              the SceneDocument, and loading: the .glb container, the JSON, tinygltf
//   scene_precheck.cpp     checks on the JSON before tinygltf reads it; the external files read
//   scene_file_access.cpp  tinygltf's file callbacks, which serve only those files
//   scene_check.cpp        the Checker: the model tinygltf read, checked against glTF 2.0
//   scene_accessor.cpp     accessor type tables, range checks and decoding
//   scene_skins.cpp        the node hierarchy and the skins
//   scene_primitive.cpp    the skinned primitives
//   scene_bulge.cpp        joints' bulge attributes in node extras
//   scene_json.cpp         JSON <-> tinygltf values, extras of source objects
#pragma once

#include <tiny_gltf.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "scene_impl.h"
#include "scene_uri.h"

namespace bulgekit {

inline constexpr int kByte = TINYGLTF_COMPONENT_TYPE_BYTE;
inline constexpr int kUnsignedByte = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
inline constexpr int kShort = TINYGLTF_COMPONENT_TYPE_SHORT;
inline constexpr int kUnsignedShort = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
inline constexpr int kUnsignedInt = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
inline constexpr int kFloat = TINYGLTF_COMPONENT_TYPE_FLOAT;

using Wide = unsigned __int128;  // byte arithmetic that cannot overflow

// --- accessors (scene_accessor.cpp) -----------------------------------------------

// The glTF name of a component type ("FLOAT") or element type ("VEC3"), or the number.
[[nodiscard]] std::string componentName(int type);
[[nodiscard]] std::string typeName(int type);
// Bytes of one component; 0 for a component type glTF 2.0 does not allow.
[[nodiscard]] std::size_t componentSize(int type);
// The range checks that make decodeAccessor safe: the error message, without the scene name.
[[nodiscard]] std::optional<std::string> checkAccessor(const tinygltf::Model& model, int index);
[[nodiscard]] bool allFinite(const std::vector<double>& values);

// --- files for tinygltf (scene_file_access.cpp) -----------------------------------

// What tinygltf may read: only the files bulgekit resolved (src/scene_uri.h) and read itself
// before tinygltf runs, keyed as tinygltf asks for them. tinygltf never touches the file system.
struct FileAccess {
  struct File {
    std::filesystem::path source;  // the file the bytes came from, for telling keys apart
    std::vector<unsigned char> bytes;
    int uses = 0;
  };
  using Files = std::map<std::string, File>;
  Files files;
};

// The key under which tinygltf asks for the file of `uri`.
[[nodiscard]] std::string tinygltfKey(std::string_view uri);
// Makes `loader` read files only from `access` (which must outlive the load), write none, and
// keep images undecoded.
void useFileAccess(tinygltf::TinyGLTF& loader, FileAccess& access);

// --- checks (scene_precheck.cpp, scene_check.cpp) ---------------------------------

// Checks on the JSON that must come before tinygltf reads it, and reads the external files the
// scene names into `access`; `roots` is null for a scene held in memory. False on an error.
[[nodiscard]] bool precheckJson(const SceneImpl& impl, const Json& root, bool is_glb,
                                const SceneRoots* roots, FileAccess& access,
                                std::vector<Diagnostic>& out);
// Checks the model tinygltf read against glTF 2.0; false on an error.
[[nodiscard]] bool checkModel(const SceneImpl& impl, std::vector<Diagnostic>& out);

// --- reading (scene_skins.cpp, scene_primitive.cpp, scene_bulge.cpp) --------------

// Fills impl.skins from the model (impl.parent and impl.node_order must be read); false on an
// error. Bad joint attributes are reported but do not count.
[[nodiscard]] bool readSkins(SceneImpl& impl, std::vector<Diagnostic>& out);
// Fills impl.primitives with every skinned primitive; false on an error.
[[nodiscard]] bool readPrimitives(SceneImpl& impl, std::vector<Diagnostic>& out);

struct BulgeRead {
  std::optional<BulgeAttributes> attributes;
  std::optional<std::int32_t> code;  // a valid bulge_code, even when another key is bad
  std::optional<std::string> error;
};

// The bulge attributes in a node's extras (docs/scenes.md, "Joint attributes").
[[nodiscard]] BulgeRead parseBulgeExtras(const Json& extras);
// Reads node `node`'s bulge attributes, reporting a bad value in `out` (when not null).
[[nodiscard]] std::optional<BulgeAttributes> readBulge(const SceneImpl& impl, int node,
                                                       std::vector<Diagnostic>* out);

}  // namespace bulgekit
