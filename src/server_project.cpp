// The project's side of `bulge serve` (docs/serve.md): the scenes of wire/
// and what they reference (/api/refs, /api/scenes), and the errlog.
#include <algorithm>
#include <charconv>

#include "server_api.h"
#include "status.h"

namespace bulgekit::server {

namespace fs = std::filesystem;

void references(Api& api, const httplib::Request& req, httplib::Response& res) {
  CatalogueStore& store = api.catalogue;
  const ReferenceScan scan = scanReferences(store.project.wire());
  Catalogue catalogue;
  {
    std::lock_guard lock(store.mutex);
    catalogue = store.current().catalogue;
  }
  json diagnostics = json::array();
  for (const Diagnostic& d : scan.diagnostics) diagnostics.push_back(d.message);
  json out;
  if (req.has_param("code")) {
    out["references"] =
        store.referencesJson(referencesTo(scan, parseCode(req.get_param_value("code"))));
  } else {
    out["references"] = store.referencesJson(scan.references);
  }
  out["dangling"] = danglingCodes(scan, catalogue);
  out["diagnostics"] = std::move(diagnostics);
  sendJson(res, 200, out);
}

void scenes(Api& api, const httplib::Request&, httplib::Response& res) {
  CatalogueStore& store = api.catalogue;
  const ReferenceScan scan = scanReferences(store.project.wire());
  Catalogue catalogue;
  {
    std::lock_guard lock(store.mutex);
    catalogue = store.current().catalogue;
  }
  std::vector<std::string> names;
  std::error_code ec;
  for (fs::directory_iterator it(store.project.wire(), ec), end; !ec && it != end;
       it.increment(ec)) {
    const std::string ext = it->path().extension().string();
    if (ext == ".gltf" || ext == ".glb") names.push_back(store.relative(it->path()));
  }
  std::sort(names.begin(), names.end());
  json list = json::array();
  for (const std::string& name : names) {
    json joints = json::array();
    for (const SceneReference& r : scan.references) {
      if (store.relative(r.scene) != name) continue;
      joints.push_back({{"joint", r.joint},
                        {"code", r.code},
                        {"defined", findDefinition(catalogue, r.code) != nullptr}});
    }
    json errors = json::array();
    for (const Diagnostic& d : scan.diagnostics) {
      if (d.message.find(fs::path(name).filename().string()) != std::string::npos) {
        errors.push_back(d.message);
      }
    }
    list.push_back({{"path", name}, {"joints", std::move(joints)}, {"errors", std::move(errors)}});
  }
  sendJson(res, 200, {{"scenes", std::move(list)}});
}

void errlog(Api& api, const httplib::Request& req, httplib::Response& res) {
  CatalogueStore& store = api.catalogue;
  std::optional<std::size_t> tail;
  if (req.has_param("tail")) {
    const std::string text = req.get_param_value("tail");
    std::size_t value = 0;
    const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (ec != std::errc() || end != text.data() + text.size()) {
      throw HttpError{400, "'tail' must be a non-negative integer"};
    }
    tail = value;
  }
  ErrlogLines lines = readErrlog(store.project.errlog(), tail);
  if (!lines.ok()) throw HttpError{500, firstErrorMessage(lines.diagnostics)};
  sendJson(res, 200, {{"lines", lines.lines}});
}

}  // namespace bulgekit::server
