// Private to the import (src/import*.cpp): the aiScene → SceneDocument builder.
#pragma once

#include <assimp/scene.h>

#include <filesystem>
#include <string>
#include <vector>

#include "bulgekit/import.h"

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

// The bytes of a texture file beside the source, or an error message
// (regular files only, size checked; import.cpp).
struct TextureRead {
  std::vector<std::uint8_t> bytes;
  std::string error;
};
[[nodiscard]] TextureRead readTextureFile(const std::filesystem::path& path);

}  // namespace bulgekit
