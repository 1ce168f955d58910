// bulgekit/references.h: which scenes use which bulge codes.
//
// A joint stores only a code (docs/words.md), so every change to a definition
// reaches every scene whose joints reference it, and a delete can break scenes
// saved long ago. This layer scans a project's wire/ folder for those
// references; the CLI and the server use it to warn before a change.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "bulgekit/catalogue.h"
#include "bulgekit/diagnostic.h"

namespace bulgekit {

struct SceneReference {
  std::filesystem::path scene;  // the .gltf or .glb file
  std::string joint;            // the joint's node name
  std::int32_t code = 0;
  bool operator==(const SceneReference&) const = default;
};

struct ReferenceScan {
  std::vector<SceneReference> references;  // by scene path, then node order
  std::vector<Diagnostic> diagnostics;     // scenes that could not be read, and why
};

// Every *.gltf and *.glb directly in `wire_dir` (any case), sorted; the
// temporary files of a journalled edit (bulgekit/journal.h) are not scenes.
// A missing folder has none.
[[nodiscard]] std::vector<std::filesystem::path> sceneFilesIn(
    const std::filesystem::path& wire_dir);

// Reads every *.gltf and *.glb directly in `wire_dir` (a missing folder is an
// empty scan) and lists each joint that holds a bulge_code.
[[nodiscard]] ReferenceScan scanReferences(const std::filesystem::path& wire_dir);

// The references to `code` alone, in scan order.
[[nodiscard]] std::vector<SceneReference> referencesTo(const ReferenceScan& scan,
                                                       std::int32_t code);

// Codes that scenes use but the catalogue lacks, ascending, each once.
[[nodiscard]] std::vector<std::int32_t> danglingCodes(const ReferenceScan& scan,
                                                      const Catalogue& catalogue);

// Rewrites, in every scene of `wire_dir` that references `from`, each such
// joint's code to `to`, keeping its other attributes. Scenes are saved
// atomically, one by one, without a journal: a kill midway leaves some on
// `from`. The CLI's recode uses editProject() with planSceneRecode()
// (bulgekit/journal.h) instead, which is crash-safe across the files.
// Returns the references changed and any scene that failed.
[[nodiscard]] ReferenceScan recodeReferences(const std::filesystem::path& wire_dir,
                                             std::int32_t from, std::int32_t to);

}  // namespace bulgekit
