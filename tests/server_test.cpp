// Tests of `bulge serve` (bulgekit/server.h): a real server on a free port,
// real HTTP over a socket. The client below is written by hand on purpose: it
// must be able to send what a browser or an attacker would (a wrong Host, a
// raw `..` in the target, a lying Content-Length), which a polite client
// library would refuse or fix up.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "bulgekit/catalogue_json.h"
#include "bulgekit/editing.h"
#include "bulgekit/format.h"
#include "bulgekit/profile.h"
#include "bulgekit/project.h"
#include "bulgekit/references.h"
#include "bulgekit/scene.h"
#include "bulgekit/server.h"
#include "hand_made_catalogue.h"
#include "preview_cylinder.h"
#include "test_support.h"

namespace bulgekit {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

constexpr const char* kToken = "0123456789abcdef0123456789abcdef";

struct Reply {
  int status = 0;                              // 0: no reply (connection refused or closed)
  std::map<std::string, std::string> headers;  // lower-case names
  std::string body;
  std::size_t sent = 0;  // bytes of the request the server's side took before any reset
  [[nodiscard]] json js() const { return json::parse(body, nullptr, false); }
  [[nodiscard]] std::string header(const std::string& name) const {
    const auto it = headers.find(name);
    return it == headers.end() ? std::string() : it->second;
  }
};

// Sends `raw` as is and reads the reply until the server closes.
Reply rawExchange(int port, const std::string& raw, int timeout_seconds = 20) {
  Reply reply;
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) return reply;
  timeval timeout{timeout_seconds, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &timeout, sizeof timeout);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0) {
    ::close(fd);
    return reply;
  }
  // With a time-out set on the socket, a send() or recv() of a process that is
  // stopped and continued (SIGSTOP, SIGCONT: a loaded machine pausing this one)
  // fails with EINTR, which is no answer from the server: it is tried again.
  std::size_t sent = 0;
  while (sent < raw.size()) {
    const ssize_t n = ::send(fd, raw.data() + sent, raw.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // the server may refuse early (413) and close: read its reply anyway
    sent += static_cast<std::size_t>(n);
  }
  reply.sent = sent;
  // No half-close: httplib takes a peer that shut its side for gone and does
  // not answer. The reply ends at its Content-Length, or when the server closes.
  std::string data;
  char buffer[65536];
  for (;;) {
    const ssize_t n = ::recv(fd, buffer, sizeof buffer, 0);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    data.append(buffer, static_cast<std::size_t>(n));
    const std::size_t end = data.find("\r\n\r\n");
    if (end == std::string::npos) continue;
    std::string head = data.substr(0, end);
    for (char& c : head) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    const std::size_t at = head.find("\r\ncontent-length:");
    if (at == std::string::npos) continue;
    const std::size_t length = std::stoul(head.substr(at + 18));
    if (data.size() >= end + 4 + length) break;
  }
  ::close(fd);
  const std::size_t head_end = data.find("\r\n\r\n");
  if (data.rfind("HTTP/1.", 0) != 0 || head_end == std::string::npos) return reply;
  reply.status = std::stoi(data.substr(9, 3));
  std::size_t line_start = data.find("\r\n") + 2;
  while (line_start < head_end) {
    const std::size_t line_end = data.find("\r\n", line_start);
    const std::string line = data.substr(line_start, line_end - line_start);
    const std::size_t colon = line.find(':');
    if (colon != std::string::npos) {
      std::string name = line.substr(0, colon);
      for (char& c : name) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
      std::string value = line.substr(colon + 1);
      while (!value.empty() && value.front() == ' ') value.erase(0, 1);
      reply.headers[name] = value;
    }
    line_start = line_end + 2;
  }
  reply.body = data.substr(head_end + 4);
  return reply;
}

struct Request {
  std::string method = "GET";
  std::string target = "/";
  std::string body;
  std::string content_type = "application/json";
  std::map<std::string, std::string> headers;
  bool host = true;   // send Host: 127.0.0.1:PORT
  bool token = true;  // send Authorization: Bearer kToken
};

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    root_ = testing::makeScratchDir(std::string("server_") + info->name());
    fs::create_directories(root_ / "misc_data");
    fs::create_directories(root_ / "wire");
    fs::copy_file(fs::path(BULGEKIT_SOURCE_DIR) / "data" / "bulge_types",
                  root_ / "misc_data" / "bulge_types");
    // A scene whose shoulder references "Biceps" (code 2).
    SceneDocument arm = makeDemoArmScene();
    ASSERT_TRUE(assignBulge(arm, "shoulder", BulgeAttributes{2, 1.0, 90.0, false, {}}).ok());
    ASSERT_TRUE(saveScene(arm, root_ / "wire" / "arm.gltf").ok());
    startServer();
  }

  void startServer() {
    ServerOptions options;
    options.project_root = root_;
    options.token = kToken;
    server_ = std::make_unique<BulgeServer>(options);
    const Status error = server_->start();
    ASSERT_TRUE(error.ok()) << error.message();
    port_ = server_->port();
    ASSERT_GT(port_, 0);
  }

  void TearDown() override {
    if (server_) server_->stop();
  }

  Reply call(const Request& r) const {
    // Appended piece by piece: GCC 12 warns (-Wrestrict, a false positive) on
    // "literal" + std::string once this is inlined.
    std::string raw;
    const auto line = [&raw](std::string_view name, std::string_view value) {
      raw.append(name).append(": ").append(value).append("\r\n");
    };
    raw.append(r.method).append(" ").append(r.target).append(" HTTP/1.1\r\n");
    if (r.host) line("Host", std::string("127.0.0.1:").append(std::to_string(port_)));
    if (r.token) line("Authorization", std::string("Bearer ").append(kToken));
    for (const auto& [name, value] : r.headers) line(name, value);
    if (!r.body.empty() || r.method == "POST" || r.method == "PUT") {
      line("Content-Type", r.content_type);
      line("Content-Length", std::to_string(r.body.size()));
    }
    raw.append("Connection: close\r\n\r\n").append(r.body);
    return rawExchange(port_, raw);
  }

  Reply get(const std::string& target) const {
    Request r;
    r.target = target;
    return call(r);
  }
  Reply send(const std::string& method, const std::string& target, const json& body) const {
    Request r;
    r.method = method;
    r.target = target;
    r.body = body.dump();
    return call(r);
  }

  std::string version() const { return get("/api/version").js()["version"].get<std::string>(); }
  std::string catalogueText() const {
    return testing::readText(root_ / "misc_data" / "bulge_types");
  }
  ReadResult catalogueOnDisk() const { return readCatalogue(catalogueText()); }

  static json definitionJson(const Definition& d) { return json::parse(definitionToJson(d)); }
  const Definition& onDisk(std::int32_t code) {
    disk_ = catalogueOnDisk();
    const Definition* d = findDefinition(disk_.catalogue, code);
    EXPECT_NE(d, nullptr) << "no code " << code;
    static const Definition kNone;
    return d ? *d : kNone;
  }

  bool alive() const { return get("/api/version").status == 200; }

  fs::path root_;
  std::unique_ptr<BulgeServer> server_;
  int port_ = 0;
  ReadResult disk_;
};

void expectJsonError(const Reply& reply, int status) {
  EXPECT_EQ(reply.status, status) << reply.body;
  const json body = reply.js();
  ASSERT_TRUE(body.is_object()) << reply.body;
  EXPECT_TRUE(body.contains("error") && body["error"].is_string()) << reply.body;
  EXPECT_NE(reply.headers.count("content-type"), 0u);
  if (reply.headers.count("content-type")) {
    EXPECT_EQ(reply.headers.at("content-type").rfind("application/json", 0), 0u);
  }
}

// ---------------------------------------------------------------------------
// Start, URL, static files

TEST(ServerStart, UrlCarriesAGeneratedTokenAndAFreePort) {
  const fs::path root = testing::makeScratchDir("server_start");
  fs::create_directories(root / "misc_data");
  BulgeServer server(ServerOptions{root, "127.0.0.1", 0, {}, 1});
  ASSERT_TRUE(server.start().ok());
  EXPECT_GT(server.port(), 0);
  EXPECT_EQ(server.token().size(), 32u);
  EXPECT_EQ(server.token().find_first_not_of("0123456789abcdef"), std::string::npos);
  EXPECT_EQ(server.url(),
            "http://127.0.0.1:" + std::to_string(server.port()) + "/?token=" + server.token());
  // The missing catalogue was installed from the default.
  EXPECT_TRUE(fs::exists(root / "misc_data" / "bulge_types"));
  EXPECT_FALSE(server.start().ok()) << "a second start must be refused";
  server.stop();
  server.stop();
  EXPECT_NE(makeSessionToken(), makeSessionToken());
}

TEST(ServerStart, RefusesAFolderThatIsNotAProject) {
  const fs::path root = testing::makeScratchDir("server_not_project");
  BulgeServer server(ServerOptions{root, "127.0.0.1", 0, {}, 1});
  const Status error = server.start();
  ASSERT_FALSE(error.ok());
  EXPECT_NE(error.message().find("misc_data"), std::string::npos) << error.message();
}

TEST_F(ServerTest, ServesTheEmbeddedPageWithoutAToken) {
  Request r;
  r.token = false;
  const Reply index = call(r);
  EXPECT_EQ(index.status, 200);
  EXPECT_EQ(index.header("content-type").rfind("text/html", 0), 0u);
  EXPECT_NE(index.body.find("<html"), std::string::npos);
  EXPECT_EQ(index.header("x-content-type-options"), "nosniff");
  EXPECT_EQ(index.header("referrer-policy"), "no-referrer");
  EXPECT_NE(index.header("content-security-policy").find("default-src 'self'"), std::string::npos);
  const Reply app = get("/app.js");
  EXPECT_EQ(app.status, 200);
  EXPECT_EQ(app.header("content-type").rfind("text/javascript", 0), 0u);
  EXPECT_EQ(get("/style.css").status, 200);
  const Reply three = get("/vendor/three.module.js");
  EXPECT_EQ(three.status, 200);
  EXPECT_NE(three.body.find("REVISION"), std::string::npos);
  expectJsonError(get("/no-such-file.js"), 404);
  expectJsonError(get("/api/no-such-endpoint"), 404);
}

// ---------------------------------------------------------------------------
// The door: token, Host, Origin

TEST_F(ServerTest, ApiNeedsTheToken) {
  Request r;
  r.target = "/api/bulges";
  r.token = false;
  const Reply none = call(r);
  expectJsonError(none, 401);
  EXPECT_EQ(none.header("www-authenticate"), "Bearer");
  r.headers["Authorization"] = "Bearer 0123456789abcdef0123456789abcdee";
  expectJsonError(call(r), 401);
  r.headers["Authorization"] = "Bearer ";
  expectJsonError(call(r), 401);
  r.headers["Authorization"] = std::string("Basic ") + kToken;
  expectJsonError(call(r), 401);
  r.headers.clear();
  r.target = "/api/bulges?token=wrong";
  expectJsonError(call(r), 401);
  r.target = std::string("/api/bulges?token=") + kToken;
  EXPECT_EQ(call(r).status, 200);
  r.target = std::string("/api/bulges?token=") + kToken + "x";
  expectJsonError(call(r), 401);
  // Mutations too, and nothing is written.
  const std::string before = catalogueText();
  Request del;
  del.method = "DELETE";
  del.target = "/api/bulges/5?confirm=1&version=" + version();
  del.token = false;
  expectJsonError(call(del), 401);
  EXPECT_EQ(catalogueText(), before);
}

TEST_F(ServerTest, RefusesAForeignHost) {
  // A request that names `host` in place of the server's own. Built whole
  // from a parameter: GCC 12 warns falsely (-Wrestrict) on assigning a literal
  // over Request::target here.
  const auto naming = [](std::string host, std::string target) {
    Request r;
    r.target = std::move(target);
    r.host = false;
    r.headers["Host"] = std::move(host);
    return r;
  };
  for (const std::string& host :
       {std::string("evil.example:") + std::to_string(port_), std::string("evil.example"),
        std::string("127.0.0.1:") + std::to_string(port_ + 1), std::string("127.0.0.1"),
        std::string("localhost.evil.example:") + std::to_string(port_)}) {
    expectJsonError(call(naming(host, "/api/bulges")), 403);
    EXPECT_EQ(call(naming(host, "/")).status, 403) << host;
  }
  Request missing;
  missing.target = "/api/bulges";
  missing.host = false;
  expectJsonError(call(missing), 403);
  EXPECT_EQ(call(naming("localhost:" + std::to_string(port_), "/api/bulges")).status, 200);
}

TEST_F(ServerTest, RefusesACrossSiteOrigin) {
  for (const std::string& origin : {std::string("http://evil.example"), std::string("null"),
                                    std::string("http://127.0.0.1:") + std::to_string(port_ + 1),
                                    std::string("https://127.0.0.1:") + std::to_string(port_)}) {
    Request r;
    r.target = "/api/bulges";
    r.headers["Origin"] = origin;
    expectJsonError(call(r), 403);
  }
  // A cross-site delete with the right token is still refused, and writes nothing.
  const std::string before = catalogueText();
  Request del;
  del.method = "DELETE";
  del.target = "/api/bulges/5?confirm=1&version=" + version();
  del.headers["Origin"] = "http://evil.example";
  expectJsonError(call(del), 403);
  EXPECT_EQ(catalogueText(), before);
  Request same;
  same.target = "/api/bulges";
  same.headers["Origin"] = "http://127.0.0.1:" + std::to_string(port_);
  EXPECT_EQ(call(same).status, 200);
  Request fetch_site;
  fetch_site.target = "/api/bulges";
  fetch_site.headers["Sec-Fetch-Site"] = "cross-site";
  expectJsonError(call(fetch_site), 403);
}

// ---------------------------------------------------------------------------
// Reading

TEST_F(ServerTest, ListingIsTheLibrarysShapeWithSkipped) {
  testing::writeText(root_ / "misc_data" / "bulge_types",
                     catalogueText() + "\nbulge: \"Broken\" code: 77\nangle: 0\n0 0 0\n");
  const Reply reply = get("/api/bulges");
  ASSERT_EQ(reply.status, 200) << reply.body;
  const ReadResult read = catalogueOnDisk();
  EXPECT_EQ(reply.body, listingToJson(read.catalogue, read.diagnostics, true));
  const json body = reply.js();
  ASSERT_EQ(body["skipped"].size(), 1u);
  EXPECT_EQ(body["skipped"][0]["bulge"], "Broken");
  EXPECT_GT(body["skipped"][0]["line"].get<int>(), 0);
  EXPECT_EQ(reply.header("x-bulge-version"), version());
  // The load was logged once, and listing again does not log it again.
  const std::size_t lines = readErrlog(root_ / "misc_data" / "errlog").lines.size();
  EXPECT_GT(lines, 0u);
  EXPECT_EQ(get("/api/bulges").status, 200);
  EXPECT_EQ(readErrlog(root_ / "misc_data" / "errlog").lines.size(), lines);
  const Reply errlog = get("/api/errlog");
  ASSERT_EQ(errlog.status, 200);
  ASSERT_FALSE(errlog.js()["lines"].empty());
  bool logged = false;
  const json logged_lines = errlog.js()["lines"];
  for (const json& line : logged_lines) {
    logged |= line.get<std::string>().find("bulge_types:203:1: error") != std::string::npos;
  }
  EXPECT_TRUE(logged) << errlog.body;
  EXPECT_EQ(get("/api/errlog?tail=1").js()["lines"].size(), 1u);
  expectJsonError(get("/api/errlog?tail=x"), 400);
}

TEST_F(ServerTest, GetsOneDefinitionWithItsReferences) {
  const Reply reply = get("/api/bulges/2");
  ASSERT_EQ(reply.status, 200) << reply.body;
  const json body = reply.js();
  EXPECT_EQ(body["definition"], definitionJson(onDisk(2)));
  ASSERT_EQ(body["references"].size(), 1u);
  EXPECT_EQ(body["references"][0]["scene"], "wire/arm.gltf");
  EXPECT_EQ(body["references"][0]["joint"], "shoulder");
  EXPECT_EQ(body["version"], version());
  expectJsonError(get("/api/bulges/999"), 404);
  expectJsonError(get("/api/bulges/abc"), 400);
  expectJsonError(get("/api/bulges/-1"), 400);
  expectJsonError(get("/api/bulges/99999999999"), 400);
}

TEST_F(ServerTest, ReferencesScenesAndDanglingCodes) {
  SceneDocument other = makeDemoArmScene();
  ASSERT_TRUE(assignBulge(other, "elbow", BulgeAttributes{4242, 1.0, 90.0, false, {}}).ok());
  ASSERT_TRUE(saveScene(other, root_ / "wire" / "other.glb").ok());
  testing::writeText(root_ / "wire" / "broken.gltf", "{ not json");
  const json refs = get("/api/refs").js();
  ASSERT_EQ(refs["references"].size(), 2u) << refs.dump();
  EXPECT_EQ(refs["dangling"], json::array({4242}));
  EXPECT_FALSE(refs["diagnostics"].empty());
  const json only = get("/api/refs?code=2").js();
  ASSERT_EQ(only["references"].size(), 1u);
  EXPECT_EQ(only["references"][0]["joint"], "shoulder");
  expectJsonError(get("/api/refs?code=x"), 400);
  const json scenes = get("/api/scenes").js();
  ASSERT_EQ(scenes["scenes"].size(), 3u) << scenes.dump();
  EXPECT_EQ(scenes["scenes"][0]["path"], "wire/arm.gltf");
  EXPECT_EQ(scenes["scenes"][0]["joints"][0]["joint"], "shoulder");
  EXPECT_EQ(scenes["scenes"][0]["joints"][0]["defined"], true);
  EXPECT_EQ(scenes["scenes"][2]["path"], "wire/other.glb");
  EXPECT_EQ(scenes["scenes"][2]["joints"][0]["defined"], false);
}

// ---------------------------------------------------------------------------
// Editing

TEST_F(ServerTest, CreatesAValidDefinitionAndRefusesAnInvalidOne) {
  const std::string v = version();
  Definition d{"Brand New", 0, {Section{0, {{0, 0, 0}, {0.5, 0.5, 0.1}, {1, 1, 0}}}}};
  json body = {{"version", v}, {"definition", definitionJson(d)}};
  body["definition"].erase("code");  // the server picks the next free code
  const Reply created = send("POST", "/api/bulges", body);
  ASSERT_EQ(created.status, 201) << created.body;
  const std::int32_t code = created.js()["definition"]["code"].get<std::int32_t>();
  EXPECT_EQ(code, 12);
  d.code = code;
  EXPECT_EQ(onDisk(code), d);
  EXPECT_TRUE(fs::exists(root_ / "misc_data" / "bulge_types.bak"));
  EXPECT_EQ(created.js()["version"], version());
  EXPECT_NE(version(), v);

  // Each rule the editor names, with the library's message.
  const std::string v2 = version();
  const std::string before = catalogueText();
  const auto refused = [&](const Definition& bad) {
    const Reply reply =
        send("POST", "/api/bulges", {{"version", v2}, {"definition", definitionJson(bad)}});
    expectJsonError(reply, 422);
    EXPECT_EQ(reply.js()["error"], std::string(checkDefinition(bad).message())) << reply.body;
    EXPECT_EQ(catalogueText(), before);
  };
  refused(Definition{"Outside", 100, {Section{0, {{0, 0, 0}, {1.5, 1, 0}}}}});
  refused(Definition{"Decreasing", 101, {Section{0, {{0.6, 0, 0}, {0.4, 1, 0}}}}});
  refused(Definition{"Lonely", 102, {Section{0, {{0, 0, 0}}}}});
  refused(Definition{"No sections", 103, {}});
  refused(Definition{
      "Twice", 104, {Section{0, {{0, 0, 0}, {1, 1, 0}}}, Section{360, {{0, 0, 0}, {1, 1, 0}}}}});
  // A code already used.
  const Reply used =
      send("POST", "/api/bulges",
           {{"version", v2}, {"definition", definitionJson(Definition{"Dup", 5, d.sections})}});
  expectJsonError(used, 422);
  EXPECT_NE(used.js()["error"].get<std::string>().find("Generic"), std::string::npos);
  // Shapes that are not a definition at all.
  expectJsonError(send("POST", "/api/bulges", {{"version", v2}, {"definition", 5}}), 400);
  expectJsonError(send("POST", "/api/bulges", {{"version", v2}, {"definition", {{"name", "x"}}}}),
                  400);
  expectJsonError(send("POST", "/api/bulges", {{"definition", definitionJson(d)}}),
                  400);  // no version
  expectJsonError(
      send("POST", "/api/bulges", {{"version", "garbage"}, {"definition", definitionJson(d)}}),
      400);
  EXPECT_EQ(catalogueText(), before);
}

TEST_F(ServerTest, MalformedBodiesAreRefusedAndTheServerStaysUp) {
  const std::string before = catalogueText();
  for (const std::string& text : {std::string("{"), std::string("[1,2]"), std::string("\"x\""),
                                  std::string("{\"version\": \"none\", \"definition\": {\"name\": "
                                              "\"x\", \"sections\": [{\"angle\": 1e400}]}}"),
                                  std::string("\xff\xfe{}"), std::string(5000, '['),
                                  std::string("{\"a\":") + std::string(100, '{')}) {
    Request r;
    r.method = "POST";
    r.target = "/api/bulges";
    r.body = text;
    const Reply reply = call(r);
    EXPECT_GE(reply.status, 400) << text.substr(0, 40);
    EXPECT_LT(reply.status, 500) << reply.body;
    EXPECT_TRUE(reply.js().contains("error")) << reply.body;
  }
  Request form;
  form.method = "POST";
  form.target = "/api/bulges";
  form.body = "name=x";
  form.content_type = "application/x-www-form-urlencoded";
  expectJsonError(call(form), 415);
  Request empty;
  empty.method = "POST";
  empty.target = "/api/profile";
  expectJsonError(call(empty), 400);
  // Garbage on the wire.
  EXPECT_NE(rawExchange(port_, "NONSENSE\r\n\r\n").status, 200);
  EXPECT_NE(rawExchange(port_, std::string(10000, 'A') + "\r\n\r\n").status, 200);
  rawExchange(port_,
              "POST /api/bulges HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Length: 100\r\n\r\nshort");
  EXPECT_EQ(catalogueText(), before);
  EXPECT_TRUE(alive());
}

TEST_F(ServerTest, OversizedBodiesGet413) {
  Request r;
  r.method = "POST";
  r.target = "/api/check";
  r.body = "{\"pad\":\"" + std::string(kMaxRequestBody + 10, 'x') + "\"}";
  const Reply reply = call(r);
  EXPECT_EQ(reply.status, 413) << reply.body.substr(0, 200);
  EXPECT_TRUE(alive());
  // A body just under the limit is read (and refused for its content).
  r.body = "{\"pad\":\"" + std::string(kMaxRequestBody - 100, 'x') + "\"}";
  expectJsonError(call(r), 400);
  // A Content-Length that claims too much is refused without waiting for the bytes.
  const Reply lying =
      rawExchange(port_, "POST /api/check HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port_) +
                             "\r\nAuthorization: Bearer " + kToken +
                             "\r\nContent-Type: application/json\r\nContent-Length: "
                             "999999999999\r\n\r\n{}");
  EXPECT_EQ(lying.status, 413);
  EXPECT_TRUE(alive());
}

// A body declared over the limit is refused from the head alone: the 413
// comes at once, not at the body deadline (10 s, longer than this client
// waits), and closes the connection, whose unread body would otherwise be
// taken for the next request. A client still sending its body reads its 413,
// and is not reset while it sends: the gate reads and drops the rest.
TEST_F(ServerTest, ABodyDeclaredOverTheLimitIsRefusedAtOnce) {
  const std::string head = "POST /api/check HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port_) +
                           "\r\nAuthorization: Bearer " + kToken +
                           "\r\nContent-Type: application/json\r\nContent-Length: ";
  const Reply lying = rawExchange(port_, head + "999999999999\r\n\r\n{}", 5);
  EXPECT_EQ(lying.status, 413);
  EXPECT_EQ(lying.header("connection"), "close");
  EXPECT_NE(lying.body.find("larger than"), std::string::npos) << lying.body;
  // More than the kernel's buffers on both sides hold, so that closing at once
  // would reset the client while it is still sending.
  const std::string body(16 * kMaxRequestBody, 'x');
  const std::string raw = head + std::to_string(body.size()) + "\r\n\r\n" + body;
  const Reply sending = rawExchange(port_, raw, 5);
  EXPECT_EQ(sending.status, 413);
  EXPECT_EQ(sending.header("connection"), "close");
  EXPECT_EQ(sending.sent, raw.size());
  EXPECT_TRUE(alive());
}

// A chunked body has no length to check before it is read, and httplib would
// read it whole (docs/serve.md, "A body must state its length"): 411, before
// any of it is read, and the client is not reset while it still sends.
TEST_F(ServerTest, AChunkedBodyIsRefusedUnread) {
  const std::string head =
      "POST /api/check HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port_) +
      "\r\nAuthorization: Bearer " + kToken +
      "\r\nContent-Type: application/json\r\nTransfer-Encoding: chunked\r\n\r\n";
  // 16 MB in chunks of 0x10000 bytes: more than the kernel's buffers hold.
  const std::string chunk = "10000\r\n" + std::string(0x10000, 'x') + "\r\n";
  std::string raw = head;
  for (int i = 0; i < 256; ++i) raw += chunk;
  raw += "0\r\n\r\n";
  const Reply refused = rawExchange(port_, raw, 5);
  EXPECT_EQ(refused.status, 411) << refused.body;
  EXPECT_EQ(refused.header("connection"), "close");
  EXPECT_NE(refused.body.find("Content-Length"), std::string::npos) << refused.body;
  EXPECT_EQ(refused.sent, raw.size());
  EXPECT_TRUE(alive());
}

// A loaded machine may stop this process and continue it (SIGSTOP, then
// SIGCONT) while a client waits for its reply; the client must go on waiting.
// OversizedBodiesGet413 once saw no reply so: rawExchange took the EINTR of
// its recv() for the server closing.
TEST_F(ServerTest, AClientStoppedAndContinuedStillGetsItsReply) {
  const pid_t parent = ::getpid();
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // Only async-signal-safe calls in the child of a threaded process.
    timespec pause{1, 0};
    ::nanosleep(&pause, nullptr);
    ::kill(parent, SIGSTOP);
    pause = {0, 200'000'000};
    ::nanosleep(&pause, nullptr);
    ::kill(parent, SIGCONT);
    ::_exit(0);
  }
  // A head without its blank line: the gate answers 408 at its 5 s deadline,
  // long after the stop and the continue.
  const Reply reply = rawExchange(
      port_, "GET /api/version HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port_) + "\r\n");
  int child_status = 0;
  ASSERT_EQ(::waitpid(child, &child_status, 0), child);
  EXPECT_EQ(reply.status, 408) << reply.body;
  EXPECT_TRUE(alive());
}

TEST_F(ServerTest, PathTraversalIsRefused) {
  const std::string secret = catalogueText();
  for (const std::string& target :
       {std::string("/../misc_data/bulge_types"), std::string("/%2e%2e/misc_data/bulge_types"),
        std::string("/..%2fmisc_data%2fbulge_types"), std::string("/vendor/../index.html"),
        std::string("/./index.html"), std::string("/%2e%2e/%2e%2e/%2e%2e/etc/passwd"),
        std::string("//etc/passwd"), std::string("/..\\..\\etc\\passwd"),
        std::string("/misc_data/bulge_types"), std::string("/wire/arm.gltf"),
        std::string("/index.html%00.js"), std::string("/vendor/%2e%2e/%2e%2e/CMakeLists.txt")}) {
    const Reply reply = get(target);
    EXPECT_TRUE(reply.status == 400 || reply.status == 404) << target << " -> " << reply.status;
    EXPECT_EQ(reply.body.find("bulge:"), std::string::npos) << target;
    EXPECT_EQ(reply.body.find("root:"), std::string::npos) << target;
    EXPECT_EQ(reply.body.find("cmake_minimum_required"), std::string::npos) << target;
  }
  EXPECT_TRUE(alive());
}

TEST_F(ServerTest, UpdatingAReferencedDefinitionNeedsConfirmation) {
  Definition biceps = onDisk(2);
  biceps.sections[0].keypoints[2].y = 0.2;
  const std::string v = version();
  const std::string before = catalogueText();
  const Reply ask =
      send("PUT", "/api/bulges/2", {{"version", v}, {"definition", definitionJson(biceps)}});
  expectJsonError(ask, 428);
  EXPECT_EQ(ask.js()["confirm_required"], true);
  ASSERT_EQ(ask.js()["references"].size(), 1u);
  EXPECT_EQ(ask.js()["references"][0]["scene"], "wire/arm.gltf");
  EXPECT_EQ(ask.js()["references"][0]["joint"], "shoulder");
  EXPECT_NE(ask.js()["error"].get<std::string>().find("arm.gltf"), std::string::npos);
  EXPECT_EQ(catalogueText(), before);
  const Reply done =
      send("PUT", "/api/bulges/2",
           {{"version", v}, {"definition", definitionJson(biceps)}, {"confirm", true}});
  ASSERT_EQ(done.status, 200) << done.body;
  EXPECT_EQ(onDisk(2), biceps);
  EXPECT_EQ(testing::readText(root_ / "misc_data" / "bulge_types.bak"), before);
  // An unreferenced one needs no confirmation; the same definition writes nothing.
  Definition generic = onDisk(5);
  generic.sections[0].keypoints[1].x = 0.45;
  EXPECT_EQ(send("PUT", "/api/bulges/5",
                 {{"version", version()}, {"definition", definitionJson(generic)}})
                .status,
            200);
  EXPECT_EQ(onDisk(5), generic);
  const Reply same = send("PUT", "/api/bulges/5",
                          {{"version", version()}, {"definition", definitionJson(generic)}});
  EXPECT_EQ(same.js()["unchanged"], true);
  // Invalid, a different code, a missing one.
  Definition bad = generic;
  bad.sections[0].keypoints[0].p = -0.5;
  const Reply invalid =
      send("PUT", "/api/bulges/5", {{"version", version()}, {"definition", definitionJson(bad)}});
  expectJsonError(invalid, 422);
  EXPECT_EQ(invalid.js()["error"], std::string(checkDefinition(bad).message()));
  expectJsonError(send("PUT", "/api/bulges/6",
                       {{"version", version()}, {"definition", definitionJson(generic)}}),
                  400);
  Definition ghost = generic;
  ghost.code = 900;
  expectJsonError(send("PUT", "/api/bulges/900",
                       {{"version", version()}, {"definition", definitionJson(ghost)}}),
                  404);
}

TEST_F(ServerTest, RenamesAndRecodesWithTheScenes) {
  // A scene references code 2: as `bulge rename` asks, the rename waits for a confirmation.
  const Reply ask_rename =
      send("POST", "/api/bulges/2/rename", {{"version", version()}, {"name", "Big Biceps"}});
  expectJsonError(ask_rename, 428);
  EXPECT_EQ(ask_rename.js()["references"].size(), 1u);
  EXPECT_EQ(onDisk(2).name, "Biceps");
  const Reply renamed = send("POST", "/api/bulges/2/rename",
                             {{"version", version()}, {"name", "Big Biceps"}, {"confirm", true}});
  ASSERT_EQ(renamed.status, 200) << renamed.body;
  EXPECT_EQ(onDisk(2).name, "Big Biceps");
  const Reply bad_name =
      send("POST", "/api/bulges/2/rename", {{"version", version()}, {"name", "a \"quote\""}});
  expectJsonError(bad_name, 422);
  EXPECT_EQ(bad_name.js()["error"], std::string(checkName("a \"quote\"").message()));
  expectJsonError(send("POST", "/api/bulges/2/rename", {{"version", version()}, {"name", ""}}),
                  422);
  expectJsonError(send("POST", "/api/bulges/2/rename", {{"version", version()}}), 400);

  expectJsonError(send("POST", "/api/bulges/2/recode", {{"version", version()}, {"code", 5}}), 422);
  expectJsonError(send("POST", "/api/bulges/2/recode", {{"version", version()}, {"code", -3}}),
                  422);
  const Reply ask = send("POST", "/api/bulges/2/recode", {{"version", version()}, {"code", 42}});
  expectJsonError(ask, 428);
  EXPECT_EQ(ask.js()["references"].size(), 1u);
  const Reply done = send("POST", "/api/bulges/2/recode",
                          {{"version", version()}, {"code", 42}, {"confirm", true}});
  ASSERT_EQ(done.status, 200) << done.body;
  EXPECT_EQ(done.js()["scenes_updated"].size(), 1u);
  EXPECT_EQ(onDisk(42).name, "Big Biceps");
  const ReferenceScan scan = scanReferences(root_ / "wire");
  ASSERT_EQ(scan.references.size(), 1u);
  EXPECT_EQ(scan.references[0].code, 42);
  // An unreferenced recode needs no confirmation.
  EXPECT_EQ(send("POST", "/api/bulges/7/recode", {{"version", version()}, {"code", 70}}).status,
            200);
  EXPECT_EQ(onDisk(70).name, "Thigh");
}

// ---------------------------------------------------------------------------
// Edits through the library's one edit path (docs/editing.md): only the
// edited definition's lines change, skipped codes are reserved, and the CLI
// and the API make the same file.

namespace hand_made = testing::hand_made;

class HandMadeServerTest : public ServerTest {
 protected:
  void SetUp() override {
    ServerTest::SetUp();
    resetCatalogue();
  }
  void resetCatalogue() {
    testing::writeText(root_ / "misc_data" / "bulge_types", hand_made::file());
  }
  // A definition as the browser's New sends it: no code.
  static json newDefinition(const std::string& name) {
    json definition = definitionJson(Definition{name, 0, flatSections()});
    definition.erase("code");
    return definition;
  }
  static std::string expected(const std::string& a, const std::string& b, const std::string& c) {
    using namespace hand_made;
    return a + kGapA + b + kGapB + kBroken + kGapBroken + c + kEnd;
  }
};

TEST_F(HandMadeServerTest, EveryRouteRewritesOnlyTheDefinitionItEdits) {
  using namespace hand_made;
  // New, next to the skipped definition that holds 12: code 13, at the end.
  const Reply created =
      send("POST", "/api/bulges", {{"version", version()}, {"definition", newDefinition("D")}});
  ASSERT_EQ(created.status, 201) << created.body;
  EXPECT_EQ(created.js()["definition"]["code"], 13);
  EXPECT_EQ(created.js()["warnings"], json::array());
  EXPECT_EQ(catalogueText(), file() + kEnd + kFlatD + kEnd);

  resetCatalogue();
  Definition c = *findDefinition(readCatalogue(file()).catalogue, 3);
  c.sections[1].keypoints[1].y = 0.5;
  const Reply updated =
      send("PUT", "/api/bulges/3", {{"version", version()}, {"definition", definitionJson(c)}});
  ASSERT_EQ(updated.status, 200) << updated.body;
  EXPECT_EQ(catalogueText(), expected(kA, kB,
                                      "bulge: \"C\" code: 3\r\nangle: 0\r\n"
                                      "0.000000 0.000000 0.000000\r\n1.000000 1.000000 0.000000\r\n"
                                      "\r\nangle: 90\r\n"
                                      "0.000000 0.000000 0.000000\r\n1.000000 1.000000 0.500000"));

  resetCatalogue();
  // Code 2 is referenced by the fixture's scene: confirmed, as `bulge rename --yes`.
  const Reply renamed = send("POST", "/api/bulges/2/rename",
                             {{"version", version()}, {"name", "A"}, {"confirm", true}});
  ASSERT_EQ(renamed.status, 200) << renamed.body;
  // The warning of `bulge rename`.
  EXPECT_EQ(renamed.js()["warnings"], json::array({"another bulge is also named \"A\" (code 1)"}));
  EXPECT_EQ(catalogueText(), expected(kA,
                                      "bulge: \"A\" code: 2\r\nangle: 0\r\n"
                                      "0.000000 0.000000 0.000000\r\n1.000000 1.000000 0.250000",
                                      kC));

  resetCatalogue();
  const Reply recoded =
      send("POST", "/api/bulges/3/recode", {{"version", version()}, {"code", 30}});
  ASSERT_EQ(recoded.status, 200) << recoded.body;
  EXPECT_EQ(catalogueText(), expected(kA, kB,
                                      "bulge: \"C\" code: 30\r\nangle: 0\r\n"
                                      "0.000000 0.000000 0.000000\r\n1.000000 1.000000 0.000000\r\n"
                                      "\r\nangle: 90\r\n"
                                      "0.000000 0.000000 0.000000\r\n1.000000 1.000000 0.100000"));

  // A, B, broken, C: deleting A writes B, broken, C, each as it was.
  resetCatalogue();
  const Reply deleted = send("DELETE", "/api/bulges/1", {{"version", version()}});
  ASSERT_EQ(deleted.status, 200) << deleted.body;
  EXPECT_EQ(catalogueText(), kB + kGapB + kBroken + kGapBroken + kC + kEnd);
}

TEST_F(HandMadeServerTest, ASkippedDefinitionsCodeIsNeverHandedOut) {
  const std::string before = catalogueText();
  const Reply recode = send("POST", "/api/bulges/3/recode", {{"version", version()}, {"code", 12}});
  expectJsonError(recode, 422);
  EXPECT_NE(recode.js()["error"].get<std::string>().find("\"Broken\" at line 13"),
            std::string::npos)
      << recode.body;
  const Reply taken = send("POST", "/api/bulges",
                           {{"version", version()},
                            {"definition", definitionJson(Definition{"T", 12, flatSections()})}});
  expectJsonError(taken, 422);
  EXPECT_EQ(catalogueText(), before);
  // A duplicate name is made, with the warning `bulge add` gives.
  const Reply twin =
      send("POST", "/api/bulges", {{"version", version()}, {"definition", newDefinition("B")}});
  ASSERT_EQ(twin.status, 201) << twin.body;
  EXPECT_EQ(twin.js()["definition"]["code"], 13);
  EXPECT_EQ(twin.js()["warnings"], json::array({"another bulge is also named \"B\" (code 2)"}));
}

TEST_F(HandMadeServerTest, TheCliAndTheApiMakeTheSameFile) {
  // The same project, edited by `bulge` in a copy of it.
  const fs::path cli = root_.string() + "_cli";
  fs::remove_all(cli);
  fs::copy(root_, cli, fs::copy_options::recursive);
  const std::string bulge = std::string(BULGE_EXECUTABLE) + " ";
  const std::string project = " --project '" + cli.string() + "' --yes";
  for (const std::string& command :
       {std::string("add D"), std::string("rename 2 Bee"),
        std::string("section 3 --angle 90 --keypoints '0 0 0; 1 1 .5'"),
        std::string("keypoint 1 --angle 0 --set 1 '0.5 0.5 0.2'"), std::string("recode 1 21"),
        std::string("rm 21")}) {
    const testing::CommandResult run = testing::runCommand(bulge + command + project);
    ASSERT_EQ(run.exit_code, 0) << command << ": " << run.err;
  }

  const auto ok = [](const Reply& reply) { EXPECT_LT(reply.status, 300) << reply.body; };
  ok(send("POST", "/api/bulges", {{"version", version()}, {"definition", newDefinition("D")}}));
  ok(send("POST", "/api/bulges/2/rename",
          {{"version", version()}, {"name", "Bee"}, {"confirm", true}}));
  Definition c = onDisk(3);
  c.sections[1].keypoints = {{0, 0, 0}, {1, 1, 0.5}};
  ok(send("PUT", "/api/bulges/3", {{"version", version()}, {"definition", definitionJson(c)}}));
  Definition a = onDisk(1);
  a.sections[0].keypoints[1] = {0.5, 0.5, 0.2};
  ok(send("PUT", "/api/bulges/1", {{"version", version()}, {"definition", definitionJson(a)}}));
  ok(send("POST", "/api/bulges/1/recode", {{"version", version()}, {"code", 21}}));
  ok(send("DELETE", "/api/bulges/21", {{"version", version()}}));

  const std::string by_cli = testing::readText(cli / "misc_data" / "bulge_types");
  EXPECT_EQ(catalogueText(), by_cli);
  // And both are the hand-made file with the edits, nothing else.
  using namespace hand_made;
  const std::string bee =
      "bulge: \"Bee\" code: 2\r\nangle: 0\r\n"
      "0.000000 0.000000 0.000000\r\n1.000000 1.000000 0.250000";
  const std::string c_edited =
      "bulge: \"C\" code: 3\r\nangle: 0\r\n"
      "0.000000 0.000000 0.000000\r\n1.000000 1.000000 0.000000\r\n"
      "\r\nangle: 90\r\n"
      "0.000000 0.000000 0.000000\r\n1.000000 1.000000 0.500000";
  EXPECT_EQ(by_cli, bee + kGapB + kBroken + kGapBroken + c_edited + kEnd + kEnd + kFlatD + kEnd);
  fs::remove_all(cli);
}

TEST_F(ServerTest, DeletingAReferencedDefinitionNeedsConfirmation) {
  const std::string before = catalogueText();
  Request ask;
  ask.method = "DELETE";
  ask.target = "/api/bulges/2?version=" + version();
  const Reply refused = call(ask);
  expectJsonError(refused, 428);
  EXPECT_EQ(refused.js()["references"][0]["scene"], "wire/arm.gltf");
  EXPECT_EQ(catalogueText(), before);
  ask.target += "&confirm=true";
  const Reply done = call(ask);
  ASSERT_EQ(done.status, 200) << done.body;
  EXPECT_EQ(findDefinition(catalogueOnDisk().catalogue, 2), nullptr);
  EXPECT_EQ(get("/api/refs").js()["dangling"], json::array({2}));
  // With a JSON body, unreferenced: no confirmation needed.
  const Reply generic = send("DELETE", "/api/bulges/5", {{"version", version()}});
  ASSERT_EQ(generic.status, 200) << generic.body;
  EXPECT_EQ(findDefinition(catalogueOnDisk().catalogue, 5), nullptr);
  expectJsonError(send("DELETE", "/api/bulges/5", {{"version", version()}}), 404);
  Request no_version;
  no_version.method = "DELETE";
  no_version.target = "/api/bulges/1";
  expectJsonError(call(no_version), 400);
}

TEST_F(ServerTest, AStaleSaveIsRefusedAndNothingIsLost) {
  const std::string v = version();
  // Someone edits the file behind the page's back.
  const std::string theirs =
      catalogueText() + "\nbulge: \"Theirs\" code: 500\nangle: 0\n0 0 0\n1 1 0\n";
  testing::writeText(root_ / "misc_data" / "bulge_types", theirs);
  Definition generic = onDisk(5);
  generic.sections[0].keypoints[1].y = 0.3;
  const Reply stale =
      send("PUT", "/api/bulges/5", {{"version", v}, {"definition", definitionJson(generic)}});
  expectJsonError(stale, 409);
  EXPECT_EQ(stale.js()["stale"], true);
  EXPECT_NE(stale.js()["error"].get<std::string>().find("changed"), std::string::npos);
  EXPECT_EQ(catalogueText(), theirs);
  // The page reloads (a new version) and saves again: both edits are kept.
  const std::string fresh = stale.js()["version"].get<std::string>();
  EXPECT_EQ(fresh, version());
  const Reply again =
      send("PUT", "/api/bulges/5", {{"version", fresh}, {"definition", definitionJson(generic)}});
  ASSERT_EQ(again.status, 200) << again.body;
  EXPECT_EQ(onDisk(5), generic);
  EXPECT_NE(findDefinition(catalogueOnDisk().catalogue, 500), nullptr);
  // Stale rename, recode, delete and create are refused the same way.
  expectJsonError(send("POST", "/api/bulges/5/rename", {{"version", v}, {"name", "x"}}), 409);
  expectJsonError(send("POST", "/api/bulges/5/recode", {{"version", v}, {"code", 600}}), 409);
  expectJsonError(send("DELETE", "/api/bulges/5", {{"version", v}}), 409);
  expectJsonError(send("POST", "/api/bulges",
                       {{"version", v},
                        {"definition", definitionJson(Definition{"N", 700, generic.sections})}}),
                  409);
}

TEST_F(ServerTest, ConcurrentSavesNeverLoseAnEdit) {
  const std::string v = version();
  Definition a = onDisk(1);
  a.sections[0].keypoints[2].y = 0.11;
  Definition b = onDisk(3);
  b.sections[0].keypoints[1].x = 0.9;
  std::atomic<int> go{0};
  Reply ra, rb;
  std::thread ta([&] {
    go++;
    while (go < 2) std::this_thread::yield();
    ra = send("PUT", "/api/bulges/1", {{"version", v}, {"definition", definitionJson(a)}});
  });
  std::thread tb([&] {
    go++;
    while (go < 2) std::this_thread::yield();
    rb = send("PUT", "/api/bulges/3", {{"version", v}, {"definition", definitionJson(b)}});
  });
  ta.join();
  tb.join();
  // Both were made on the same version: one wins, the other is told it is stale.
  ASSERT_TRUE((ra.status == 200 && rb.status == 409) || (ra.status == 409 && rb.status == 200))
      << ra.status << " " << rb.status;
  const ReadResult after = catalogueOnDisk();
  if (ra.status == 200) {
    EXPECT_EQ(*findDefinition(after.catalogue, 1), a);
  } else {
    EXPECT_EQ(*findDefinition(after.catalogue, 3), b);
  }

  // Many writers that reload on 409 and retry: every edit lands.
  constexpr int kWriters = 6;
  std::vector<std::thread> writers;
  std::vector<int> saved(kWriters, 0);
  for (int w = 0; w < kWriters; ++w) {
    writers.emplace_back([&, w] {
      for (int attempt = 0; attempt < 200; ++attempt) {
        const std::string mine = version();
        Definition d{"Writer " + std::to_string(w), 1000 + w, {Section{0, {{0, 0, 0}, {1, 1, 0}}}}};
        const Reply r =
            send("POST", "/api/bulges", {{"version", mine}, {"definition", definitionJson(d)}});
        if (r.status == 201) {
          saved[w] = 1;
          return;
        }
        if (r.status != 409) return;
      }
    });
  }
  for (std::thread& t : writers) t.join();
  const ReadResult final_read = catalogueOnDisk();
  for (int w = 0; w < kWriters; ++w) {
    EXPECT_EQ(saved[w], 1) << "writer " << w;
    EXPECT_NE(findDefinition(final_read.catalogue, 1000 + w), nullptr) << "writer " << w;
  }
  EXPECT_NE(findDefinition(final_read.catalogue, ra.status == 200 ? 1 : 3), nullptr);
  EXPECT_TRUE(final_read.ok());
  EXPECT_TRUE(alive());
}

// ---------------------------------------------------------------------------
// Editor helpers: rules, profile, preview

TEST_F(ServerTest, CheckSaysWhichRule) {
  Definition d{
      "Edit",
      5,
      {Section{0, {{0, 0, 0}, {0.7, 0.5, 0.1}, {0.6, 1, 0}}}, Section{90, {{0, 0, 0}, {1, 1, 0}}}}};
  const json reply =
      send("POST", "/api/check", {{"definition", definitionJson(d)}, {"original_code", 5}}).js();
  EXPECT_EQ(reply["ok"], false);
  EXPECT_EQ(reply["error"], std::string(checkDefinition(d).message()));
  EXPECT_EQ(reply["sections"][0]["error"], std::string(checkSection(d.sections[0]).message()));
  EXPECT_TRUE(reply["sections"][1]["error"].is_null());
  d.sections[0].keypoints[2].p = 1;
  const json fine =
      send("POST", "/api/check", {{"definition", definitionJson(d)}, {"original_code", 5}}).js();
  EXPECT_EQ(fine["ok"], true) << fine.dump();
  const json taken = send("POST", "/api/check", {{"definition", definitionJson(d)}}).js();
  EXPECT_EQ(taken["ok"], false);
  EXPECT_NE(taken["error"].get<std::string>().find("Generic"), std::string::npos);
}

TEST_F(ServerTest, ProfileIsTheLibrarysCurveThroughTheXIcons) {
  const Section section{0, {{0, 0, 0.01}, {0.3, 0.25, 0.08}, {0.6, 0.62, 0.03}, {1, 1, 0}}};
  const json body = {
      {"section",
       {{"angle", 0},
        {"keypoints", {{0, 0, 0.01}, {0.3, 0.25, 0.08}, {0.6, 0.62, 0.03}, {1, 1, 0}}}}},
      {"samples", 33}};
  const Reply reply = send("POST", "/api/profile", body);
  ASSERT_EQ(reply.status, 200) << reply.body;
  const json points = reply.js()["points"];
  EXPECT_TRUE(reply.js()["error"].is_null());
  EXPECT_GE(points.size(), 33u);
  const SectionProfile profile = compileSection(section);
  for (const json& point : points) {
    const double p = point[0].get<double>();
    const ShapeSample s = sampleSection(profile, p);
    EXPECT_DOUBLE_EQ(point[1].get<double>(), p + s.along);
    EXPECT_DOUBLE_EQ(point[2].get<double>(), s.out);
  }
  // It passes through every X icon.
  for (const Keypoint& k : section.keypoints) {
    bool found = false;
    for (const json& point : points) {
      if (point[0].get<double>() == k.p) {
        EXPECT_NEAR(point[1].get<double>(), k.x, 1e-12);
        EXPECT_NEAR(point[2].get<double>(), k.y, 1e-12);
        found = true;
      }
    }
    EXPECT_TRUE(found) << k.p;
  }
  // An invalid section is still drawn, with the rule it breaks.
  const json bad =
      send("POST", "/api/profile", {{"section", {{"angle", 0}, {"keypoints", {{0.5, 0, 0}}}}}})
          .js();
  EXPECT_EQ(bad["error"], std::string(checkSection(Section{0, {{0.5, 0, 0}}}).message()));
  expectJsonError(
      send("POST", "/api/profile", {{"section", {{"angle", 0}, {"keypoints", {{0, 0}}}}}}), 400);
  expectJsonError(send("POST", "/api/profile", {{"section", 3}}), 400);
  expectJsonError(
      send("POST", "/api/profile",
           {{"section", {{"angle", 0}, {"keypoints", json::array()}}}, {"samples", 1e9}}),
      400);
}

std::vector<float> floats(const std::string& body) {
  std::vector<float> out(body.size() / sizeof(float));
  std::memcpy(out.data(), body.data(), out.size() * sizeof(float));
  return out;
}

double maxDifference(const std::vector<float>& a, const std::vector<float>& b) {
  double most = 0;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    most = std::max(most, std::fabs(double(a[i]) - b[i]));
  return most;
}

TEST_F(ServerTest, PreviewDeformsTheReferencingSceneAndFollowsAKeypoint) {
  const Reply setup = get("/api/preview/setup?code=2");
  ASSERT_EQ(setup.status, 200) << setup.body.substr(0, 300);
  const json info = setup.js();
  EXPECT_EQ(info["source"], "scene");
  EXPECT_EQ(info["scene"], "wire/arm.gltf");
  EXPECT_EQ(info["joints"][0]["joint"], "shoulder");
  EXPECT_EQ(info["bulge_angle"], 90.0);
  const std::size_t vertices = info["vertex_count"].get<std::size_t>();
  ASSERT_GT(vertices, 100u);
  EXPECT_EQ(info["indices"].size(), info["triangle_count"].get<std::size_t>() * 3);
  // The bone the page draws: the shoulder and its first child (the elbow), apart.
  ASSERT_EQ(info["bones"].size(), 1u);
  EXPECT_EQ(info["bones"][0]["joint"], "shoulder");
  ASSERT_EQ(info["bones"][0]["inverse_bind"].size(), 16u);
  ASSERT_EQ(info["bones"][0]["child_inverse_bind"].size(), 16u);
  EXPECT_NE(info["bones"][0]["inverse_bind"], info["bones"][0]["child_inverse_bind"]);

  Definition biceps = onDisk(2);
  const auto preview = [&](const Definition& d, double bend) {
    const Reply r = send("POST", "/api/preview",
                         {{"code", 2}, {"definition", definitionJson(d)}, {"bend", bend}});
    EXPECT_EQ(r.status, 200) << r.body.substr(0, 300);
    EXPECT_EQ(r.header("content-type"), "application/octet-stream");
    EXPECT_NE(r.header("server-timing").find("frame;dur="), std::string::npos);
    return floats(r.body);
  };
  const std::vector<float> rest = preview(biceps, 0);
  ASSERT_EQ(rest.size(), vertices * 3);
  const std::vector<float> bent = preview(biceps, 90);
  EXPECT_GT(maxDifference(rest, bent), 1e-3);
  // Moving one X icon outward changes the bent positions.
  Definition edited = biceps;
  edited.sections[0].keypoints[2].y = 0.3;
  const std::vector<float> moved = preview(edited, 90);
  EXPECT_GT(maxDifference(bent, moved), 1e-3);
  // The same definition again is the same positions (the cached binding).
  EXPECT_EQ(preview(edited, 90), moved);
  // JSON form.
  const json as_json =
      send("POST", "/api/preview",
           {{"code", 2}, {"definition", definitionJson(edited)}, {"bend", 90}, {"format", "json"}})
          .js();
  ASSERT_EQ(as_json["positions"].size(), vertices * 3);
  EXPECT_FLOAT_EQ(as_json["positions"][7].get<float>(), moved[7]);
  EXPECT_NEAR(as_json["amounts"][0].get<double>(), 1.0, 1e-6);
  // Bad requests.
  expectJsonError(send("POST", "/api/preview",
                       {{"code", 2}, {"definition", definitionJson(edited)}, {"bend", 500}}),
                  400);
  expectJsonError(send("POST", "/api/preview", {{"code", 2}, {"definition", 1}}), 400);
  expectJsonError(send("POST", "/api/preview",
                       {{"code", 2}, {"definition", definitionJson(edited)}, {"format", "png"}}),
                  400);
  expectJsonError(get("/api/preview/setup"), 400);
  expectJsonError(get("/api/preview/setup?code=2&scene=wire/none.gltf"), 404);
}

TEST_F(ServerTest, PreviewFallsBackToTheDemoArm) {
  const json info = get("/api/preview/setup?code=5").js();
  EXPECT_EQ(info["source"], "demo");
  ASSERT_EQ(info["bones"].size(), 1u);
  EXPECT_EQ(info["bones"][0]["joint"], "shoulder");
  EXPECT_EQ(info["scene"], std::string(kDemoArmName));
  EXPECT_EQ(info["joints"][0]["joint"], "shoulder");
  const Definition generic = onDisk(5);
  const Reply a = send("POST", "/api/preview",
                       {{"code", 5}, {"definition", definitionJson(generic)}, {"bend", 0}});
  const Reply b = send("POST", "/api/preview",
                       {{"code", 5}, {"definition", definitionJson(generic)}, {"bend", 60}});
  ASSERT_EQ(a.status, 200);
  ASSERT_EQ(b.status, 200);
  EXPECT_EQ(a.body.size(), info["vertex_count"].get<std::size_t>() * 12);
  EXPECT_GT(maxDifference(floats(a.body), floats(b.body)), 1e-3);
  // A definition being created (no code on disk yet) previews too.
  Definition fresh = generic;
  fresh.code = 4000;
  EXPECT_EQ(
      send("POST", "/api/preview", {{"definition", definitionJson(fresh)}, {"bend", 45}}).status,
      200);
}

// The editor's budget (docs/serve.md, "The API", POST /api/preview): one keypoint moved at 100k
// vertices. Timed figures belong to benchmarks, so this records the time and checks only that the
// binding is reused and redone when it must be.
TEST(PreviewEngine, RebindsOnlyWhenTheDefinitionChanges) {
  const PreviewMesh subject = testing::previewCylinder();
  PreviewEngine engine({subject}, 2);
  ASSERT_EQ(engine.vertexCount(), std::size_t(testing::kCylinderAround * testing::kCylinderAlong));
  Definition d{"Cyl", 9, {Section{0, {{0, 0, 0}, {0.5, 0.5, 0.2}, {1, 1, 0}}}}};
  const PreviewEngine::Frame first = engine.compute(d, 90);
  ASSERT_TRUE(first.ok()) << first.diagnostics.at(0).message;
  ASSERT_EQ(first.positions.size(), engine.vertexCount() * 3);
  EXPECT_TRUE(first.rebound) << "the first call binds";
  const PreviewEngine::Frame bend_only = engine.compute(d, 45);
  EXPECT_EQ(bend_only.bind_ms, 0.0) << "the bend alone must not rebind";
  EXPECT_FALSE(bend_only.rebound);
  d.sections[0].keypoints[1].y = 0.25;
  const PreviewEngine::Frame moved = engine.compute(d, 90);
  ASSERT_TRUE(moved.ok());
  EXPECT_GT(moved.bind_ms, 0.0);
  EXPECT_TRUE(moved.rebound);
  EXPECT_GT(maxDifference(first.positions, moved.positions), 1e-3);
  ::testing::Test::RecordProperty("keypoint_moved_ms",
                                  std::to_string(moved.bind_ms + moved.frame_ms));
  std::printf("preview, 100k vertices, one keypoint moved: bind %.2f ms + frame %.2f ms\n",
              moved.bind_ms, moved.frame_ms);
  EXPECT_FALSE(engine.compute(d, std::nan("")).ok());
}

TEST_F(ServerTest, StillUpAfterEverything) {
  // Clients that send half a request, a TLS hello, or nothing, and hang up.
  std::vector<std::thread> probes;
  for (int i = 0; i < 4; ++i) {
    probes.emplace_back([this] {
      rawExchange(
          port_,
          "GET /api/bulges HTTP/1.1\r\nHost: 127.0.0.1:" + std::to_string(port_) + "\r\n\r\n", 1);
      rawExchange(port_, "\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03", 1);
      rawExchange(port_, "", 1);
    });
  }
  for (std::thread& t : probes) t.join();
  EXPECT_TRUE(alive());
  server_->stop();
  EXPECT_EQ(get("/api/version").status, 0) << "stopped means stopped";
  server_.reset();
}

}  // namespace
}  // namespace bulgekit
