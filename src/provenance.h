// src/provenance.h: internal helpers of the bake's provenance record (bulgekit/rebake.h,
// docs/rebake.md), shared by src/provenance.cpp and src/rebake.cpp.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "bulgekit/rebake.h"

namespace bulgekit {

// The JSON text of a glTF file: a .glb's JSON chunk (chosen by the magic, not the extension) or
// the whole file. nullopt with `error` set ("cannot read ...", "not a glTF file ...").
[[nodiscard]] std::optional<std::string> gltfJsonText(const std::filesystem::path& path,
                                                      std::string& error, bool& missing);

// The record as a JSON object, and back (the error names the field).
[[nodiscard]] nlohmann::ordered_json provenanceToJson(const BakeProvenance& provenance);
[[nodiscard]] std::optional<BakeProvenance> provenanceFromJson(const nlohmann::json& json,
                                                               std::string& error);

// The hash of the external file `uri` of a scene in `scene_folder`, read by the scene's rules
// (docs/scenes.md); "" when it cannot be read.
[[nodiscard]] std::string resourceHash(const std::filesystem::path& scene_folder,
                                       const std::string& uri);

}  // namespace bulgekit
