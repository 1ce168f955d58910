// bulgekit/import.h: characters from FBX, COLLADA, X, B3D and the other
// formats Open Asset Import Library (assimp) reads, as glTF 2.0 scenes.
//
// importModel reads one model file with assimp and builds a SceneDocument
// (bulgekit/scene.h) from scratch: meshes with their skin weights, the joint
// hierarchy with its bind pose and inverse bind matrices, every animation as
// glTF channels, base colours and textures, all in metres. saveImport writes
// the textures beside the scene and then the scene, through saveScene.
// inspectModel only lists what a file holds. docs/import.md states every rule
// (post-processing, units, influences, joints, textures, what is left out).
// No assimp type appears here; nothing throws.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "bulgekit/diagnostic.h"
#include "bulgekit/scene.h"

namespace bulgekit {

// Largest model file read (bytes); a larger one is refused before reading.
inline constexpr std::uint64_t kMaxImportBytes = 1ull << 30;

struct ImportOptions {
  // Metres per source unit. nullopt: from the source's own metadata (FBX
  // UnitScaleFactor, COLLADA <unit>), else 1 (the format has no units).
  std::optional<double> scale;
  // Joint influences kept per vertex: 4 (JOINTS_0/WEIGHTS_0) or 8 (and _1).
  int max_influences = 4;
};

struct ImportedSkeleton {
  std::string root;  // name of the top joint
  int joints = 0;    // joints in the skin (bones with weights, their ancestors and end joints)
  int bones = 0;     // of them, joints that carry weights
};

struct ImportedMesh {
  std::string name;
  std::size_t vertices = 0;
  std::size_t triangles = 0;
  int bones = 0;  // bones with weights on this mesh (0: a static mesh)
  int blend_shapes = 0;
};

struct ImportedAnimation {
  std::string name;
  double duration = 0;  // seconds
  int channels = 0;     // animated nodes
};

// What a model file holds, as assimp reads it (after the post-processing of
// docs/import.md, so counts are those `assimp info IN -tri -jiv` prints).
struct ImportInventory {
  std::string format;       // the file's extension, lower case, without the dot
  double unit_scale = 1;    // metres per unit found in the source
  std::string unit_source;  // where unit_scale came from ("FBX UnitScaleFactor 1", ...)
  std::vector<ImportedSkeleton> skeletons;
  std::vector<ImportedMesh> meshes;
  std::vector<ImportedAnimation> animations;
  int materials = 0;
  std::vector<std::string> not_imported;  // "2 cameras", "1 light", "3 blend shapes on mesh 'Body'"
};

struct InventoryResult {
  std::optional<ImportInventory> inventory;  // nullopt: the file could not be read (errors say why)
  std::vector<Diagnostic> diagnostics;
};

// Reads `path` with assimp and lists its skeletons, meshes and animations.
// Its skeletons count bones only (joints = bones of the largest mesh on that
// skeleton); importModel's inventory counts the joints the scene gets.
// Writes nothing. Errors (each message naming the file): not a regular file,
// larger than kMaxImportBytes, unreadable, or assimp cannot read it.
[[nodiscard]] InventoryResult inspectModel(const std::filesystem::path& path);

// A file to write beside the scene: `uri` is the name the scene's image uses.
struct ImportedTexture {
  std::string uri;
  std::vector<std::uint8_t> bytes;
};

struct ImportResult {
  std::optional<SceneDocument> document;  // nullopt on error
  std::vector<ImportedTexture> textures;
  ImportInventory inventory;
  double scale = 1;                      // metres per source unit applied
  std::size_t vertices_lost_weight = 0;  // vertices with more influences than kept
  std::vector<Diagnostic> diagnostics;  // errors, and warnings for whatever was changed or left out
};

// Imports `path`. `output` is where the scene will be saved: texture copies
// are named after its stem ("hero_skin.png" for hero.glb and skin.png) and
// referenced relative to its folder. Errors: those of inspectModel, a scale
// that is not finite and positive, max_influences other than 4 or 8, a model
// with no mesh. Warnings: vertices that lost influences (how many), vertices
// without weights, textures that could not be found or are not PNG/JPEG.
// What is left out (cameras, lights, blend shapes) is in inventory.not_imported.
[[nodiscard]] ImportResult importModel(const std::filesystem::path& path,
                                       const std::filesystem::path& output,
                                       const ImportOptions& options = {});

// Writes result.textures beside `output` (atomically each), then the scene
// with saveScene (.glb or .gltf by extension). The error names the file.
Status saveImport(const ImportResult& result, const std::filesystem::path& output);

}  // namespace bulgekit
