#include "bulgekit/references.h"

#include <algorithm>
#include <set>

#include "bulgekit/journal.h"
#include "bulgekit/scene.h"

namespace bulgekit {

namespace {

bool isSceneFile(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension == ".gltf" || extension == ".glb";
}

std::vector<std::filesystem::path> sceneFiles(const std::filesystem::path& wire_dir) {
  std::vector<std::filesystem::path> files;
  std::error_code ec;
  for (std::filesystem::directory_iterator it(wire_dir, ec), end; !ec && it != end;
       it.increment(ec)) {
    if (it->is_regular_file(ec) && isSceneFile(it->path()) &&
        !isJournalTemporary(it->path().filename().string())) {
      files.push_back(it->path());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

void keepErrors(const std::vector<Diagnostic>& from, std::vector<Diagnostic>& into) {
  for (const Diagnostic& d : from) {
    if (d.severity == Severity::kError) into.push_back(d);
  }
}

}  // namespace

std::vector<std::filesystem::path> sceneFilesIn(const std::filesystem::path& wire_dir) {
  return sceneFiles(wire_dir);
}

ReferenceScan scanReferences(const std::filesystem::path& wire_dir) {
  ReferenceScan scan;
  for (const std::filesystem::path& file : sceneFiles(wire_dir)) {
    SceneLoadResult loaded = loadScene(file);
    keepErrors(loaded.diagnostics, scan.diagnostics);
    if (!loaded.document) continue;
    for (const BulgeReference& reference : bulgeReferences(*loaded.document)) {
      scan.references.push_back({file, reference.joint, reference.code});
    }
  }
  return scan;
}

std::vector<SceneReference> referencesTo(const ReferenceScan& scan, std::int32_t code) {
  std::vector<SceneReference> out;
  for (const SceneReference& reference : scan.references) {
    if (reference.code == code) out.push_back(reference);
  }
  return out;
}

std::vector<std::int32_t> danglingCodes(const ReferenceScan& scan, const Catalogue& catalogue) {
  std::set<std::int32_t> codes;
  for (const SceneReference& reference : scan.references) {
    if (!findDefinition(catalogue, reference.code)) codes.insert(reference.code);
  }
  return {codes.begin(), codes.end()};
}

ReferenceScan recodeReferences(const std::filesystem::path& wire_dir, std::int32_t from,
                               std::int32_t to) {
  ReferenceScan changed;
  for (const std::filesystem::path& file : sceneFiles(wire_dir)) {
    SceneLoadResult loaded = loadScene(file);
    if (!loaded.document) {
      keepErrors(loaded.diagnostics, changed.diagnostics);
      continue;
    }
    SceneDocument& document = *loaded.document;
    // Collected first: assignBulge re-reads the skins, which would invalidate the loop.
    std::vector<std::pair<std::string, BulgeAttributes>> joints;
    for (const SceneSkin& skin : sceneSkins(document)) {
      for (const RigJoint& joint : skin.skeleton.joints) {
        if (joint.bulge && joint.bulge->code == from) joints.emplace_back(joint.name, *joint.bulge);
      }
    }
    bool touched = false;
    for (auto& [name, attributes] : joints) {
      attributes.code = to;
      if (Status error = assignBulge(document, name, attributes); !error.ok()) {
        changed.diagnostics.insert(changed.diagnostics.end(), error.diagnostics.begin(),
                                   error.diagnostics.end());
        continue;
      }
      changed.references.push_back({file, name, to});
      touched = true;
    }
    if (!touched) continue;
    if (Status error = saveScene(document, file); !error.ok()) {
      changed.diagnostics.insert(changed.diagnostics.end(), error.diagnostics.begin(),
                                 error.diagnostics.end());
    }
  }
  return changed;
}

}  // namespace bulgekit
