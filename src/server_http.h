// The HTTP side of `bulge serve` (docs/serve.md), shared by its handlers:
// replies, the errors a handler throws, reading a request's body and fields,
// catalogue versions, and the checks of static paths and of the door.
// Internal to the server layer.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include <httplib.h>

#include <nlohmann/json.hpp>

#include "bulgekit/catalogue.h"
#include "bulgekit/project.h"

namespace bulgekit::server {

using json = nlohmann::ordered_json;

// An error the handler decided on: thrown inside a handler only, caught by
// the wrapper of the routes (server_routes.cpp), and never let out of the server.
struct HttpError {
  int status;
  std::string message;
  json extra = json::object();
};

// Replies: a JSON body (invalid UTF-8 replaced), one already serialised, and
// {"error": message} with the members of `extra`.
void sendJson(httplib::Response& res, int status, const json& body);
void sendRawJson(httplib::Response& res, int status, const std::string& body);
void sendError(httplib::Response& res, int status, const std::string& message,
               json extra = json::object());

// The body as a JSON object: 400 when missing, not application/json, nested
// deeper than 64, not JSON or not an object.
[[nodiscard]] json parseBody(const httplib::Request& req);
// The definition object in `field`, read by catalogue_json.h (400 naming the field).
[[nodiscard]] Definition definitionField(const json& body, const std::string& field = "definition");
// A code in a URL (400 when it is not a valid code).
[[nodiscard]] std::int32_t parseCode(std::string_view text);
// An integer code in a body field (400 when missing, 422 when out of range).
[[nodiscard]] std::int32_t codeField(const json& body, const char* field);
// A boolean body field, `fallback` when absent or null (400 when not a boolean).
[[nodiscard]] bool flagField(const json& body, const char* field, bool fallback = false);
// A query parameter "1", "true" or "yes".
[[nodiscard]] bool flagParam(const httplib::Request& req, const char* name);

// Versions: what the page loaded, so that a save from an older view is refused.
// "none" for a missing file, else the hash of the bytes and their size.
[[nodiscard]] std::string versionToken(const LoadedState& state);
[[nodiscard]] bool sameContent(const LoadedState& a, const LoadedState& b);
// The version the request names (the body's "version", else the "version"
// parameter, else If-Match); 400 when there is none or it is not a version.
[[nodiscard]] LoadedState versionField(const httplib::Request& req, const json* body);

// Static files: the Content-Type of an embedded file, and whether a path may
// be looked up at all (no climbing, no absolute path, no NUL).
[[nodiscard]] std::string_view mimeType(std::string_view path);
[[nodiscard]] bool safeWebPath(std::string_view path);

// The door: a comparison that takes the same time wherever the strings differ,
// and whether a Host is an IP literal (which no DNS answer can rebind).
[[nodiscard]] bool constantTimeEqual(std::string_view a, std::string_view b);
[[nodiscard]] bool isIpLiteral(std::string_view host);

}  // namespace bulgekit::server
