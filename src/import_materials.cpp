// The import (docs/import.md): materials' base colours and their textures,
// copied from the model file or from beside it.
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <map>
#include <set>

#include "import_impl.h"

namespace bulgekit {

namespace {

std::string fileNameFor(const std::string& prefix, std::string name) {
  for (char& c : name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_')) c = '_';
  return prefix + name;
}

bool isPng(const std::vector<std::uint8_t>& b) {
  return b.size() > 8 && b[0] == 0x89 && b[1] == 'P' && b[2] == 'N' && b[3] == 'G';
}
bool isJpeg(const std::vector<std::uint8_t>& b) {
  return b.size() > 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF;
}

class MaterialBuilder {
 public:
  MaterialBuilder(const BuildInput& input, SceneImpl& impl, ImportResult& result)
      : in_(input), scene_(*input.scene), result_(result), impl_(impl) {}

  std::set<int> addMaterials() {
    for (unsigned m = 0; m < scene_.mNumMaterials; ++m) {
      const aiMaterial& source = *scene_.mMaterials[m];
      tinygltf::Material material;
      aiString name;
      if (source.Get(AI_MATKEY_NAME, name) == AI_SUCCESS) material.name = name.C_Str();
      aiColor4D color(0.8f, 0.8f, 0.8f, 1.0f);
      if (source.Get(AI_MATKEY_BASE_COLOR, color) != AI_SUCCESS)
        source.Get(AI_MATKEY_COLOR_DIFFUSE, color);
      float opacity = 1;
      if (source.Get(AI_MATKEY_OPACITY, opacity) == AI_SUCCESS && opacity >= 0 && opacity <= 1)
        color.a = std::min(color.a, opacity);
      const auto unit = [](float v) {
        return std::isfinite(v) ? std::clamp<double>(v, 0, 1) : 1.0;
      };
      material.pbrMetallicRoughness.baseColorFactor = {unit(color.r), unit(color.g), unit(color.b),
                                                       unit(color.a)};
      if (material.pbrMetallicRoughness.baseColorFactor[3] < 1) material.alphaMode = "BLEND";
      material.pbrMetallicRoughness.metallicFactor = 0.0;
      material.pbrMetallicRoughness.roughnessFactor = 0.8;
      aiString path;
      if (source.GetTexture(aiTextureType_BASE_COLOR, 0, &path) == AI_SUCCESS ||
          source.GetTexture(aiTextureType_DIFFUSE, 0, &path) == AI_SUCCESS) {
        const int texture = textureFor(path.C_Str(), material.name);
        if (texture >= 0) {
          material.pbrMetallicRoughness.baseColorTexture.index = texture;
          textured_materials_.insert(static_cast<int>(m));
        }
      }
      impl_.model.materials.push_back(std::move(material));
    }
    return textured_materials_;
  }

  int textureFor(const std::string& path, const std::string& material) {
    if (const auto it = textures_.find(path); it != textures_.end()) return it->second;
    int texture = -1;
    std::vector<std::uint8_t> bytes;
    std::string file;
    if (const aiTexture* embedded = scene_.GetEmbeddedTexture(path.c_str())) {
      if (embedded->mHeight == 0) {
        const auto* p = reinterpret_cast<const std::uint8_t*>(embedded->pcData);
        bytes.assign(p, p + embedded->mWidth);
      }
      file = embedded->mFilename.length > 0
                 ? std::filesystem::path(embedded->mFilename.C_Str()).filename().string()
                 : fmt::format("texture{}", textures_.size());
    } else {
      // Only beside the source, or below it: a model names no file elsewhere.
      std::string normal = path;
      std::replace(normal.begin(), normal.end(), '\\', '/');
      const std::filesystem::path relative = std::filesystem::path(normal).lexically_normal();
      std::vector<std::filesystem::path> candidates;
      if (relative.is_relative() && !relative.empty() && *relative.begin() != "..")
        candidates.push_back(in_.source_dir / relative);
      candidates.push_back(in_.source_dir / relative.filename());
      std::string why;
      for (const auto& candidate : candidates) {
        TextureRead read = readTextureFile(candidate);
        if (read.error.empty()) {
          bytes = std::move(read.bytes);
          break;
        }
        why = read.error;
      }
      file = relative.filename().string();
      if (bytes.empty()) {
        result_.diagnostics.push_back(
            importWarning(in_.name, fmt::format("texture '{}' of material '{}' was not copied: {}",
                                                path, material, why.empty() ? "not found" : why)));
        textures_[path] = -1;
        return -1;
      }
    }
    const bool png = isPng(bytes);
    if (!png && !isJpeg(bytes)) {
      result_.diagnostics.push_back(importWarning(
          in_.name, fmt::format("texture '{}' of material '{}' was not copied: glTF takes PNG or "
                                "JPEG images only",
                                path, material)));
      textures_[path] = -1;
      return -1;
    }
    std::filesystem::path name(fileNameFor(in_.texture_prefix, file));
    name.replace_extension(png ? ".png" : ".jpg");
    tinygltf::Image image;
    image.uri = name.string();
    image.mimeType = png ? "image/png" : "image/jpeg";
    impl_.model.images.push_back(std::move(image));
    tinygltf::Texture gltf_texture;
    gltf_texture.source = static_cast<int>(impl_.model.images.size() - 1);
    impl_.model.textures.push_back(std::move(gltf_texture));
    texture = static_cast<int>(impl_.model.textures.size() - 1);
    result_.textures.push_back({name.string(), std::move(bytes)});
    textures_[path] = texture;
    return texture;
  }

 private:
  const BuildInput& in_;
  const aiScene& scene_;
  ImportResult& result_;
  SceneImpl& impl_;
  std::map<std::string, int> textures_;
  std::set<int> textured_materials_;
};

}  // namespace

std::set<int> addImportedMaterials(const BuildInput& input, SceneImpl& impl, ImportResult& result) {
  return MaterialBuilder(input, impl, result).addMaterials();
}

}  // namespace bulgekit
