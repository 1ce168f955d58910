// The 3-D preview of `bulge serve` (docs/serve.md): the cache of preview
// engines (bulgekit/server.h), one per previewed code, and /api/preview/setup
// and /api/preview.
#include <algorithm>
#include <cmath>
#include <set>
#include <string>

#include <fmt/format.h>

#include "bulgekit/scene.h"
#include "server_api.h"

namespace bulgekit::server {

namespace {

constexpr std::size_t kMaxPreviewEngines = 4;

}  // namespace

// Builds (or reuses) the preview of `code`: the first scene of wire/ whose
// joints reference it (or `scene`, when given), else the demo arm.
PreviewCache::Entry& PreviewCache::entryFor(const CatalogueStore& store, std::int32_t code,
                                            const std::string& wanted_scene, bool rebuild) {
  auto found = entries.find(code);
  if (found != entries.end() && !rebuild &&
      (wanted_scene.empty() || wanted_scene == found->second.scene)) {
    found->second.last_used = ++clock;
    return found->second;
  }
  const ReferenceScan scan = scanReferences(store.project.wire());
  const std::vector<SceneReference> references = referencesTo(scan, code);
  std::vector<std::string> candidates;
  for (const SceneReference& r : references) {
    const std::string name = store.relative(r.scene);
    if (std::find(candidates.begin(), candidates.end(), name) == candidates.end()) {
      candidates.push_back(name);
    }
  }
  if (!wanted_scene.empty() && wanted_scene != kDemoArmName &&
      std::find(candidates.begin(), candidates.end(), wanted_scene) == candidates.end()) {
    throw HttpError{404,
                    fmt::format("no scene '{}' in wire/ references code {}", wanted_scene, code)};
  }
  std::vector<PreviewMesh> meshes;
  json joints = json::array();
  std::string chosen;
  json notes = json::array();
  for (const std::string& name : candidates) {
    if (!wanted_scene.empty() && name != wanted_scene) continue;
    SceneLoadResult loaded = loadScene(store.project.root / name);
    if (!loaded.document || hasErrors(loaded.diagnostics)) {
      notes.push_back(fmt::format("{} could not be read for the preview", name));
      continue;
    }
    const std::vector<SceneSkin>& skins = sceneSkins(*loaded.document);
    for (const SkinnedPrimitive& primitive : skinnedPrimitives(*loaded.document)) {
      if (primitive.skin < 0 || static_cast<std::size_t>(primitive.skin) >= skins.size()) continue;
      PreviewMesh mesh;
      mesh.name = fmt::format("{}: {}", name, primitive.name);
      mesh.skeleton = skins[primitive.skin].skeleton;
      bool any = false;
      for (RigJoint& joint : mesh.skeleton.joints) {
        if (joint.bulge && joint.bulge->code == code) {
          any = true;
        } else {
          joint.bulge.reset();
        }
      }
      if (!any) continue;
      mesh.mesh = primitive.geometry;
      meshes.push_back(std::move(mesh));
    }
    if (meshes.empty()) continue;
    for (const SceneSkin& skin : skins) {
      for (const RigJoint& joint : skin.skeleton.joints) {
        if (!joint.bulge || joint.bulge->code != code) continue;
        joints.push_back({{"joint", joint.name},
                          {"bulge_angle", joint.bulge->angle},
                          {"factor", joint.bulge->factor},
                          {"mirror", joint.bulge->mirror}});
      }
    }
    chosen = name;
    break;
  }
  if (meshes.empty()) {
    meshes = demoArmPreview(code);
    chosen = std::string(kDemoArmName);
    joints = json::array(
        {{{"joint", "shoulder"}, {"bulge_angle", 90.0}, {"factor", 1.0}, {"mirror", false}}});
  }
  // The page draws each previewed bone and its 0° side (docs/deformer.md, Binding).
  json bones = json::array();
  std::set<std::string> boned;  // primitives of one skin share its bones
  for (const PreviewMesh& mesh : meshes) {
    for (const RigJoint& joint : mesh.skeleton.joints) {
      if (!joint.bulge || joint.children.empty() || !boned.insert(joint.name).second) continue;
      bones.push_back(
          {{"joint", joint.name},
           {"inverse_bind", joint.inverse_bind},
           {"child_inverse_bind", mesh.skeleton.joints[joint.children[0]].inverse_bind}});
    }
  }
  double max_angle = 0;
  for (const json& j : joints) max_angle = std::max(max_angle, j["bulge_angle"].get<double>());
  if (entries.size() >= kMaxPreviewEngines && !entries.count(code)) {
    auto oldest = std::min_element(
        entries.begin(), entries.end(),
        [](const auto& a, const auto& b) { return a.second.last_used < b.second.last_used; });
    entries.erase(oldest);
  }
  Entry& entry = entries[code];
  entry.scene = chosen;
  entry.engine = std::make_unique<PreviewEngine>(std::move(meshes), threads);
  entry.last_used = ++clock;
  json scenes_json = candidates;
  entry.setup = {{"code", code},
                 {"source", chosen == kDemoArmName ? "demo" : "scene"},
                 {"scene", chosen},
                 {"scenes", std::move(scenes_json)},
                 {"joints", std::move(joints)},
                 {"bones", std::move(bones)},
                 // A bulge_angle of 0 means always full; the slider still needs a range.
                 {"bulge_angle", max_angle > 0 ? max_angle : 90.0},
                 {"meshes", entry.engine->meshNames()},
                 {"vertex_count", entry.engine->vertexCount()},
                 {"triangle_count", entry.engine->indices().size() / 3},
                 {"notes", std::move(notes)}};
  return entry;
}

void PreviewCache::clear() {
  std::lock_guard lock(mutex);
  entries.clear();
}

void previewSetup(Api& api, const httplib::Request& req, httplib::Response& res) {
  CatalogueStore& store = api.catalogue;
  if (!req.has_param("code")) throw HttpError{400, "parameter 'code' is required"};
  const std::int32_t code = parseCode(req.get_param_value("code"));
  const std::string scene = req.has_param("scene") ? req.get_param_value("scene") : "";
  std::lock_guard lock(api.previews.mutex);
  PreviewCache::Entry& entry = api.previews.entryFor(store, code, scene, true);
  json out = entry.setup;
  out["indices"] = entry.engine->indices();
  sendJson(res, 200, out);
}

void preview(Api& api, const httplib::Request& req, httplib::Response& res) {
  CatalogueStore& store = api.catalogue;
  json body = parseBody(req);
  const Definition definition = definitionField(body);
  const std::int32_t code = body.contains("code") ? codeField(body, "code") : definition.code;
  double bend = 0;
  if (body.contains("bend")) {
    if (!body["bend"].is_number()) throw HttpError{400, "field 'bend' must be a number of degrees"};
    bend = body["bend"].get<double>();
    if (!std::isfinite(bend) || bend < 0 || bend > 180) {
      throw HttpError{400, "field 'bend' must be from 0 to 180 degrees"};
    }
  }
  const std::string format = body.value("format", std::string("f32"));
  if (format != "f32" && format != "json")
    throw HttpError{400, "field 'format' must be \"f32\" or \"json\""};
  const std::string scene = body.contains("scene") && body["scene"].is_string()
                                ? body["scene"].get<std::string>()
                                : std::string();
  std::lock_guard lock(api.previews.mutex);
  PreviewCache::Entry& entry = api.previews.entryFor(store, code, scene, false);
  PreviewEngine::Frame frame = entry.engine->compute(definition, bend);
  if (!frame.ok()) throw HttpError{422, firstError(frame.diagnostics)->message};
  res.set_header("Server-Timing",
                 fmt::format("bind;dur={:.3f}, frame;dur={:.3f}", frame.bind_ms, frame.frame_ms));
  res.set_header("X-Vertex-Count", std::to_string(frame.positions.size() / 3));
  res.set_header("X-Bulge-Amounts", fmt::format("{}", fmt::join(frame.amounts, ",")));
  if (format == "json") {
    sendJson(res, 200,
             {{"vertex_count", frame.positions.size() / 3},
              {"positions", frame.positions},
              {"amounts", frame.amounts},
              {"bend", bend},
              {"scene", entry.scene},
              {"bind_ms", frame.bind_ms},
              {"frame_ms", frame.frame_ms}});
    return;
  }
  res.status = 200;
  // Float32, little-endian on every machine this runs on (x86-64, arm64), as the page reads it.
  res.set_content(reinterpret_cast<const char*>(frame.positions.data()),
                  frame.positions.size() * sizeof(float), "application/octet-stream");
}

}  // namespace bulgekit::server
