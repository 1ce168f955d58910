// The routes of `bulge serve` in one place (docs/serve.md): the door every
// request passes first (Host, Origin, Sec-Fetch-Site, the session token), the
// headers of every reply, and which handler answers which endpoint.
#include <fmt/format.h>

#include "bulgekit/embedded.h"
#include "bulgekit/server.h"
#include "server_api.h"

namespace bulgekit::server {

namespace {

void staticFile(const std::string& path, httplib::Response& res) {
  if (!safeWebPath(path)) throw HttpError{400, "invalid path"};
  const EmbeddedFile* file = findEmbedded(webFiles(), path);
  if (!file) file = findEmbedded(webVendorFiles(), path);
  if (!file) throw HttpError{404, fmt::format("no file '{}'", path)};
  res.status = 200;
  res.set_content(file->data.data(), file->data.size(), std::string(mimeType(path)));
}

// ---------------------------------------------------------------------------
// The door

bool hostAllowed(const Door& door, const std::string& host_header) {
  const std::string suffix = fmt::format(":{}", door.port->load());
  if (host_header.size() <= suffix.size() ||
      host_header.compare(host_header.size() - suffix.size(), suffix.size(), suffix) != 0) {
    return false;
  }
  const std::string host = host_header.substr(0, host_header.size() - suffix.size());
  if (host == "localhost" || host == door.host) return true;
  // An IP literal cannot be rebound by a DNS answer; a name could.
  return isIpLiteral(host);
}

httplib::Server::HandlerResponse guard(const Door& door, const httplib::Request& req,
                                       httplib::Response& res) {
  const std::string host = req.get_header_value("Host");
  if (!hostAllowed(door, host)) {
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
    if (!constantTimeEqual(presented, door.token)) {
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
httplib::Server::Handler wrap(Api& api, Handler handler) {
  return [&api, handler](const httplib::Request& req, httplib::Response& res) {
    try {
      handler(api, req, res);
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

}  // namespace

void addRoutes(httplib::Server& http, Api& api, const Door& door) {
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
  http.set_pre_routing_handler([&door](const httplib::Request& req, httplib::Response& res) {
    return guard(door, req, res);
  });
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

  http.Get("/api/bulges", wrap(api, listBulges));
  http.Post("/api/bulges", wrap(api, createBulge));
  http.Get(R"(/api/bulges/([^/]+))", wrap(api, getBulge));
  http.Put(R"(/api/bulges/([^/]+))", wrap(api, updateBulge));
  http.Delete(R"(/api/bulges/([^/]+))", wrap(api, deleteBulge));
  http.Post(R"(/api/bulges/([^/]+)/rename)", wrap(api, renameBulge));
  http.Post(R"(/api/bulges/([^/]+)/recode)", wrap(api, recodeBulge));
  http.Get("/api/version", wrap(api, version));
  http.Get("/api/refs", wrap(api, references));
  http.Get("/api/scenes", wrap(api, scenes));
  http.Get("/api/errlog", wrap(api, errlog));
  http.Post("/api/check", wrap(api, check));
  http.Post("/api/profile", wrap(api, profile));
  http.Get("/api/preview/setup", wrap(api, previewSetup));
  http.Post("/api/preview", wrap(api, preview));
  http.Get("/", [](const httplib::Request&, httplib::Response& res) {
    try {
      staticFile("index.html", res);
    } catch (const HttpError& e) {
      sendError(res, e.status, e.message);
    }
  });
  http.Get(R"(/(.+))", [](const httplib::Request& req, httplib::Response& res) {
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

}  // namespace bulgekit::server
