// The catalogue's resource of `bulge serve` (docs/serve.md): /api/bulges and
// /api/version. Every change is one edit of editing.h through the store's
// save policy (server_catalogue.h), as the CLI makes it.
#include <fmt/format.h>

#include "bulgekit/catalogue_json.h"
#include "server_api.h"

namespace bulgekit::server {

namespace {

// The definition of `code` in `catalogue`, which holds it, as the page reads it.
json definitionJson(const Catalogue& catalogue, std::int32_t code) {
  return json::parse(definitionToJson(*findDefinition(catalogue, code)));
}

// The reply to an edit that leaves definition `code`: it, the new version
// and the edit's warnings.
json editReply(const CatalogueStore::Applied& applied, std::int32_t code) {
  return {{"definition", definitionJson(applied.catalogue, code)},
          {"version", versionToken(applied.state)},
          {"warnings", warningsJson(applied.report)}};
}

}  // namespace

void listBulges(Api& api, const httplib::Request&, httplib::Response& res) {
  CatalogueStore& store = api.catalogue;
  std::lock_guard lock(store.mutex);
  const CatalogueStore::Snapshot& now = store.current();
  res.set_header("ETag", fmt::format("\"{}\"", versionToken(now.state)));
  res.set_header("X-Bulge-Version", versionToken(now.state));
  sendRawJson(res, 200, listingToJson(now.catalogue, now.diagnostics, true));
}

void version(Api& api, const httplib::Request&, httplib::Response& res) {
  CatalogueStore& store = api.catalogue;
  std::lock_guard lock(store.mutex);
  const CatalogueStore::Snapshot& now = store.current();
  sendJson(res, 200,
           {{"version", versionToken(now.state)},
            {"project", store.project.root.string()},
            {"catalogue", store.file.display_name}});
}

void getBulge(Api& api, const httplib::Request& req, httplib::Response& res) {
  CatalogueStore& store = api.catalogue;
  const std::int32_t code = parseCode(req.matches[1].str());
  Definition definition;
  std::string version;
  {
    std::lock_guard lock(store.mutex);
    const CatalogueStore::Snapshot& now = store.current();
    definition = now.catalogue.definitions[indexOf(now.catalogue, code)];
    version = versionToken(now.state);
  }
  const ReferenceScan scan = scanReferences(store.project.wire());
  res.set_header("X-Bulge-Version", version);
  sendJson(res, 200,
           {{"definition", json::parse(definitionToJson(definition))},
            {"references", store.referencesJson(referencesTo(scan, code))},
            {"version", version}});
}

void createBulge(Api& api, const httplib::Request& req, httplib::Response& res) {
  CatalogueStore& store = api.catalogue;
  json body = parseBody(req);
  const LoadedState expected = versionField(req, &body);
  if (!body.contains("definition") || !body["definition"].is_object()) {
    throw HttpError{400, "field 'definition' must be a definition object"};
  }
  json& value = body["definition"];
  const bool pick_code = !value.contains("code") || value["code"].is_null();
  if (pick_code) value["code"] = 0;  // for the parse; the edit picks the code
  const Definition definition = definitionField(body);
  if (const Status rule = checkDefinition(definition); !rule.ok())
    throw HttpError{422, std::string(rule.message()), {{"rule", std::string(rule.message())}}};
  const std::vector<std::int32_t> reserved =
      pick_code ? store.referencedCodes() : std::vector<std::int32_t>{};
  const CatalogueStore::Applied applied = store.applyEdit(expected, [&](Catalogue& catalogue) {
    return appendDefinition(catalogue, definition,
                            pick_code ? std::nullopt : std::optional<std::int64_t>(definition.code),
                            reserved);
  });
  sendJson(res, 201, editReply(applied, applied.report.code));
}

void updateBulge(Api& api, const httplib::Request& req, httplib::Response& res) {
  CatalogueStore& store = api.catalogue;
  const std::int32_t code = parseCode(req.matches[1].str());
  json body = parseBody(req);
  const LoadedState expected = versionField(req, &body);
  if (body.contains("definition") && body["definition"].is_object() &&
      (!body["definition"].contains("code") || body["definition"]["code"].is_null())) {
    body["definition"]["code"] = code;
  }
  const Definition definition = definitionField(body);
  if (definition.code != code) {
    throw HttpError{400, fmt::format("the definition's code {} is not {}: use POST "
                                     "/api/bulges/{}/recode to change a code",
                                     definition.code, code, code)};
  }
  if (const Status rule = checkDefinition(definition); !rule.ok())
    throw HttpError{422, std::string(rule.message()), {{"rule", std::string(rule.message())}}};
  const bool confirmed = flagField(body, "confirm");
  const std::vector<SceneReference> references = store.referencesTo(code);
  const CatalogueStore::Applied applied = store.applyEdit(expected, [&](Catalogue& catalogue) {
    const Definition& old = catalogue.definitions[indexOf(catalogue, code)];
    if (old.sections != definition.sections) {
      store.requireConfirm(references, confirmed,
                           fmt::format("changing the shape of \"{}\" (code {})", old.name, code));
    }
    return replaceDefinition(catalogue, code, definition);
  });
  json reply = {{"definition", json::parse(definitionToJson(definition))},
                {"version", versionToken(applied.state)}};
  if (applied.unchanged) reply["unchanged"] = true;
  reply["references"] = store.referencesJson(references);
  reply["warnings"] = warningsJson(applied.report);
  sendJson(res, 200, reply);
}

void renameBulge(Api& api, const httplib::Request& req, httplib::Response& res) {
  CatalogueStore& store = api.catalogue;
  const std::int32_t code = parseCode(req.matches[1].str());
  json body = parseBody(req);
  const LoadedState expected = versionField(req, &body);
  if (!body.contains("name") || !body["name"].is_string()) {
    throw HttpError{400, "field 'name' must be a string"};
  }
  const std::string name = body["name"].get<std::string>();
  const bool confirmed = flagField(body, "confirm");
  const std::vector<SceneReference> references = store.referencesTo(code);
  const CatalogueStore::Applied applied = store.applyEdit(expected, [&](Catalogue& catalogue) {
    const std::string old_name = catalogue.definitions[indexOf(catalogue, code)].name;
    EditReport report = renameDefinition(catalogue, code, name);
    // As `bulge rename` asks (docs/editing.md): every change to a
    // referenced definition is confirmed, its name too.
    if (report.ok()) {
      store.requireConfirm(
          references, confirmed,
          fmt::format("renaming \"{}\" (code {}) to \"{}\"", old_name, code, name));
    }
    return report;
  });
  sendJson(res, 200, editReply(applied, code));
}

void recodeBulge(Api& api, const httplib::Request& req, httplib::Response& res) {
  CatalogueStore& store = api.catalogue;
  const std::int32_t code = parseCode(req.matches[1].str());
  json body = parseBody(req);
  const LoadedState expected = versionField(req, &body);
  const std::int32_t to = codeField(body, "code");
  const bool confirmed = flagField(body, "confirm");
  const bool update_scenes = flagField(body, "update_references", true);
  const std::vector<SceneReference> references = store.referencesTo(code);
  auto apply = [&](Catalogue& catalogue) {
    indexOf(catalogue, code);
    EditReport report = recodeDefinition(catalogue, code, to);
    if (report.ok() && to != code) {
      store.requireConfirm(references, confirmed,
                           update_scenes
                               ? fmt::format("recoding {} to {}", code, to)
                               : fmt::format("recoding {} to {} without the scenes", code, to));
    }
    return report;
  };
  std::vector<SceneToWrite> written;
  const bool with_scenes = update_scenes && to != code && !references.empty();
  const CatalogueStore::Applied applied =
      with_scenes
          ? store.applyProjectEdit(
                expected, fmt::format("recode {} -> {}", code, to), apply,
                [&](const Catalogue&) { return planSceneRecode(store.project.wire(), code, to); },
                written)
          : store.applyEdit(expected, apply);
  json changed = json::array();
  for (const SceneToWrite& scene : written) {
    for (const JointCodeChange& joint : scene.joints) {
      changed.push_back(
          {{"scene", store.relative(scene.path)}, {"joint", joint.joint}, {"code", to}});
    }
  }
  if (with_scenes) api.previews.clear();
  sendJson(res, 200,
           {{"definition", definitionJson(applied.catalogue, to)},
            {"version", versionToken(applied.state)},
            {"scenes_updated", changed},
            {"scene_errors", json::array()}});
}

void deleteBulge(Api& api, const httplib::Request& req, httplib::Response& res) {
  CatalogueStore& store = api.catalogue;
  const std::int32_t code = parseCode(req.matches[1].str());
  std::optional<json> body;
  if (!req.body.empty()) body = parseBody(req);
  const LoadedState expected = versionField(req, body ? &*body : nullptr);
  const bool confirmed = (body && flagField(*body, "confirm")) || flagParam(req, "confirm");
  const std::vector<SceneReference> references = store.referencesTo(code);
  const CatalogueStore::Applied applied = store.applyEdit(expected, [&](Catalogue& catalogue) {
    const Definition& old = catalogue.definitions[indexOf(catalogue, code)];
    store.requireConfirm(references, confirmed,
                         fmt::format("deleting \"{}\" (code {})", old.name, code));
    return removeDefinition(catalogue, code);
  });
  sendJson(res, 200,
           {{"deleted", code},
            {"version", versionToken(applied.state)},
            {"dangling_references", store.referencesJson(references)}});
}

}  // namespace bulgekit::server
