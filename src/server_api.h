// What the handlers of `bulge serve` share (docs/serve.md): the catalogue
// store, the preview cache, the handlers by resource and the routes that
// name them. Internal to the server layer.
#pragma once

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include <httplib.h>

#include "bulgekit/server.h"
#include "server_catalogue.h"
#include "server_http.h"

namespace bulgekit::server {

// The preview engines of the page's 3-D view, one per previewed code, the
// least recently used dropped past four (server_preview_api.cpp).
struct PreviewCache {
  unsigned threads = 2;  // of each engine's pool

  std::mutex mutex;  // held by every use of `entries`
  struct Entry {
    std::string scene;  // the scene previewed, or kDemoArmName
    std::unique_ptr<PreviewEngine> engine;
    json setup;  // what GET /api/preview/setup answers
    std::uint64_t last_used = 0;
  };
  std::map<std::int32_t, Entry> entries;
  std::uint64_t clock = 0;

  // Under `mutex`: the preview of `code`, built (or rebuilt when `rebuild`)
  // from the first scene of wire/ whose joints reference it (or
  // `wanted_scene`, when not empty; 404 when it does not reference the code),
  // else the demo arm.
  Entry& entryFor(const CatalogueStore& store, std::int32_t code, const std::string& wanted_scene,
                  bool rebuild);
  // Drops every preview (scenes changed under them). Takes `mutex`.
  void clear();
};

struct Api {
  CatalogueStore catalogue;
  PreviewCache previews;
};

// A handler: reads the request, answers in `res`, or throws HttpError.
using Handler = void (*)(Api& api, const httplib::Request& req, httplib::Response& res);

// /api/bulges and /api/version (server_bulges.cpp).
void listBulges(Api& api, const httplib::Request& req, httplib::Response& res);
void version(Api& api, const httplib::Request& req, httplib::Response& res);
void getBulge(Api& api, const httplib::Request& req, httplib::Response& res);
void createBulge(Api& api, const httplib::Request& req, httplib::Response& res);
void updateBulge(Api& api, const httplib::Request& req, httplib::Response& res);
void renameBulge(Api& api, const httplib::Request& req, httplib::Response& res);
void recodeBulge(Api& api, const httplib::Request& req, httplib::Response& res);
void deleteBulge(Api& api, const httplib::Request& req, httplib::Response& res);
// /api/refs, /api/scenes and /api/errlog (server_project.cpp).
void references(Api& api, const httplib::Request& req, httplib::Response& res);
void scenes(Api& api, const httplib::Request& req, httplib::Response& res);
void errlog(Api& api, const httplib::Request& req, httplib::Response& res);
// /api/check and /api/profile (server_sections.cpp).
void check(Api& api, const httplib::Request& req, httplib::Response& res);
void profile(Api& api, const httplib::Request& req, httplib::Response& res);
// /api/preview/setup and /api/preview (server_preview_api.cpp).
void previewSetup(Api& api, const httplib::Request& req, httplib::Response& res);
void preview(Api& api, const httplib::Request& req, httplib::Response& res);

// What the door lets in: a Host naming this server (`host`, localhost or an
// IP literal, with the bound `port`), no other origin, and on /api the
// session `token`.
struct Door {
  std::string host;
  std::string token;
  const std::atomic<int>* port = nullptr;
};

// Sets the reply headers, the door and every route of the server on `http`
// (server_routes.cpp). `api` and `door` must outlive `http`'s serving.
void addRoutes(httplib::Server& http, Api& api, const Door& door);

}  // namespace bulgekit::server
