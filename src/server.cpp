// `bulge serve`: the HTTP server of the browser Lister and Section editor
// (bulgekit/server.h, docs/serve.md).
//
// Everything the page does is a call into the library: the catalogue is read
// through project.h, every change is an edit of editing.h inside one
// editCatalogue() transaction (atomic, .bak, stale detection), as the CLI
// makes it, the profile curve comes from profile.h and the preview from the
// deformer. This file only translates HTTP to those calls
// and guards the door: token, Host, Origin, body size.
#include "bulgekit/server.h"

#include <pthread.h>
#include <signal.h>
#include <sys/stat.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <functional>
#include <map>
#include <mutex>
#include <random>
#include <set>
#include <thread>

#include <fmt/format.h>
#include <httplib.h>

#include <nlohmann/json.hpp>

#include "bulgekit/catalogue_json.h"
#include "bulgekit/editing.h"
#include "bulgekit/embedded.h"
#include "bulgekit/format.h"
#include "bulgekit/journal.h"
#include "bulgekit/profile.h"
#include "bulgekit/project.h"
#include "bulgekit/references.h"
#include "bulgekit/scene.h"
#include "server_gate.h"

namespace bulgekit {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;

namespace {

constexpr int kMaxJsonDepth = 64;
constexpr int kMaxProfileSamples = 1024;
constexpr std::size_t kMaxPreviewEngines = 4;

// ---------------------------------------------------------------------------
// Replies

void sendJson(httplib::Response& res, int status, const json& body) {
  res.status = status;
  res.set_content(body.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

void sendRawJson(httplib::Response& res, int status, const std::string& body) {
  res.status = status;
  res.set_content(body, "application/json");
}

void sendError(httplib::Response& res, int status, const std::string& message,
               json extra = json::object()) {
  json body = {{"error", message}};
  for (auto& [key, value] : extra.items()) body[key] = value;
  sendJson(res, status, body);
}

// An error the handler decided on: thrown inside a handler only, caught by
// the wrapper, and never let out of this file.
struct HttpError {
  int status;
  std::string message;
  json extra = json::object();
};

// ---------------------------------------------------------------------------
// Request parsing

// nlohmann's parser is iterative, but a value nested a million deep would
// still be destroyed recursively: refuse deep nesting before parsing.
bool nestingWithin(std::string_view text, int limit) {
  int depth = 0;
  bool in_string = false;
  bool escaped = false;
  for (char c : text) {
    if (in_string) {
      if (escaped) {
        escaped = false;
      } else if (c == '\\') {
        escaped = true;
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > limit) return false;
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return true;
}

// The media type of a Content-Type value is exactly application/json (in any
// case, RFC 9110 §8.3.1), optionally followed by parameters after a ';'.
bool isJsonMediaType(std::string_view type) {
  type = type.substr(0, type.find(';'));
  while (!type.empty() && (type.back() == ' ' || type.back() == '\t')) type.remove_suffix(1);
  while (!type.empty() && (type.front() == ' ' || type.front() == '\t')) type.remove_prefix(1);
  constexpr std::string_view kJson = "application/json";
  return type.size() == kJson.size() &&
         std::equal(type.begin(), type.end(), kJson.begin(), [](char a, char b) {
           return std::tolower(static_cast<unsigned char>(a)) == b;
         });
}

json parseBody(const httplib::Request& req) {
  if (req.body.empty()) throw HttpError{400, "the request needs a JSON body"};
  // Requiring JSON keeps plain HTML forms (which cannot send it) out, on top of the token.
  if (!isJsonMediaType(req.get_header_value("Content-Type"))) {
    throw HttpError{415, "the body must be sent as Content-Type: application/json"};
  }
  if (!nestingWithin(req.body, kMaxJsonDepth)) {
    throw HttpError{400,
                    fmt::format("the JSON body is nested deeper than {} levels", kMaxJsonDepth)};
  }
  json value = json::parse(req.body, nullptr, false);
  if (value.is_discarded()) throw HttpError{400, "the body is not valid JSON"};
  if (!value.is_object()) throw HttpError{400, "the body must be a JSON object"};
  return value;
}

Definition definitionField(const json& body, const std::string& field = "definition") {
  if (!body.contains(field) || !body[field].is_object()) {
    throw HttpError{400, fmt::format("field '{}' must be a definition object", field)};
  }
  DefinitionParse parsed = definitionFromJson(body[field].dump());
  if (!parsed.definition) throw HttpError{400, fmt::format("{}: {}", field, parsed.error)};
  return std::move(*parsed.definition);
}

std::int32_t parseCode(std::string_view text) {
  std::int64_t value = -1;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size() || checkCode(value)) {
    throw HttpError{400, fmt::format("'{}' is not a bulge code (an integer from 0 to {})",
                                     std::string(text.substr(0, 32)), kMaxCode)};
  }
  return static_cast<std::int32_t>(value);
}

std::int32_t codeField(const json& body, const char* field) {
  if (!body.contains(field) || !body[field].is_number_integer()) {
    throw HttpError{400, fmt::format("field '{}' must be an integer", field)};
  }
  const std::int64_t value = body[field].get<std::int64_t>();
  if (auto rule = checkCode(value)) throw HttpError{422, *rule};
  return static_cast<std::int32_t>(value);
}

bool flagField(const json& body, const char* field, bool fallback = false) {
  if (!body.contains(field) || body[field].is_null()) return fallback;
  if (!body[field].is_boolean())
    throw HttpError{400, fmt::format("field '{}' must be a boolean", field)};
  return body[field].get<bool>();
}

bool flagParam(const httplib::Request& req, const char* name) {
  if (!req.has_param(name)) return false;
  const std::string value = req.get_param_value(name);
  return value == "1" || value == "true" || value == "yes";
}

// ---------------------------------------------------------------------------
// Versions: what the page loaded, so that a save from an older view is refused.

std::string versionToken(const LoadedState& state) {
  if (!state.exists) return "none";
  return fmt::format("{:016x}-{}", state.hash, state.size);
}

bool sameContent(const LoadedState& a, const LoadedState& b) {
  return a.exists == b.exists && (!a.exists || (a.size == b.size && a.hash == b.hash));
}

std::optional<LoadedState> parseVersion(std::string_view token) {
  LoadedState state;
  if (token == "none") return state;
  const std::size_t dash = token.find('-');
  if (dash != 16) return std::nullopt;
  std::uint64_t hash = 0;
  std::uint64_t size = 0;
  auto [e1, c1] = std::from_chars(token.data(), token.data() + 16, hash, 16);
  auto [e2, c2] = std::from_chars(token.data() + 17, token.data() + token.size(), size);
  if (c1 != std::errc() || e1 != token.data() + 16 || c2 != std::errc() ||
      e2 != token.data() + token.size()) {
    return std::nullopt;
  }
  state.exists = true;
  state.hash = hash;
  state.size = size;
  return state;
}

LoadedState versionField(const httplib::Request& req, const json* body) {
  std::string token;
  if (body && body->contains("version") && (*body)["version"].is_string()) {
    token = (*body)["version"].get<std::string>();
  } else if (req.has_param("version")) {
    token = req.get_param_value("version");
  } else if (req.has_header("If-Match")) {
    token = req.get_header_value("If-Match");
    if (token.size() >= 2 && token.front() == '"' && token.back() == '"') {
      token = token.substr(1, token.size() - 2);
    }
  } else {
    throw HttpError{400,
                    "field 'version' is required: the catalogue version the edit was made on "
                    "(from GET /api/bulges)"};
  }
  std::optional<LoadedState> state = parseVersion(token);
  if (!state) throw HttpError{400, "field 'version' is not a catalogue version"};
  return *state;
}

// ---------------------------------------------------------------------------
// Static files

std::string_view mimeType(std::string_view path) {
  const auto ends = [&](std::string_view suffix) {
    return path.size() >= suffix.size() && path.substr(path.size() - suffix.size()) == suffix;
  };
  if (ends(".html")) return "text/html; charset=utf-8";
  if (ends(".js") || ends(".mjs")) return "text/javascript; charset=utf-8";
  if (ends(".css")) return "text/css; charset=utf-8";
  if (ends(".svg")) return "image/svg+xml";
  if (ends(".png")) return "image/png";
  if (ends(".json")) return "application/json";
  if (ends(".ico")) return "image/x-icon";
  return "application/octet-stream";
}

// Only names of embedded files are ever looked up, so nothing on disk can be
// reached; still, a path that tries to climb is refused outright, so that it
// is visible in the reply and in tests.
bool safeWebPath(std::string_view path) {
  if (path.empty() || path.size() > 256) return false;
  if (path.front() == '/' || path.find('\\') != std::string_view::npos) return false;
  if (path.find('\0') != std::string_view::npos) return false;
  std::size_t start = 0;
  while (start <= path.size()) {
    std::size_t end = path.find('/', start);
    if (end == std::string_view::npos) end = path.size();
    const std::string_view part = path.substr(start, end - start);
    if (part.empty() || part == "." || part == "..") return false;
    start = end + 1;
  }
  return true;
}

// ---------------------------------------------------------------------------
// Security

bool constantTimeEqual(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  unsigned char diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

bool isIpLiteral(std::string_view host) {
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') {
    return host.find_first_not_of("0123456789abcdefABCDEF:.", 1) == host.size() - 1;
  }
  int dots = 0;
  for (char c : host) {
    if (c == '.') {
      ++dots;
    } else if (c < '0' || c > '9') {
      return false;
    }
  }
  return dots == 3;
}

}  // namespace

// ---------------------------------------------------------------------------

struct BulgeServer::State {
  ServerOptions options;
  Project project;
  CatalogueFile file;
  std::string token;
  // Its connections go through the gate (server_gate.h), with the body limit of this API.
  gate::GatedServer http{[] {
    gate::GateLimits limits;
    limits.max_body_bytes = kMaxRequestBody;
    return limits;
  }()};
  std::thread thread;
  std::atomic<int> port{0};
  std::atomic<bool> started{false};
  std::mutex join_mutex;
  std::mutex stop_mutex;
  std::condition_variable stopped_cv;
  bool stopped = false;

  // The catalogue as last read, reused while the file on disk is unchanged,
  // so that listing does not append the same diagnostics to the errlog again.
  std::mutex catalogue_mutex;
  struct Snapshot {
    LoadedState state;
    Catalogue catalogue;
    std::vector<Diagnostic> diagnostics;
  };
  std::optional<Snapshot> snapshot;

  std::mutex preview_mutex;
  struct PreviewEntry {
    std::string scene;  // the scene previewed, or kDemoArmName
    std::unique_ptr<PreviewEngine> engine;
    json setup;  // what GET /api/preview/setup answers
    std::uint64_t last_used = 0;
  };
  std::map<std::int32_t, PreviewEntry> previews;
  std::uint64_t preview_clock = 0;

  // Under catalogue_mutex.
  const Snapshot& current() {
    struct ::stat st {};
    const bool exists = ::stat(file.path.c_str(), &st) == 0;
    if (snapshot && snapshot->state.exists == exists &&
        (!exists ||
         (snapshot->state.size == static_cast<std::uint64_t>(st.st_size) &&
          snapshot->state.mtime_ns ==
              static_cast<std::int64_t>(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec))) {
      return *snapshot;
    }
    LoadResult load = loadCatalogue(file);
    if (!load.ok()) throw HttpError{500, load.error->message};
    snapshot =
        Snapshot{load.state, std::move(load.read.catalogue), std::move(load.read.diagnostics)};
    return *snapshot;
  }

  std::string relative(const fs::path& path) const {
    std::error_code ec;
    fs::path rel = fs::relative(path, project.root, ec);
    return ec || rel.empty() ? path.generic_string() : rel.generic_string();
  }

  json referencesJson(const std::vector<SceneReference>& references) const {
    json out = json::array();
    for (const SceneReference& r : references) {
      out.push_back({{"scene", relative(r.scene)}, {"joint", r.joint}, {"code", r.code}});
    }
    return out;
  }

  static std::string describeReferences(const std::vector<SceneReference>& references) {
    std::vector<std::string> scenes;
    for (const SceneReference& r : references) {
      const std::string name = r.scene.filename().string();
      if (std::find(scenes.begin(), scenes.end(), name) == scenes.end()) scenes.push_back(name);
    }
    return fmt::format("{} joint{} in {} scene{} ({})", references.size(),
                       references.size() == 1 ? "" : "s", scenes.size(),
                       scenes.size() == 1 ? "" : "s", fmt::join(scenes, ", "));
  }

  HttpError staleError(const LoadedState& now) const {
    return HttpError{409,
                     fmt::format("{} changed since this page loaded it (another tab, or an edit "
                                 "on disk); reload and apply your edit again",
                                 file.display_name),
                     {{"stale", true}, {"version", versionToken(now)}}};
  }

  // What an edit did, for the reply.
  struct Applied {
    EditReport report;
    LoadedState state;  // of the file afterwards
    Catalogue catalogue;
    bool unchanged = false;
  };

  // The catalogue edit both transactions below run: the page names the
  // version it edited (`expected`), and a file that changed since is refused
  // with 409 before `apply` runs; `apply` may throw HttpError to refuse (404,
  // 428), which is kept in `refusal` and thrown once the lock is released.
  std::function<EditOutcome(Catalogue&)> checkedEdit(
      const LoadedState& expected, const std::function<EditReport(Catalogue&)>& apply,
      Applied& applied, std::optional<HttpError>& refusal) const {
    return [this, &expected, &apply, &applied, &refusal](Catalogue& catalogue) {
      const LoadedState now = catalogue.source ? contentState(*catalogue.source) : LoadedState{};
      if (!sameContent(now, expected)) {
        refusal = staleError(now);
        return EditOutcome::refuse(refusal->message);
      }
      try {
        applied.report = apply(catalogue);
      } catch (HttpError& error) {
        refusal = std::move(error);
        return EditOutcome::refuse(refusal->message);
      }
      if (!applied.report.ok()) return EditOutcome::refuse(*applied.report.error);
      return EditOutcome::save();
    };
  }

  // The reply's side of a finished transaction: a refused edit answers 422
  // with its rule, a failure 500; else the new state becomes the snapshot.
  void finishEdit(EditStatus status, const std::string& message, const Catalogue& catalogue,
                  const LoadedState& state, Applied& applied) {
    switch (status) {
      case EditStatus::kSaved:
      case EditStatus::kUnchanged:
        break;
      case EditStatus::kRefused:
      case EditStatus::kInvalid:
        throw HttpError{422, message, {{"rule", message}}};
      case EditStatus::kFailed:
        throw HttpError{500, message};
    }
    applied.unchanged = status == EditStatus::kUnchanged;
    applied.state = state;
    applied.catalogue = catalogue;
    // What a fresh read of the saved bytes gives, without logging it again.
    ReadResult reread = readCatalogue(status == EditStatus::kSaved || !catalogue.source
                                          ? writeEditedCatalogue(catalogue)
                                          : *catalogue.source);
    snapshot = Snapshot{state, std::move(reread.catalogue), std::move(reread.diagnostics)};
  }

  // One edit, as the CLI makes it (docs/editing.md): `apply` is an edit of
  // bulgekit/editing.h, run inside editCatalogue() (lock, atomic save, .bak),
  // after the version check of checkedEdit().
  Applied applyEdit(const LoadedState& expected,
                    const std::function<EditReport(Catalogue&)>& apply) {
    std::lock_guard lock(catalogue_mutex);
    Applied applied;
    std::optional<HttpError> refusal;
    const EditResult result = editCatalogue(file, checkedEdit(expected, apply, applied, refusal));
    if (refusal) throw std::move(*refusal);
    finishEdit(result.status, result.message, result.catalogue, result.state, applied);
    return applied;
  }

  // The same for an edit that rewrites scenes too (a recode): the catalogue
  // and the scenes `plan` names change in one journalled transaction, as
  // `bulge recode` makes it (docs/projects.md, "Edits that change several
  // files"). `written` gets the scenes whose save succeeded.
  Applied applyProjectEdit(const LoadedState& expected, std::string description,
                           const std::function<EditReport(Catalogue&)>& apply,
                           std::function<ScenePlan(const Catalogue&)> plan,
                           std::vector<SceneToWrite>& written) {
    std::lock_guard lock(catalogue_mutex);
    Applied applied;
    std::optional<HttpError> refusal;
    ProjectEdit edit;
    edit.description = std::move(description);
    edit.edit = checkedEdit(expected, apply, applied, refusal);
    edit.plan_scenes = std::move(plan);
    ProjectEditResult result = editProject(file, project, edit);
    if (refusal) throw std::move(*refusal);
    const LoadedState state = result.catalogue_written
                                  ? contentState(writeEditedCatalogue(result.catalogue))
                                  : result.load.state;
    finishEdit(result.status, result.message, result.catalogue, state, applied);
    written = std::move(result.written);
    return applied;
  }

  static std::size_t indexOf(const Catalogue& catalogue, std::int32_t code) {
    for (std::size_t i = 0; i < catalogue.definitions.size(); ++i) {
      if (catalogue.definitions[i].code == code) return i;
    }
    throw HttpError{404, fmt::format("no bulge with code {} in the catalogue", code)};
  }

  void requireConfirm(const std::vector<SceneReference>& references, bool confirmed,
                      const std::string& what) const {
    if (references.empty() || confirmed) return;
    throw HttpError{428,
                    fmt::format("{} changes {}: send \"confirm\": true to go ahead", what,
                                describeReferences(references)),
                    {{"confirm_required", true}, {"references", referencesJson(references)}}};
  }

  // -------------------------------------------------------------------------
  // Handlers

  void listBulges(const httplib::Request&, httplib::Response& res) {
    std::lock_guard lock(catalogue_mutex);
    const Snapshot& now = current();
    res.set_header("ETag", "\"" + versionToken(now.state) + "\"");
    res.set_header("X-Bulge-Version", versionToken(now.state));
    sendRawJson(res, 200, listingToJson(now.catalogue, now.diagnostics, true));
  }

  void version(const httplib::Request&, httplib::Response& res) {
    std::lock_guard lock(catalogue_mutex);
    const Snapshot& now = current();
    sendJson(res, 200,
             {{"version", versionToken(now.state)},
              {"project", project.root.string()},
              {"catalogue", file.display_name}});
  }

  void getBulge(const httplib::Request& req, httplib::Response& res) {
    const std::int32_t code = parseCode(req.matches[1].str());
    Definition definition;
    std::string version;
    {
      std::lock_guard lock(catalogue_mutex);
      const Snapshot& now = current();
      definition = now.catalogue.definitions[indexOf(now.catalogue, code)];
      version = versionToken(now.state);
    }
    const ReferenceScan scan = scanReferences(project.wire());
    res.set_header("X-Bulge-Version", version);
    sendJson(res, 200,
             {{"definition", json::parse(definitionToJson(definition))},
              {"references", referencesJson(referencesTo(scan, code))},
              {"version", version}});
  }

  static json warningsJson(const EditReport& report) {
    json out = json::array();
    for (const std::string& warning : report.warnings) out.push_back(warning);
    return out;
  }

  // Codes that scenes still reference are not handed out (as `bulge add` does).
  std::vector<std::int32_t> referencedCodes() const {
    std::vector<std::int32_t> codes;
    for (const SceneReference& r : scanReferences(project.wire()).references) {
      codes.push_back(r.code);
    }
    return codes;
  }

  void createBulge(const httplib::Request& req, httplib::Response& res) {
    json body = parseBody(req);
    const LoadedState expected = versionField(req, &body);
    if (!body.contains("definition") || !body["definition"].is_object()) {
      throw HttpError{400, "field 'definition' must be a definition object"};
    }
    json& value = body["definition"];
    const bool pick_code = !value.contains("code") || value["code"].is_null();
    if (pick_code) value["code"] = 0;  // for the parse; the edit picks the code
    const Definition definition = definitionField(body);
    if (auto rule = checkDefinition(definition)) throw HttpError{422, *rule, {{"rule", *rule}}};
    const std::vector<std::int32_t> reserved =
        pick_code ? referencedCodes() : std::vector<std::int32_t>{};
    const Applied applied = applyEdit(expected, [&](Catalogue& catalogue) {
      return appendDefinition(
          catalogue, definition,
          pick_code ? std::nullopt : std::optional<std::int64_t>(definition.code), reserved);
    });
    sendJson(
        res, 201,
        {{"definition",
          json::parse(definitionToJson(*findDefinition(applied.catalogue, applied.report.code)))},
         {"version", versionToken(applied.state)},
         {"warnings", warningsJson(applied.report)}});
  }

  void updateBulge(const httplib::Request& req, httplib::Response& res) {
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
    if (auto rule = checkDefinition(definition)) throw HttpError{422, *rule, {{"rule", *rule}}};
    const bool confirmed = flagField(body, "confirm");
    const std::vector<SceneReference> references =
        referencesTo(scanReferences(project.wire()), code);
    const Applied applied = applyEdit(expected, [&](Catalogue& catalogue) {
      const Definition& old = catalogue.definitions[indexOf(catalogue, code)];
      if (old.sections != definition.sections) {
        requireConfirm(references, confirmed,
                       fmt::format("changing the shape of \"{}\" (code {})", old.name, code));
      }
      return replaceDefinition(catalogue, code, definition);
    });
    json reply = {{"definition", json::parse(definitionToJson(definition))},
                  {"version", versionToken(applied.state)}};
    if (applied.unchanged) reply["unchanged"] = true;
    reply["references"] = referencesJson(references);
    reply["warnings"] = warningsJson(applied.report);
    sendJson(res, 200, reply);
  }

  void renameBulge(const httplib::Request& req, httplib::Response& res) {
    const std::int32_t code = parseCode(req.matches[1].str());
    json body = parseBody(req);
    const LoadedState expected = versionField(req, &body);
    if (!body.contains("name") || !body["name"].is_string()) {
      throw HttpError{400, "field 'name' must be a string"};
    }
    const std::string name = body["name"].get<std::string>();
    const bool confirmed = flagField(body, "confirm");
    const std::vector<SceneReference> references =
        referencesTo(scanReferences(project.wire()), code);
    const Applied applied = applyEdit(expected, [&](Catalogue& catalogue) {
      const std::string old_name = catalogue.definitions[indexOf(catalogue, code)].name;
      EditReport report = renameDefinition(catalogue, code, name);
      // As `bulge rename` asks (docs/editing.md): every change to a
      // referenced definition is confirmed, its name too.
      if (report.ok()) {
        requireConfirm(references, confirmed,
                       fmt::format("renaming \"{}\" (code {}) to \"{}\"", old_name, code, name));
      }
      return report;
    });
    sendJson(
        res, 200,
        {{"definition", json::parse(definitionToJson(*findDefinition(applied.catalogue, code)))},
         {"version", versionToken(applied.state)},
         {"warnings", warningsJson(applied.report)}});
  }

  void recodeBulge(const httplib::Request& req, httplib::Response& res) {
    const std::int32_t code = parseCode(req.matches[1].str());
    json body = parseBody(req);
    const LoadedState expected = versionField(req, &body);
    const std::int32_t to = codeField(body, "code");
    const bool confirmed = flagField(body, "confirm");
    const bool update_scenes = flagField(body, "update_references", true);
    const std::vector<SceneReference> references =
        referencesTo(scanReferences(project.wire()), code);
    auto apply = [&](Catalogue& catalogue) {
      indexOf(catalogue, code);
      EditReport report = recodeDefinition(catalogue, code, to);
      if (report.ok() && to != code) {
        requireConfirm(references, confirmed,
                       update_scenes
                           ? fmt::format("recoding {} to {}", code, to)
                           : fmt::format("recoding {} to {} without the scenes", code, to));
      }
      return report;
    };
    std::vector<SceneToWrite> written;
    const bool with_scenes = update_scenes && to != code && !references.empty();
    const Applied applied =
        with_scenes
            ? applyProjectEdit(
                  expected, fmt::format("recode {} -> {}", code, to), apply,
                  [&](const Catalogue&) { return planSceneRecode(project.wire(), code, to); },
                  written)
            : applyEdit(expected, apply);
    json changed = json::array();
    for (const SceneToWrite& scene : written) {
      for (const JointCodeChange& joint : scene.joints) {
        changed.push_back({{"scene", relative(scene.path)}, {"joint", joint.joint}, {"code", to}});
      }
    }
    if (with_scenes) {
      std::lock_guard lock(preview_mutex);
      previews.clear();
    }
    sendJson(res, 200,
             {{"definition", json::parse(definitionToJson(*findDefinition(applied.catalogue, to)))},
              {"version", versionToken(applied.state)},
              {"scenes_updated", changed},
              {"scene_errors", json::array()}});
  }

  void deleteBulge(const httplib::Request& req, httplib::Response& res) {
    const std::int32_t code = parseCode(req.matches[1].str());
    std::optional<json> body;
    if (!req.body.empty()) body = parseBody(req);
    const LoadedState expected = versionField(req, body ? &*body : nullptr);
    const bool confirmed = (body && flagField(*body, "confirm")) || flagParam(req, "confirm");
    const std::vector<SceneReference> references =
        referencesTo(scanReferences(project.wire()), code);
    const Applied applied = applyEdit(expected, [&](Catalogue& catalogue) {
      const Definition& old = catalogue.definitions[indexOf(catalogue, code)];
      requireConfirm(references, confirmed,
                     fmt::format("deleting \"{}\" (code {})", old.name, code));
      return removeDefinition(catalogue, code);
    });
    sendJson(res, 200,
             {{"deleted", code},
              {"version", versionToken(applied.state)},
              {"dangling_references", referencesJson(references)}});
  }

  void references(const httplib::Request& req, httplib::Response& res) {
    const ReferenceScan scan = scanReferences(project.wire());
    Catalogue catalogue;
    {
      std::lock_guard lock(catalogue_mutex);
      catalogue = current().catalogue;
    }
    json diagnostics = json::array();
    for (const Diagnostic& d : scan.diagnostics) diagnostics.push_back(d.message);
    json out;
    if (req.has_param("code")) {
      out["references"] =
          referencesJson(referencesTo(scan, parseCode(req.get_param_value("code"))));
    } else {
      out["references"] = referencesJson(scan.references);
    }
    out["dangling"] = danglingCodes(scan, catalogue);
    out["diagnostics"] = std::move(diagnostics);
    sendJson(res, 200, out);
  }

  void scenes(const httplib::Request&, httplib::Response& res) {
    const ReferenceScan scan = scanReferences(project.wire());
    Catalogue catalogue;
    {
      std::lock_guard lock(catalogue_mutex);
      catalogue = current().catalogue;
    }
    std::vector<std::string> names;
    std::error_code ec;
    for (fs::directory_iterator it(project.wire(), ec), end; !ec && it != end; it.increment(ec)) {
      const std::string ext = it->path().extension().string();
      if (ext == ".gltf" || ext == ".glb") names.push_back(relative(it->path()));
    }
    std::sort(names.begin(), names.end());
    json list = json::array();
    for (const std::string& name : names) {
      json joints = json::array();
      for (const SceneReference& r : scan.references) {
        if (relative(r.scene) != name) continue;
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
      list.push_back(
          {{"path", name}, {"joints", std::move(joints)}, {"errors", std::move(errors)}});
    }
    sendJson(res, 200, {{"scenes", std::move(list)}});
  }

  void errlog(const httplib::Request& req, httplib::Response& res) {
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
    ErrlogLines lines = readErrlog(project.errlog(), tail);
    if (!lines.ok()) throw HttpError{500, lines.error->message};
    sendJson(res, 200, {{"lines", lines.lines}});
  }

  void check(const httplib::Request& req, httplib::Response& res) {
    json body = parseBody(req);
    const Definition definition = definitionField(body);
    json sections = json::array();
    for (const Section& section : definition.sections) {
      const std::optional<std::string> rule = checkSection(section);
      sections.push_back({{"angle", section.angle}, {"error", rule ? json(*rule) : json(nullptr)}});
    }
    std::optional<std::string> rule = checkDefinition(definition);
    if (!rule) {
      // In the catalogue: its code must be free, except for the definition it replaces.
      std::optional<std::int32_t> original;
      if (body.contains("original_code") && body["original_code"].is_number_integer()) {
        original = static_cast<std::int32_t>(body["original_code"].get<std::int64_t>());
      }
      std::lock_guard lock(catalogue_mutex);
      const Definition* other = findDefinition(current().catalogue, definition.code);
      if (other && (!original || *original != definition.code)) {
        rule = fmt::format("code {} is already used by \"{}\"", definition.code, other->name);
      }
    }
    sendJson(
        res, 200,
        {{"ok", !rule}, {"error", rule ? json(*rule) : json(nullptr)}, {"sections", sections}});
  }

  void profile(const httplib::Request& req, httplib::Response& res) {
    json body = parseBody(req);
    if (!body.contains("section") || !body["section"].is_object()) {
      throw HttpError{400, "field 'section' must be a section object {angle, keypoints}"};
    }
    // The shape of a section is the shape of one in a definition: let the
    // library's JSON reader check it.
    const json wrapped = {
        {"name", "profile"}, {"code", 0}, {"sections", json::array({body["section"]})}};
    DefinitionParse parsed = definitionFromJson(wrapped.dump());
    if (!parsed.definition) throw HttpError{400, parsed.error};
    const Section& section = parsed.definition->sections.front();
    int samples = 64;
    if (body.contains("samples")) {
      if (!body["samples"].is_number_integer())
        throw HttpError{400, "'samples' must be an integer"};
      const std::int64_t n = body["samples"].get<std::int64_t>();
      if (n < 2 || n > kMaxProfileSamples) {
        throw HttpError{400, fmt::format("'samples' must be from 2 to {}", kMaxProfileSamples)};
      }
      samples = static_cast<int>(n);
    }
    const SectionProfile compiled = compileSection(section);
    std::vector<double> ps;
    if (!section.keypoints.empty()) {
      double lo = section.keypoints.front().p, hi = lo;
      for (const Keypoint& k : section.keypoints) {
        lo = std::min(lo, k.p);
        hi = std::max(hi, k.p);
        ps.push_back(k.p);
      }
      for (int i = 0; i < samples; ++i) ps.push_back(lo + (hi - lo) * i / (samples - 1));
      std::sort(ps.begin(), ps.end());
      ps.erase(std::unique(ps.begin(), ps.end()), ps.end());
    }
    json points = json::array();
    for (double p : ps) {
      const ShapeSample s = sampleSection(compiled, p);
      // The curve in the editor's plane: where the cluster at p is moved to.
      points.push_back(json::array({p, p + s.along, s.out}));
    }
    const std::optional<std::string> rule = checkSection(section);
    sendJson(res, 200,
             {{"points", std::move(points)}, {"error", rule ? json(*rule) : json(nullptr)}});
  }

  // Builds (or reuses) the preview of `code`: the first scene of wire/ whose
  // joints reference it (or `scene`, when given), else the demo arm.
  PreviewEntry& previewFor(std::int32_t code, const std::string& wanted_scene, bool rebuild) {
    auto found = previews.find(code);
    if (found != previews.end() && !rebuild &&
        (wanted_scene.empty() || wanted_scene == found->second.scene)) {
      found->second.last_used = ++preview_clock;
      return found->second;
    }
    const ReferenceScan scan = scanReferences(project.wire());
    const std::vector<SceneReference> references = referencesTo(scan, code);
    std::vector<std::string> candidates;
    for (const SceneReference& r : references) {
      const std::string name = relative(r.scene);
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
      SceneLoadResult loaded = loadScene(project.root / name);
      if (!loaded.document || hasErrors(loaded.diagnostics)) {
        notes.push_back(fmt::format("{} could not be read for the preview", name));
        continue;
      }
      const std::vector<SceneSkin>& skins = sceneSkins(*loaded.document);
      for (const SkinnedPrimitive& primitive : skinnedPrimitives(*loaded.document)) {
        if (primitive.skin < 0 || static_cast<std::size_t>(primitive.skin) >= skins.size())
          continue;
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
    if (previews.size() >= kMaxPreviewEngines && !previews.count(code)) {
      auto oldest = std::min_element(
          previews.begin(), previews.end(),
          [](const auto& a, const auto& b) { return a.second.last_used < b.second.last_used; });
      previews.erase(oldest);
    }
    PreviewEntry& entry = previews[code];
    entry.scene = chosen;
    entry.engine = std::make_unique<PreviewEngine>(std::move(meshes), options.preview_threads);
    entry.last_used = ++preview_clock;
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

  void previewSetup(const httplib::Request& req, httplib::Response& res) {
    if (!req.has_param("code")) throw HttpError{400, "parameter 'code' is required"};
    const std::int32_t code = parseCode(req.get_param_value("code"));
    const std::string scene = req.has_param("scene") ? req.get_param_value("scene") : "";
    std::lock_guard lock(preview_mutex);
    PreviewEntry& entry = previewFor(code, scene, true);
    json out = entry.setup;
    out["indices"] = entry.engine->indices();
    sendJson(res, 200, out);
  }

  void preview(const httplib::Request& req, httplib::Response& res) {
    json body = parseBody(req);
    const Definition definition = definitionField(body);
    const std::int32_t code = body.contains("code") ? codeField(body, "code") : definition.code;
    double bend = 0;
    if (body.contains("bend")) {
      if (!body["bend"].is_number())
        throw HttpError{400, "field 'bend' must be a number of degrees"};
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
    std::lock_guard lock(preview_mutex);
    PreviewEntry& entry = previewFor(code, scene, false);
    PreviewEngine::Frame frame = entry.engine->compute(definition, bend);
    if (!frame.error.empty()) throw HttpError{422, frame.error};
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

  void staticFile(const std::string& path, httplib::Response& res) {
    if (!safeWebPath(path)) throw HttpError{400, "invalid path"};
    const EmbeddedFile* file = findEmbedded(webFiles(), path);
    if (!file) file = findEmbedded(webVendorFiles(), path);
    if (!file) throw HttpError{404, fmt::format("no file '{}'", path)};
    res.status = 200;
    res.set_content(file->data.data(), file->data.size(), std::string(mimeType(path)));
  }

  // -------------------------------------------------------------------------
  // The door

  bool hostAllowed(const std::string& host_header) const {
    const std::string suffix = ":" + std::to_string(port.load());
    if (host_header.size() <= suffix.size() ||
        host_header.compare(host_header.size() - suffix.size(), suffix.size(), suffix) != 0) {
      return false;
    }
    const std::string host = host_header.substr(0, host_header.size() - suffix.size());
    if (host == "localhost" || host == options.host) return true;
    // An IP literal cannot be rebound by a DNS answer; a name could.
    return isIpLiteral(host);
  }

  httplib::Server::HandlerResponse guard(const httplib::Request& req, httplib::Response& res) {
    const std::string host = req.get_header_value("Host");
    if (!hostAllowed(host)) {
      sendError(res, 403,
                fmt::format("the Host header '{}' is not this server's (open the printed URL)",
                            host.substr(0, 100)));
      return httplib::Server::HandlerResponse::Handled;
    }
    if (req.has_header("Origin")) {
      const std::string origin = req.get_header_value("Origin");
      if (origin != "http://" + host) {
        sendError(res, 403,
                  fmt::format("cross-origin request from '{}' refused", origin.substr(0, 100)));
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    if (req.get_header_value("Sec-Fetch-Site") == "cross-site") {
      sendError(res, 403, "cross-site request refused");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (req.path == "/api" || req.path.rfind("/api/", 0) == 0) {
      std::string presented;
      const std::string authorization = req.get_header_value("Authorization");
      if (authorization.rfind("Bearer ", 0) == 0) {
        presented = authorization.substr(7);
      } else if (req.has_param("token")) {
        presented = req.get_param_value("token");
      }
      if (!constantTimeEqual(presented, token)) {
        res.set_header("WWW-Authenticate", "Bearer");
        sendError(res, 401,
                  presented.empty() ? "this API needs the session token printed by bulge serve"
                                    : "wrong session token");
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    return httplib::Server::HandlerResponse::Unhandled;
  }

  // Every handler runs inside this, so a fault becomes a JSON reply and the
  // server stays up whatever the request held.
  httplib::Server::Handler wrap(void (State::*method)(const httplib::Request&,
                                                      httplib::Response&)) {
    return [this, method](const httplib::Request& req, httplib::Response& res) {
      try {
        (this->*method)(req, res);
      } catch (const HttpError& e) {
        sendError(res, e.status, e.message, e.extra);
      } catch (const std::bad_alloc&) {
        sendError(res, 500, "out of memory");
      } catch (const std::exception& e) {
        sendError(res, 500, fmt::format("internal error: {}", e.what()));
      } catch (...) {
        sendError(res, 500, "internal error");
      }
    };
  }

  void routes() {
    // The time-outs and connection caps are the gate's (server_gate.h); httplib
    // still refuses a declared body over the limit with 413.
    http.set_payload_max_length(kMaxRequestBody);
    http.set_default_headers(
        {{"X-Content-Type-Options", "nosniff"},
         {"Referrer-Policy", "no-referrer"},
         {"X-Frame-Options", "DENY"},
         {"Cache-Control", "no-store"},
         {"Cross-Origin-Resource-Policy", "same-origin"},
         {"Content-Security-Policy",
          "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self' data:; "
          "connect-src 'self'; object-src 'none'; base-uri 'none'; frame-ancestors 'none'; "
          "form-action 'none'"}});
    http.set_pre_routing_handler(
        [this](const httplib::Request& req, httplib::Response& res) { return guard(req, res); });
    http.set_exception_handler([](const httplib::Request&, httplib::Response& res,
                                  std::exception_ptr) { sendError(res, 500, "internal error"); });
    http.set_error_handler([](const httplib::Request& req, httplib::Response& res) {
      if (!res.body.empty()) return;
      switch (res.status) {
        case 413:
          sendError(res, 413,
                    fmt::format("the request body is larger than {} bytes", kMaxRequestBody));
          break;
        case 404:
          sendError(res, 404,
                    fmt::format("no such endpoint: {} {}", req.method, req.path.substr(0, 200)));
          break;
        case 400:
          sendError(res, 400, "malformed request");
          break;
        default:
          sendError(res, res.status, fmt::format("HTTP error {}", res.status));
      }
    });

    http.Get("/api/bulges", wrap(&State::listBulges));
    http.Post("/api/bulges", wrap(&State::createBulge));
    http.Get(R"(/api/bulges/([^/]+))", wrap(&State::getBulge));
    http.Put(R"(/api/bulges/([^/]+))", wrap(&State::updateBulge));
    http.Delete(R"(/api/bulges/([^/]+))", wrap(&State::deleteBulge));
    http.Post(R"(/api/bulges/([^/]+)/rename)", wrap(&State::renameBulge));
    http.Post(R"(/api/bulges/([^/]+)/recode)", wrap(&State::recodeBulge));
    http.Get("/api/version", wrap(&State::version));
    http.Get("/api/refs", wrap(&State::references));
    http.Get("/api/scenes", wrap(&State::scenes));
    http.Get("/api/errlog", wrap(&State::errlog));
    http.Post("/api/check", wrap(&State::check));
    http.Post("/api/profile", wrap(&State::profile));
    http.Get("/api/preview/setup", wrap(&State::previewSetup));
    http.Post("/api/preview", wrap(&State::preview));
    http.Get("/", [this](const httplib::Request&, httplib::Response& res) {
      try {
        staticFile("index.html", res);
      } catch (const HttpError& e) {
        sendError(res, e.status, e.message);
      }
    });
    http.Get(R"(/(.+))", [this](const httplib::Request& req, httplib::Response& res) {
      try {
        const std::string path = req.matches[1].str();
        if (path.rfind("api/", 0) == 0)
          throw HttpError{404, "no such endpoint: GET /" + path.substr(0, 200)};
        staticFile(path, res);
      } catch (const HttpError& e) {
        sendError(res, e.status, e.message);
      } catch (...) {
        sendError(res, 500, "internal error");
      }
    });
  }
};

std::string makeSessionToken() {
  std::random_device device;
  std::string token;
  for (int i = 0; i < 4; ++i) token += fmt::format("{:08x}", static_cast<std::uint32_t>(device()));
  return token;
}

BulgeServer::BulgeServer(ServerOptions options) : state_(std::make_unique<State>()) {
  state_->token = options.token.empty() ? makeSessionToken() : options.token;
  state_->options = std::move(options);
}

BulgeServer::~BulgeServer() {
  stop();
}

std::optional<std::string> BulgeServer::start() {
  State& s = *state_;
  if (s.started.exchange(true)) return "the server was already started";
  std::error_code ec;
  const fs::path root = fs::absolute(s.options.project_root, ec).lexically_normal();
  if (ec || !fs::is_directory(root / kMiscDataFolder, ec)) {
    return fmt::format("'{}' is not a project: it has no {}/ folder (run bulge init)",
                       s.options.project_root.string(), kMiscDataFolder);
  }
  s.project = Project{root};
  s.file = projectCatalogue(s.project);
  {
    // Read once now, so a missing catalogue is installed and a broken one is
    // logged before the first page load.
    std::lock_guard lock(s.catalogue_mutex);
    try {
      s.current();
    } catch (const HttpError& e) {
      return e.message;
    }
  }
  if (s.options.port < 0 || s.options.port > 65535)
    return fmt::format("bad port {}", s.options.port);
  s.routes();
  int bound = -1;
  errno = 0;
  if (s.options.port == 0) {
    bound = s.http.bind_to_any_port(s.options.host);
  } else if (s.http.bind_to_port(s.options.host, s.options.port)) {
    bound = s.options.port;
  }
  if (bound <= 0) {
    return fmt::format("cannot listen on {}:{}{}", s.options.host, s.options.port,
                       errno ? std::string(": ") + std::strerror(errno) : std::string());
  }
  s.port = bound;
  s.thread = std::thread([&s] {
    [[maybe_unused]] const bool served = s.http.serve();
    std::lock_guard lock(s.stop_mutex);
    s.stopped = true;
    s.stopped_cv.notify_all();
  });
  // Return only once the gate runs, so that the port answers when start() returns.
  for (int i = 0; i < 5000 && !s.http.serving(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return std::nullopt;
}

void BulgeServer::stop() {
  State& s = *state_;
  if (!s.started) return;
  s.http.shutDown();
  // serve() returns once the requests in flight are answered and the socket is closed.
  std::lock_guard lock(s.join_mutex);
  if (s.thread.joinable() && s.thread.get_id() != std::this_thread::get_id()) s.thread.join();
}

void BulgeServer::wait() {
  State& s = *state_;
  if (!s.started) return;
  std::unique_lock lock(s.stop_mutex);
  s.stopped_cv.wait(lock, [&] { return s.stopped; });
}

int BulgeServer::port() const {
  return state_->port;
}

const std::string& BulgeServer::token() const {
  return state_->token;
}

std::string BulgeServer::url() const {
  std::string host = state_->options.host;
  if (host == "0.0.0.0" || host == "::" || host.empty()) host = "127.0.0.1";
  if (host.find(':') != std::string::npos && host.front() != '[') host = "[" + host + "]";
  return fmt::format("http://{}:{}/?token={}", host, state_->port.load(), state_->token);
}

int runServer(const ServerOptions& options,
              const std::function<void(const std::string& url)>& on_listening,
              const std::function<void(const std::string& message)>& on_error) {
  // Block the signals before any thread starts, so that every thread inherits
  // the mask and only sigwait below receives them.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  sigset_t previous;
  pthread_sigmask(SIG_BLOCK, &signals, &previous);
  int exit_code = 0;
  {
    BulgeServer server(options);
    if (std::optional<std::string> error = server.start()) {
      if (on_error) on_error(*error);
      exit_code = 2;
    } else {
      if (on_listening) on_listening(server.url());
      int received = 0;
      sigwait(&signals, &received);
      server.stop();
    }
  }
  pthread_sigmask(SIG_SETMASK, &previous, nullptr);
  return exit_code;
}

}  // namespace bulgekit
