// The gate of `bulge serve` (server_gate.h, docs/serve.md).
#include "server_gate.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <map>
#include <mutex>
#include <optional>
#include <string_view>
#include <thread>
#include <vector>

#include <fmt/format.h>

namespace bulgekit::gate {

using Clock = std::chrono::steady_clock;

namespace {

// kLinger: a refused body's reply is written and the write side shut; what
// the client still sends is read and dropped until it closes or the linger
// deadline passes, so that it reads its reply before the connection resets.
enum class Phase { kIdle, kHead, kBody, kLinger };
enum class Progress { kWait, kDispatch, kHeadTooLarge, kLengthRequired };

constexpr std::size_t kChunk = 16 * 1024;

int millisecondsUntil(Clock::time_point deadline, Clock::time_point now) {
  if (deadline <= now) return 0;
  const auto ms = std::chrono::ceil<std::chrono::milliseconds>(deadline - now).count();
  return static_cast<int>(std::min<long long>(ms, 60'000));
}

// Waits until `fd` is ready for `events` or `deadline` passes. A hang-up or
// an error counts as ready, so that the recv() or send() that follows reports it.
bool waitFor(int fd, short events, Clock::time_point deadline) {
  for (;;) {
    pollfd p{fd, events, 0};
    const int ready = ::poll(&p, 1, millisecondsUntil(deadline, Clock::now()));
    if (ready > 0) return true;
    if (ready == 0) return false;
    if (errno != EINTR) return false;
  }
}

bool isLoopback(const sockaddr_storage& address) {
  if (address.ss_family == AF_INET) {
    const auto& v4 = reinterpret_cast<const sockaddr_in&>(address);
    return (ntohl(v4.sin_addr.s_addr) >> 24) == 127;
  }
  if (address.ss_family == AF_INET6) {
    const auto& v6 = reinterpret_cast<const sockaddr_in6&>(address);
    if (IN6_IS_ADDR_LOOPBACK(&v6.sin6_addr)) return true;
    return IN6_IS_ADDR_V4MAPPED(&v6.sin6_addr) && v6.sin6_addr.s6_addr[12] == 127;
  }
  return false;
}

void describe(const sockaddr_storage& address, std::string& ip, int& port) {
  char text[INET6_ADDRSTRLEN] = {};
  if (address.ss_family == AF_INET) {
    const auto& v4 = reinterpret_cast<const sockaddr_in&>(address);
    ::inet_ntop(AF_INET, &v4.sin_addr, text, sizeof text);
    port = ntohs(v4.sin_port);
  } else if (address.ss_family == AF_INET6) {
    const auto& v6 = reinterpret_cast<const sockaddr_in6&>(address);
    ::inet_ntop(AF_INET6, &v6.sin6_addr, text, sizeof text);
    port = ntohs(v6.sin6_port);
  } else {
    port = 0;
  }
  ip = text;
}

// A short reply sent by the gate itself, without waiting: the connection is
// closed right after, whether or not the client takes it.
void sendCanned(int fd, int status, std::string_view reason, std::string_view message) {
  const std::string body = fmt::format("{{\"error\":\"{}\"}}", message);
  const std::string reply = fmt::format(
      "HTTP/1.1 {} {}\r\nConnection: close\r\nContent-Type: application/json\r\n"
      "Content-Length: {}\r\n\r\n{}",
      status, reason, body.size(), body);
  [[maybe_unused]] const ssize_t sent =
      ::send(fd, reply.data(), reply.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
}

bool equalsIgnoringCase(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return (x | 0x20) == (y | 0x20);
         });
}

std::string_view trimmed(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t' || text.back() == '\r'))
    text.remove_suffix(1);
  return text;
}

// What the gate needs of a request head: how long its body is, that httplib
// must read the body itself (100-continue, a length it refuses or cannot make
// out), or that the body has no length stated (Transfer-Encoding).
struct HeadFacts {
  std::optional<std::uint64_t> content_length;  // nullopt: no Content-Length header
  bool hand_over_now = false;
  bool transfer_encoding = false;
};

HeadFacts headFacts(std::string_view head) {
  HeadFacts facts;
  std::size_t start = head.find('\n');
  while (start != std::string_view::npos && start + 1 < head.size()) {
    const std::size_t end = head.find('\n', start + 1);
    const std::string_view line =
        head.substr(start + 1, end == std::string_view::npos ? head.npos : end - start - 1);
    start = end;
    const std::size_t colon = line.find(':');
    if (colon == std::string_view::npos) continue;
    const std::string_view name = trimmed(line.substr(0, colon));
    const std::string_view value = trimmed(line.substr(colon + 1));
    if (equalsIgnoringCase(name, "Transfer-Encoding")) {
      facts.transfer_encoding = true;
    } else if (equalsIgnoringCase(name, "Expect")) {
      facts.hand_over_now = true;
    } else if (equalsIgnoringCase(name, "Content-Length")) {
      std::uint64_t length = 0;
      const auto [ptr, ec] = std::from_chars(value.data(), value.data() + value.size(), length);
      if (facts.content_length || ec != std::errc() || ptr != value.data() + value.size()) {
        facts.hand_over_now = true;
      } else {
        facts.content_length = length;
      }
    }
  }
  return facts;
}

}  // namespace

struct GatedServer::Connection {
  int fd = -1;
  std::string address;  // the remote address; empty for loopback, which is never capped apart
  std::string buffer;   // bytes read and not yet taken by httplib
  std::size_t request_end = 0;  // in kBody: the buffer size at which the request is complete
  Phase phase = Phase::kIdle;
  bool body_over_limit = false;  // its Content-Length is over max_body_bytes: never read
  Clock::time_point deadline;
  Clock::time_point since;  // when the connection began to wait: the eviction order
  std::size_t requests = 0;
};

struct GatedServer::Returns {
  std::mutex mutex;
  std::vector<std::unique_ptr<Connection>> connections;  // handed back by the workers
  std::size_t open = 0;
  std::map<std::string, std::size_t> per_address;

  void release(std::unique_ptr<Connection> connection) {
    if (!connection) return;
    ::shutdown(connection->fd, SHUT_RDWR);
    ::close(connection->fd);
    std::lock_guard lock(mutex);
    --open;
    if (!connection->address.empty()) {
      auto it = per_address.find(connection->address);
      if (it != per_address.end() && --it->second == 0) per_address.erase(it);
    }
  }
};

namespace {

// httplib's view of a connection: the bytes the gate read first, then the
// socket, with total deadlines for the rest of the request and for the reply.
class GateStream final : public httplib::Stream {
 public:
  // With `buffered_only`, the stream ends where the gate's bytes end.
  GateStream(std::string& buffer, int fd, const GateLimits& limits, bool buffered_only)
      : buffer_(buffer),
        fd_(fd),
        limits_(limits),
        buffered_only_(buffered_only),
        read_deadline_(Clock::now() + limits.body_timeout) {}

  bool is_readable() const override {
    return offset_ < buffer_.size() || (!buffered_only_ && waitFor(fd_, POLLIN, read_deadline_));
  }

  bool is_writable() const override {
    return waitFor(fd_, POLLOUT,
                   write_started_ ? write_deadline_ : Clock::now() + limits_.write_timeout);
  }

  ssize_t read(char* ptr, std::size_t size) override {
    if (offset_ == buffer_.size()) {
      if (buffered_only_) return 0;
      buffer_.clear();
      offset_ = 0;
      char chunk[kChunk];
      for (;;) {
        if (!waitFor(fd_, POLLIN, read_deadline_)) return -1;
        const ssize_t n = ::recv(fd_, chunk, sizeof chunk, 0);
        if (n > 0) {
          buffer_.append(chunk, static_cast<std::size_t>(n));
          break;
        }
        if (n == 0) return 0;
        if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) return -1;
      }
    }
    const std::size_t taken = std::min(size, buffer_.size() - offset_);
    std::memcpy(ptr, buffer_.data() + offset_, taken);
    offset_ += taken;
    return static_cast<ssize_t>(taken);
  }

  ssize_t write(const char* ptr, std::size_t size) override {
    if (!write_started_) {
      write_started_ = true;
      write_deadline_ = Clock::now() + limits_.write_timeout;
    }
    std::size_t done = 0;
    while (done < size) {
      const ssize_t n = ::send(fd_, ptr + done, size - done, MSG_NOSIGNAL);
      if (n > 0) {
        done += static_cast<std::size_t>(n);
      } else if (n < 0 && errno == EINTR) {
        continue;
      } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
        if (!waitFor(fd_, POLLOUT, write_deadline_)) return -1;
      } else {
        return -1;
      }
    }
    return static_cast<ssize_t>(size);
  }

  void get_remote_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage address{};
    socklen_t length = sizeof address;
    if (::getpeername(fd_, reinterpret_cast<sockaddr*>(&address), &length) != 0) address = {};
    describe(address, ip, port);
  }

  void get_local_ip_and_port(std::string& ip, int& port) const override {
    sockaddr_storage address{};
    socklen_t length = sizeof address;
    if (::getsockname(fd_, reinterpret_cast<sockaddr*>(&address), &length) != 0) address = {};
    describe(address, ip, port);
  }

  socket_t socket() const override { return fd_; }

  // Drops the bytes httplib took, keeping those of a pipelined next request.
  void keepRest() {
    buffer_.erase(0, offset_);
    offset_ = 0;
  }

 private:
  std::string& buffer_;
  int fd_;
  const GateLimits& limits_;
  bool buffered_only_;
  std::size_t offset_ = 0;
  Clock::time_point read_deadline_;
  bool write_started_ = false;
  Clock::time_point write_deadline_;
};

// A connection that may be closed without a word: no request under way, or
// its reply already sent.
bool quiet(const GatedServer::Connection& c) {
  return c.phase == Phase::kIdle || c.phase == Phase::kLinger;
}

// After a refusal whose body is not read: the reply is sent, the write side
// shut, and what the client still sends is read and dropped until `deadline`.
void startLinger(GatedServer::Connection& c, Clock::time_point deadline) {
  ::shutdown(c.fd, SHUT_WR);
  c.phase = Phase::kLinger;
  c.buffer.clear();
  c.request_end = 0;
  c.deadline = deadline;
}

// Reads and drops what a lingering connection's client still sends, a few
// chunks a turn so that a fast sender cannot hold the gate thread. False once
// the client has closed or the socket failed: nothing is left to wait for.
bool drain(int fd) {
  char chunk[kChunk];
  for (int i = 0; i < 4; ++i) {
    const ssize_t n = ::recv(fd, chunk, sizeof chunk, 0);
    if (n > 0 || (n < 0 && errno == EINTR)) continue;
    return n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK);
  }
  return true;
}

// Where a waiting connection stands once its buffer has grown.
Progress progress(GatedServer::Connection& c, const GateLimits& limits, Clock::time_point now) {
  if (c.phase == Phase::kIdle) {
    if (c.buffer.empty()) return Progress::kWait;
    c.phase = Phase::kHead;
    c.deadline = now + limits.head_timeout;
  }
  if (c.phase == Phase::kHead) {
    const std::string_view text = c.buffer;
    std::size_t head_end = std::string_view::npos;
    if (const std::size_t crlf = text.find("\r\n\r\n"); crlf != std::string_view::npos)
      head_end = crlf + 4;
    // A bare-LF head is httplib's to refuse, at once rather than at the deadline.
    if (const std::size_t lf = text.find("\n\n"); lf != std::string_view::npos)
      head_end = std::min(head_end, lf + 2);
    if (head_end == std::string_view::npos) {
      return text.size() > limits.max_head_bytes ? Progress::kHeadTooLarge : Progress::kWait;
    }
    if (head_end > limits.max_head_bytes) return Progress::kHeadTooLarge;
    const HeadFacts facts = headFacts(text.substr(0, head_end));
    // httplib 0.11 reads a chunked body whole, with no size limit, into memory
    // (docs/serve.md, "Limits"): such a body is never read.
    if (facts.transfer_encoding) return Progress::kLengthRequired;
    const std::uint64_t length = facts.content_length.value_or(0);
    if (facts.hand_over_now) return Progress::kDispatch;
    // httplib answers 413, at once: its worker reads no byte of the body from
    // the socket (GateStream's buffered_only), since httplib 0.11 would read
    // and drop as many as the Content-Length claims, until the body deadline.
    if (length > limits.max_body_bytes) {
      c.body_over_limit = true;
      return Progress::kDispatch;
    }
    c.phase = Phase::kBody;
    c.request_end = head_end + static_cast<std::size_t>(length);
    c.deadline = now + limits.body_timeout;
  }
  return c.buffer.size() >= c.request_end ? Progress::kDispatch : Progress::kWait;
}

}  // namespace

GatedServer::GatedServer(GateLimits limits)
    : limits_(limits), returns_(std::make_unique<Returns>()) {
  wake_fd_ = ::eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
}

GatedServer::~GatedServer() {
  shutDown();
  if (wake_fd_ >= 0) ::close(wake_fd_);
}

bool GatedServer::serving() const {
  return serving_;
}

void GatedServer::shutDown() {
  stopping_ = true;
  if (wake_fd_ >= 0) {
    const std::uint64_t one = 1;
    [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);
  }
}

void GatedServer::work(std::unique_ptr<Connection> connection) {
  const bool refused = connection->body_over_limit;
  GateStream stream(connection->buffer, connection->fd, limits_, refused);
  ++connection->requests;
  // The unread body of a refused request would be taken for the next request:
  // its reply says Connection: close.
  const bool last =
      refused || stopping_ || connection->requests >= limits_.max_requests_per_connection;
  bool closed = false;
  const bool ok = process_request(stream, last, closed, nullptr);
  stream.keepRest();
  if (ok && refused && !stopping_) {
    // Closing now, with the body still arriving, would reset the connection,
    // and a reset can destroy the reply before the client reads it. The gate
    // sets the linger deadline when it takes the connection back.
    startLinger(*connection, Clock::time_point{});
  } else if (!ok || closed || last || stopping_) {
    returns_->release(std::move(connection));
    return;
  } else {
    connection->phase = Phase::kIdle;
  }
  connection->request_end = 0;
  {
    std::lock_guard lock(returns_->mutex);
    returns_->connections.push_back(std::move(connection));
  }
  const std::uint64_t one = 1;
  [[maybe_unused]] const ssize_t n = ::write(wake_fd_, &one, sizeof one);
}

bool GatedServer::serve() {
  const socket_t listener = svr_sock_;
  if (listener == INVALID_SOCKET || wake_fd_ < 0 || stopping_) return false;
  // httplib listens with a backlog of 5; a burst of clients needs the system's maximum.
  ::listen(listener, SOMAXCONN);
  // Accepted until none is left, so the listening socket must not block.
  if (const int flags = ::fcntl(listener, F_GETFL);
      flags < 0 || ::fcntl(listener, F_SETFL, flags | O_NONBLOCK) != 0) {
    return false;
  }
  serving_ = true;
  Returns& shared = *returns_;
  std::vector<std::unique_ptr<Connection>> waiting;
  std::vector<pollfd> fds;
  {
    httplib::ThreadPool pool(limits_.workers);
    const auto dispatch = [&](std::unique_ptr<Connection>& c) {
      Connection* raw = c.release();
      pool.enqueue([this, raw] { work(std::unique_ptr<Connection>(raw)); });
    };
    // Closes a waiting connection, saying why when it was part-way through a request.
    const auto drop = [&](std::unique_ptr<Connection>& c, int status, std::string_view reason,
                          std::string_view message) {
      if (status != 0) sendCanned(c->fd, status, reason, message);
      shared.release(std::move(c));
    };
    // The connection that has waited longest, idle ones first: a slow client
    // loses its place before a new one is refused.
    const auto evictFor = [&](const std::string& address) {
      std::unique_ptr<Connection>* victim = nullptr;
      for (auto& c : waiting) {
        if (!c || (!address.empty() && c->address != address)) continue;
        if (!victim) {
          victim = &c;
          continue;
        }
        const bool idle = quiet(*c);
        const bool victim_idle = quiet(**victim);
        if ((idle && !victim_idle) || (idle == victim_idle && c->since < (*victim)->since))
          victim = &c;
      }
      if (!victim) return false;
      const bool idle = quiet(**victim);
      drop(*victim, idle ? 0 : 503, "Service Unavailable",
           "too many connections: this one was the slowest");
      return true;
    };
    const auto handle = [&](std::unique_ptr<Connection>& c, Clock::time_point now) {
      switch (progress(*c, limits_, now)) {
        case Progress::kWait:
          break;
        case Progress::kDispatch:
          dispatch(c);
          break;
        case Progress::kHeadTooLarge:
          drop(c, 431, "Request Header Fields Too Large",
               fmt::format("the request head is longer than {} bytes", limits_.max_head_bytes));
          break;
        case Progress::kLengthRequired:
          sendCanned(c->fd, 411, "Length Required",
                     "a request body must state its Content-Length; a chunked one is refused");
          startLinger(*c, now + limits_.linger_timeout);
          break;
      }
    };
    const auto accepted = [&](int fd, Clock::time_point now) {
      sockaddr_storage address{};
      socklen_t length = sizeof address;
      if (::getpeername(fd, reinterpret_cast<sockaddr*>(&address), &length) != 0) {
        ::close(fd);
        return;
      }
      std::string key;
      if (!isLoopback(address)) {
        int port = 0;
        describe(address, key, port);
      }
      bool full = false;
      bool address_full = false;
      {
        std::lock_guard lock(shared.mutex);
        full = shared.open >= limits_.max_connections;
        address_full =
            !key.empty() && shared.per_address[key] >= limits_.max_connections_per_address;
      }
      if ((address_full && !evictFor(key)) || (full && !evictFor(std::string()))) {
        sendCanned(fd, 503, "Service Unavailable", "too many connections");
        ::close(fd);
        return;
      }
      {
        std::lock_guard lock(shared.mutex);
        ++shared.open;
        if (!key.empty()) ++shared.per_address[key];
      }
      auto c = std::make_unique<Connection>();
      c->fd = fd;
      c->address = std::move(key);
      c->deadline = now + limits_.idle_timeout;
      c->since = now;
      waiting.push_back(std::move(c));
    };

    while (!stopping_) {
      Clock::time_point now = Clock::now();
      {
        std::lock_guard lock(shared.mutex);
        for (auto& c : shared.connections) {
          c->since = now;
          c->deadline =
              now + (c->phase == Phase::kLinger ? limits_.linger_timeout : limits_.idle_timeout);
          waiting.push_back(std::move(c));
        }
        shared.connections.clear();
      }
      Clock::time_point next = now + std::chrono::seconds(1);
      for (auto& c : waiting) {
        if (c && c->phase == Phase::kIdle && !c->buffer.empty()) handle(c, now);
        if (!c) continue;
        if (c->deadline <= now) {
          if (quiet(*c)) {
            drop(c, 0, "", "");
          } else {
            drop(c, 408, "Request Timeout",
                 c->phase == Phase::kHead ? "the request head did not arrive in time"
                                          : "the request body did not arrive in time");
          }
          continue;
        }
        next = std::min(next, c->deadline);
      }
      std::erase_if(waiting, [](const auto& c) { return !c; });

      fds.clear();
      fds.push_back({listener, POLLIN, 0});
      fds.push_back({wake_fd_, POLLIN, 0});
      for (const auto& c : waiting) fds.push_back({c->fd, POLLIN, 0});
      const int ready = ::poll(fds.data(), fds.size(), millisecondsUntil(next, now));
      if (ready < 0 && errno != EINTR) break;
      if (ready <= 0) continue;
      now = Clock::now();
      if (fds[1].revents != 0) {
        std::uint64_t count = 0;
        [[maybe_unused]] const ssize_t n = ::read(wake_fd_, &count, sizeof count);
      }
      for (std::size_t i = 0; i < waiting.size(); ++i) {
        const short revents = fds[i + 2].revents;
        if (revents == 0) continue;
        std::unique_ptr<Connection>& c = waiting[i];
        bool gone = false;
        char chunk[kChunk];
        if (c->phase == Phase::kLinger) {
          if (!drain(c->fd)) drop(c, 0, "", "");
          continue;
        }
        while (c) {
          // Read only what the request can hold, so a flood stays in the kernel's buffer.
          const std::size_t want =
              c->phase == Phase::kBody ? c->request_end : limits_.max_head_bytes + 1;
          if (c->buffer.size() >= want) break;
          const ssize_t n =
              ::recv(c->fd, chunk, std::min(sizeof chunk, want - c->buffer.size()), 0);
          if (n > 0) {
            c->buffer.append(chunk, static_cast<std::size_t>(n));
            handle(c, now);
            if (c && c->phase == Phase::kLinger) break;  // refused: drained from the next turn
            continue;
          }
          if (n < 0 && errno == EINTR) continue;
          if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
          gone = true;  // closed by the client, or a socket error
          break;
        }
        if (c && gone) drop(c, 0, "", "");
      }
      std::erase_if(waiting, [](const auto& c) { return !c; });
      if (fds[0].revents != 0) {
        for (;;) {
          const int fd = ::accept4(listener, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
          if (fd >= 0) {
            accepted(fd, now);
            continue;
          }
          if (errno == EINTR) continue;
          // Out of descriptors: make room, and take the rest on the next turn.
          if (errno == EMFILE || errno == ENFILE) {
            if (evictFor(std::string())) continue;
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
          }
          break;
        }
        std::erase_if(waiting, [](const auto& c) { return !c; });
      }
    }

    const socket_t sock = svr_sock_.exchange(INVALID_SOCKET);
    if (sock != INVALID_SOCKET) {
      ::shutdown(sock, SHUT_RDWR);
      ::close(sock);
    }
    for (auto& c : waiting) shared.release(std::move(c));
    waiting.clear();
    pool.shutdown();  // the requests in flight finish; their connections close
  }
  {
    std::lock_guard lock(shared.mutex);
    waiting = std::move(shared.connections);
  }
  for (auto& c : waiting) shared.release(std::move(c));
  serving_ = false;
  return true;
}

}  // namespace bulgekit::gate
