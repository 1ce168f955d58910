// The door of `bulge serve` below HTTP: the accept loop, the time-outs and
// the connection caps (docs/serve.md, "Slow and idle connections").
//
// cpp-httplib 0.11 gives each accepted connection a worker of its pool at
// once and keeps it until the connection closes; its read time-out is per
// recv(), so a client that sends a byte of headers now and then holds a worker
// for ever, and a handful of them starve everyone. GatedServer keeps
// httplib's request parsing, routing and replies, but accepts connections
// itself: one thread reads every connection's request head (and a body with a
// Content-Length) without blocking, under a total deadline, and only a
// complete request reaches a worker, which hands the connection back when the
// reply is written. A slow, idle or half-sent connection costs a buffer and a
// poll slot, never a worker.
//
// Internal to the library: nothing here is public API.
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <memory>
#include <string>

#include <httplib.h>

namespace bulgekit::gate {

// The limits, documented in docs/serve.md and docs/security.md.
struct GateLimits {
  // A connection with no request under way is closed after this long.
  std::chrono::milliseconds idle_timeout{5000};
  // From the first byte of a request to its blank line: a total, not per recv().
  std::chrono::milliseconds head_timeout{5000};
  // From the end of the head to the last byte of the body.
  std::chrono::milliseconds body_timeout{10000};
  // Writing one reply, from its first byte to its last.
  std::chrono::milliseconds write_timeout{10000};
  // After a 413 for a body declared over max_body_bytes (answered at once, the
  // body unread, the connection closing): how long the gate reads and drops
  // what the client still sends before it closes, so that a client busy
  // sending is not reset before it reads its 413. As long as a body may take.
  std::chrono::milliseconds linger_timeout{10000};
  std::size_t max_head_bytes = 64 * 1024;  // a longer head gets 431
  std::size_t max_body_bytes = 1024 * 1024;
  std::size_t workers = 16;
  // Open connections in all, and per remote address (loopback counts as one address).
  std::size_t max_connections = 768;
  std::size_t max_connections_per_address = 384;
  std::size_t max_requests_per_connection = 100;
};

// An httplib::Server whose connections go through the gate. Configure it like
// any httplib::Server (routes, handlers, default headers), bind it with
// bind_to_port()/bind_to_any_port(), then call serve() on a thread of its own
// and shutDown() from any other; do not call httplib's listen*() or stop().
class GatedServer : public httplib::Server {
 public:
  explicit GatedServer(GateLimits limits = {});
  ~GatedServer() override;
  GatedServer(const GatedServer&) = delete;
  GatedServer& operator=(const GatedServer&) = delete;

  // Accepts and serves on the bound socket until shutDown(); the requests in
  // flight are finished, then every connection and the socket are closed.
  // Returns false when nothing was bound or the gate could not be set up.
  bool serve();
  // True from the moment serve() runs until it returns.
  [[nodiscard]] bool serving() const;
  // Makes serve() return. Safe from any thread, before or during serve(), more than once.
  void shutDown();

  [[nodiscard]] const GateLimits& limits() const { return limits_; }

  struct Connection;

 private:
  void work(std::unique_ptr<Connection> connection);

  GateLimits limits_;
  std::atomic<bool> serving_{false};
  std::atomic<bool> stopping_{false};
  int wake_fd_ = -1;  // an eventfd: a shutDown() or a connection handed back

  struct Returns;
  std::unique_ptr<Returns> returns_;
};

}  // namespace bulgekit::gate
