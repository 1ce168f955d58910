// The import (bulgekit/import.h, docs/import.md): reading a model file with
// assimp, what it holds, and writing the result.
#include "bulgekit/import.h"

#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>
#include <assimp/Importer.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <functional>
#include <memory>

#include "bulgekit/file_io.h"
#include "import_impl.h"
#include "status.h"

namespace bulgekit {

namespace {

constexpr std::uint64_t kMaxTextureBytes = 256ull << 20;

struct Bytes {
  std::vector<std::uint8_t> data;
  std::string error;
};

// O_NONBLOCK so that a FIFO or a device cannot hang the open; fstat then
// refuses whatever is not a regular file before a byte is read.
Bytes readRegular(const std::filesystem::path& path, std::uint64_t max_bytes) {
  Bytes out;
  const auto fail = [&](const std::string& reason) {
    out.data.clear();
    out.error = fmt::format("cannot read '{}': {}", path.string(), reason);
    return out;
  };
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return fail(std::strerror(errno));
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } closer{fd};
  struct stat info {};
  if (::fstat(fd, &info) != 0) return fail(std::strerror(errno));
  if (S_ISDIR(info.st_mode)) return fail("it is a directory, not a regular file");
  if (S_ISFIFO(info.st_mode)) return fail("it is a FIFO, not a regular file");
  if (!S_ISREG(info.st_mode)) return fail("it is not a regular file");
  if (static_cast<std::uint64_t>(info.st_size) > max_bytes)
    return fail(fmt::format("it is larger than {} bytes", max_bytes));
  out.data.resize(static_cast<std::size_t>(info.st_size));
  std::size_t done = 0;
  while (true) {
    if (done == out.data.size()) {
      // The file may have grown since fstat: read on, within the limit.
      if (out.data.size() >= max_bytes) {
        std::uint8_t extra;
        const ssize_t n = ::read(fd, &extra, 1);
        if (n > 0) return fail(fmt::format("it is larger than {} bytes", max_bytes));
        break;
      }
      out.data.resize(std::min<std::uint64_t>(max_bytes, out.data.size() + 65536));
    }
    const ssize_t n = ::read(fd, out.data.data() + done, out.data.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      return fail(std::strerror(errno));
    }
    if (n == 0) break;
    done += static_cast<std::size_t>(n);
  }
  out.data.resize(done);
  return out;
}

std::string lowerExtension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  if (!ext.empty() && ext[0] == '.') ext.erase(0, 1);
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

// The post-processing of docs/import.md: the steps assimp's own glTF exporter
// runs, so that vertex order and counts agree with `assimp export`.
constexpr unsigned kPostProcess = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                                  aiProcess_SortByPType | aiProcess_ValidateDataStructure;

struct Loaded {
  std::unique_ptr<Assimp::Importer> importer;
  const aiScene* scene = nullptr;
};

std::optional<Loaded> readWithAssimp(const std::filesystem::path& path,
                                     std::vector<Diagnostic>& diagnostics) {
  Bytes bytes = readRegular(path, kMaxImportBytes);
  if (!bytes.error.empty()) {
    diagnostics.push_back(errorDiagnostic(bytes.error));
    return std::nullopt;
  }
  if (bytes.data.empty()) {
    diagnostics.push_back(
        errorDiagnostic(fmt::format("cannot import '{}': the file is empty", path.string())));
    return std::nullopt;
  }
  Loaded loaded;
  loaded.importer = std::make_unique<Assimp::Importer>();
  loaded.importer->SetPropertyBool(AI_CONFIG_IMPORT_FBX_PRESERVE_PIVOTS, false);
  // Read from memory, the SMD reader would take every word of the file for the
  // name of another animation file.
  loaded.importer->SetPropertyBool(AI_CONFIG_IMPORT_SMD_LOAD_ANIMATION_LIST, false);
  // From memory: assimp opens no other file, so a hostile model cannot make
  // it read one (textures are looked up by the import itself).
  const std::string hint = lowerExtension(path);
  loaded.scene = loaded.importer->ReadFileFromMemory(bytes.data.data(), bytes.data.size(),
                                                     kPostProcess, hint.c_str());
  if (loaded.scene == nullptr || loaded.scene->mRootNode == nullptr) {
    std::string why = loaded.importer->GetErrorString();
    if (why.empty()) why = "assimp found no scene in it";
    diagnostics.push_back(
        errorDiagnostic(fmt::format("cannot import '{}': {}", path.string(), why)));
    return std::nullopt;
  }
  return loaded;
}

const aiNode* findNode(const aiNode* node, const aiString& name) {
  if (node->mName == name) return node;
  for (unsigned i = 0; i < node->mNumChildren; ++i)
    if (const aiNode* found = findNode(node->mChildren[i], name)) return found;
  return nullptr;
}

// Units: FBX says how many centimetres a unit is; COLLADA's <unit> assimp
// applies itself (as the root node's scale); the other formats have none.
void findUnits(const aiScene& scene, const std::string& format, ImportInventory& inventory) {
  inventory.unit_scale = 1;
  inventory.unit_source = "none in the file: 1 unit = 1 m";
  if (format == "dae") inventory.unit_source = "COLLADA <unit>, applied by assimp";
  if (scene.mMetaData == nullptr) return;
  double factor = 0;
  if (scene.mMetaData->Get("UnitScaleFactor", factor) || [&] {
        float f = 0;
        const bool found = scene.mMetaData->Get("UnitScaleFactor", f);
        factor = f;
        return found;
      }()) {
    if (std::isfinite(factor) && factor > 0) {
      inventory.unit_scale = factor / 100.0;
      inventory.unit_source = fmt::format("FBX UnitScaleFactor {} (cm per unit)", factor);
    }
  }
}

ImportInventory takeInventory(const aiScene& scene, const std::string& format) {
  ImportInventory inventory;
  inventory.format = format;
  findUnits(scene, format, inventory);
  inventory.materials = static_cast<int>(scene.mNumMaterials);
  // Skeletons: the top bone node of each skinned mesh, merged by name.
  for (unsigned m = 0; m < scene.mNumMeshes; ++m) {
    const aiMesh& mesh = *scene.mMeshes[m];
    ImportedMesh entry;
    entry.name = importName(mesh.mName, "mesh", m);
    entry.vertices = mesh.mNumVertices;
    for (unsigned f = 0; f < mesh.mNumFaces; ++f)
      if (mesh.mFaces[f].mNumIndices == 3) ++entry.triangles;
    entry.bones = static_cast<int>(mesh.mNumBones);
    entry.blend_shapes = static_cast<int>(mesh.mNumAnimMeshes);
    inventory.meshes.push_back(entry);
    if (mesh.mNumAnimMeshes > 0)
      inventory.not_imported.push_back(
          fmt::format("{} blend shape{} on mesh '{}'", mesh.mNumAnimMeshes,
                      mesh.mNumAnimMeshes == 1 ? "" : "s", entry.name));
    if ((mesh.mPrimitiveTypes & aiPrimitiveType_TRIANGLE) == 0)
      inventory.not_imported.push_back(
          fmt::format("mesh '{}' of points or lines (only triangles are imported)", entry.name));
    if (mesh.mNumBones == 0) continue;
    // The root: walk up from the first bone while the parent is a bone too.
    std::vector<const aiNode*> bone_nodes;
    for (unsigned b = 0; b < mesh.mNumBones; ++b)
      if (const aiNode* n = findNode(scene.mRootNode, mesh.mBones[b]->mName))
        bone_nodes.push_back(n);
    if (bone_nodes.empty()) continue;
    const auto isBone = [&](const aiNode* n) {
      return std::find(bone_nodes.begin(), bone_nodes.end(), n) != bone_nodes.end();
    };
    const aiNode* root = bone_nodes.front();
    while (root->mParent != nullptr && isBone(root->mParent)) root = root->mParent;
    const std::string root_name = importName(root->mName, "node", 0);
    auto it = std::find_if(inventory.skeletons.begin(), inventory.skeletons.end(),
                           [&](const ImportedSkeleton& s) { return s.root == root_name; });
    if (it == inventory.skeletons.end()) {
      inventory.skeletons.push_back({root_name, static_cast<int>(mesh.mNumBones), 0});
      it = inventory.skeletons.end() - 1;
    }
    it->bones = std::max(it->bones, static_cast<int>(mesh.mNumBones));
    it->joints = std::max(it->joints, it->bones);
  }
  for (unsigned a = 0; a < scene.mNumAnimations; ++a) {
    const aiAnimation& animation = *scene.mAnimations[a];
    const double tps = animation.mTicksPerSecond > 0 ? animation.mTicksPerSecond : 25.0;
    inventory.animations.push_back({importName(animation.mName, "animation", a),
                                    animation.mDuration / tps,
                                    static_cast<int>(animation.mNumChannels)});
    if (animation.mNumMeshChannels + animation.mNumMorphMeshChannels > 0)
      inventory.not_imported.push_back(
          fmt::format("{} mesh or morph channel{} of animation '{}'",
                      animation.mNumMeshChannels + animation.mNumMorphMeshChannels,
                      animation.mNumMeshChannels + animation.mNumMorphMeshChannels == 1 ? "" : "s",
                      inventory.animations.back().name));
  }
  if (scene.mNumCameras > 0)
    inventory.not_imported.push_back(
        fmt::format("{} camera{}", scene.mNumCameras, scene.mNumCameras == 1 ? "" : "s"));
  if (scene.mNumLights > 0)
    inventory.not_imported.push_back(
        fmt::format("{} light{}", scene.mNumLights, scene.mNumLights == 1 ? "" : "s"));
  return inventory;
}

}  // namespace

TextureRead readTextureFile(const std::filesystem::path& path) {
  Bytes bytes = readRegular(path, kMaxTextureBytes);
  return {std::move(bytes.data), std::move(bytes.error)};
}

InventoryResult inspectModel(const std::filesystem::path& path) {
  InventoryResult result;
  std::optional<Loaded> loaded = readWithAssimp(path, result.diagnostics);
  if (!loaded) return result;
  result.inventory = takeInventory(*loaded->scene, lowerExtension(path));
  return result;
}

ImportResult importModel(const std::filesystem::path& path, const std::filesystem::path& output,
                         const ImportOptions& options) {
  ImportResult result;
  if (options.max_influences != 4 && options.max_influences != 8) {
    result.diagnostics.push_back(errorDiagnostic(
        fmt::format("cannot import '{}': {} influences per vertex asked for; glTF keeps 4 or 8",
                    path.string(), options.max_influences)));
    return result;
  }
  if (options.scale && !(std::isfinite(*options.scale) && *options.scale > 0)) {
    result.diagnostics.push_back(errorDiagnostic(fmt::format(
        "cannot import '{}': scale {} is not a positive number", path.string(), *options.scale)));
    return result;
  }
  std::optional<Loaded> loaded = readWithAssimp(path, result.diagnostics);
  if (!loaded) return result;
  const aiScene& scene = *loaded->scene;
  result.inventory = takeInventory(scene, lowerExtension(path));
  result.scale = options.scale ? *options.scale : result.inventory.unit_scale;
  BuildInput input;
  input.scene = &scene;
  input.name = path.string();
  input.source_dir = path.parent_path();
  input.texture_prefix = output.stem().string() + "_";
  input.scale = result.scale;
  input.max_influences = options.max_influences;
  buildDocument(input, result);
  return result;
}

Status saveImport(const ImportResult& result, const std::filesystem::path& output) {
  if (!result.document)
    return errorStatus(fmt::format("nothing to write to '{}'", output.string()));
  const std::filesystem::path dir = output.parent_path();
  if (!dir.empty()) {
    std::error_code failure;
    std::filesystem::create_directories(dir, failure);
    if (failure)
      return errorStatus(
          fmt::format("cannot make the folder '{}': {}", dir.string(), failure.message()));
  }
  for (const ImportedTexture& texture : result.textures) {
    const std::filesystem::path target = dir / texture.uri;
    Status written = writeFileAtomically(
        target.string(), std::string_view(reinterpret_cast<const char*>(texture.bytes.data()),
                                          texture.bytes.size()));
    if (!written.ok()) return written;
  }
  return saveScene(*result.document, output);
}

}  // namespace bulgekit
