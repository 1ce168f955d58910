// Private to the import (src/import*.cpp): the aiScene → SceneDocument builder.
#pragma once

#include <assimp/scene.h>

#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "bulgekit/import.h"
#include "scene_impl.h"

namespace bulgekit {

struct BuildInput {
  const aiScene* scene = nullptr;
  std::string name;                  // the source file, for messages
  std::filesystem::path source_dir;  // where external textures are looked for
  std::string texture_prefix;        // the output's stem and "_"
  double scale = 1;
  int max_influences = 4;
};

// Fills result.document, result.textures, result.vertices_lost_weight and
// appends to result.diagnostics (import_build.cpp).
void buildDocument(const BuildInput& input, ImportResult& result);

// Every material (and its first base-colour texture) appended to the model, in
// assimp's order; returns the materials that have a texture (import_materials.cpp).
[[nodiscard]] std::set<int> addImportedMaterials(const BuildInput& input, SceneImpl& impl,
                                                 ImportResult& result);

// Every node animation appended to the model; `node_by_name` maps a node name
// to its glTF node (import_animation.cpp).
void addImportedAnimations(const BuildInput& input, const std::map<std::string, int>& node_by_name,
                           SceneImpl& impl, ImportResult& result);

// "NAME: MESSAGE" as a warning; assimp's name, else FALLBACK<index>.
[[nodiscard]] Diagnostic importWarning(const std::string& name, std::string message);
[[nodiscard]] std::string importName(const aiString& name, const char* fallback, unsigned index);

// The bytes of a texture file beside the source, or an error message
// (regular files only, size checked; import.cpp).
struct TextureRead {
  std::vector<std::uint8_t> bytes;
  std::string error;
};
[[nodiscard]] TextureRead readTextureFile(const std::filesystem::path& path);

}  // namespace bulgekit
