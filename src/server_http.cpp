// The HTTP side of `bulge serve` (server_http.h).
#include "server_http.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <optional>

#include <fmt/format.h>

#include "bulgekit/catalogue_json.h"

namespace bulgekit::server {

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

void sendError(httplib::Response& res, int status, const std::string& message, json extra) {
  json body = {{"error", message}};
  for (auto& [key, value] : extra.items()) body[key] = value;
  sendJson(res, status, body);
}

// ---------------------------------------------------------------------------
// Request parsing

namespace {

constexpr int kMaxJsonDepth = 64;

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

}  // namespace

namespace {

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

}  // namespace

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

Definition definitionField(const json& body, const std::string& field) {
  if (!body.contains(field) || !body[field].is_object()) {
    throw HttpError{400, fmt::format("field '{}' must be a definition object", field)};
  }
  DefinitionParse parsed = definitionFromJson(body[field].dump());
  if (!parsed.definition)
    throw HttpError{400, fmt::format("{}: {}", field, firstError(parsed.diagnostics)->message)};
  return std::move(*parsed.definition);
}

std::int32_t parseCode(std::string_view text) {
  std::int64_t value = -1;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec != std::errc() || end != text.data() + text.size() || !checkCode(value).ok()) {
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
  if (const Status rule = checkCode(value); !rule.ok())
    throw HttpError{422, std::string(rule.message())};
  return static_cast<std::int32_t>(value);
}

bool flagField(const json& body, const char* field, bool fallback) {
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

namespace {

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

}  // namespace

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

}  // namespace bulgekit::server
