// `bulge serve`: the HTTP server of the browser Lister and Section editor
// (bulgekit/server.h, docs/serve.md).
//
// Everything the page does is a call into the library: the catalogue is read
// through project.h, every change is an edit of editing.h inside one
// editCatalogue() transaction (atomic, .bak, stale detection), as the CLI
// makes it, the profile curve comes from profile.h and the preview from the
// deformer. The server only translates HTTP to those calls and guards the
// door: token, Host, Origin, body size. Its pieces: server_http (replies,
// request fields), server_catalogue (the cached catalogue and the save
// policy), the handlers by resource (server_bulges, server_project,
// server_sections, server_preview_api), server_routes (the door and every
// route) and server_gate (connections). This file starts and stops it.
#include "bulgekit/server.h"

#include <pthread.h>
#include <signal.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <random>
#include <thread>

#include <fmt/format.h>

#include "server_api.h"
#include "server_gate.h"
#include "status.h"

namespace bulgekit {

namespace fs = std::filesystem;

struct BulgeServer::State {
  ServerOptions options;
  std::string token;
  // Its connections go through the gate (server_gate.h), with the body limit of this API.
  gate::GatedServer http{[] {
    gate::GateLimits limits;
    limits.max_body_bytes = kMaxRequestBody;
    return limits;
  }()};
  server::Api api;
  server::Door door;
  std::thread thread;
  std::atomic<int> port{0};
  std::atomic<bool> started{false};
  std::mutex join_mutex;
  std::mutex stop_mutex;
  std::condition_variable stopped_cv;
  bool stopped = false;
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

Status BulgeServer::start() {
  State& s = *state_;
  if (s.started.exchange(true)) return errorStatus("the server was already started");
  std::error_code ec;
  const fs::path root = fs::absolute(s.options.project_root, ec).lexically_normal();
  if (ec || !fs::is_directory(root / kMiscDataFolder, ec)) {
    return errorStatus(fmt::format("'{}' is not a project: it has no {}/ folder (run bulge init)",
                                   s.options.project_root.string(), kMiscDataFolder));
  }
  server::CatalogueStore& store = s.api.catalogue;
  store.project = Project{root};
  store.file = projectCatalogue(store.project);
  {
    // Read once now, so a missing catalogue is installed and a broken one is
    // logged before the first page load.
    std::lock_guard lock(store.mutex);
    try {
      store.current();
    } catch (const server::HttpError& e) {
      return errorStatus(e.message);
    }
  }
  if (s.options.port < 0 || s.options.port > 65535)
    return errorStatus(fmt::format("bad port {}", s.options.port));
  s.api.previews.threads = s.options.preview_threads;
  s.door = server::Door{s.options.host, s.token, &s.port};
  server::addRoutes(s.http, s.api, s.door);
  int bound = -1;
  errno = 0;
  if (s.options.port == 0) {
    bound = s.http.bind_to_any_port(s.options.host);
  } else if (s.http.bind_to_port(s.options.host, s.options.port)) {
    bound = s.options.port;
  }
  if (bound <= 0) {
    return errorStatus(
        fmt::format("cannot listen on {}:{}{}", s.options.host, s.options.port,
                    errno ? std::string(": ") + std::strerror(errno) : std::string()));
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
  return {};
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
    if (Status error = server.start(); !error.ok()) {
      if (on_error) on_error(std::string(error.message()));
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
