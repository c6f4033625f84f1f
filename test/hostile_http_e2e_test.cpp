// Hostile HTTP (issue 9) against a real fogrigd over raw sockets: a daemon on the virtual rig
// (`fogrig sim`) with bearer tokens, a static directory (a secret file planted beside it), a
// 3 s read timeout, a failure limit of 5 tokens per 3 s, and one completed run in its database.
// One TEST per class of attack; each counts the requests it sent and prints one line
//   hostile http: <class>: <n> requests, statuses {...}, server ok
// and every response of every class is checked for leaks (a token, a token's SHA-256, a path of
// the test's directory — database, config, secret — the secret's content, a stack trace).
// Requests that must not be affected by the brute-force lockout come from 127.0.0.1; the brute
// force comes from 127.0.0.3 and the slowloris from 127.0.0.2 (Linux routes all of 127/8 to lo).
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sqlite3.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <thread>

#include "core/sha256.hpp"
#include "test/child_process.hpp"
#include "web/auth.hpp"
#include "web/client.hpp"

namespace fogrig {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

constexpr const char* kSecret = "HOSTILE-SECRET-4f1d0c";
constexpr int kReadTimeoutMs = 3000;
constexpr int kMaxFailures = 5;
constexpr int kFailureWindowS = 3;
constexpr int kPerAddressCap = 128;  // web::ServerOptions' default

// A TCP connection to 127.0.0.1:port from `source` (a loopback address).
int connect_from(const std::string& source, std::uint16_t port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  sockaddr_in src{};
  src.sin_family = AF_INET;
  ::inet_pton(AF_INET, source.c_str(), &src.sin_addr);
  sockaddr_in dst{};
  dst.sin_family = AF_INET;
  dst.sin_port = htons(port);
  ::inet_pton(AF_INET, "127.0.0.1", &dst.sin_addr);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&src), sizeof src) != 0 ||
      ::connect(fd, reinterpret_cast<sockaddr*>(&dst), sizeof dst) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// Sends what it can of `bytes` (the server may close early: a 413 while the body still comes).
void send_all(int fd, std::string_view bytes) {
  while (!bytes.empty()) {
    const auto n = ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL);
    if (n <= 0) return;
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
}

// Reads until the peer closes or `limit` passes; `closed` tells which.
std::string read_until_close(int fd, std::chrono::milliseconds limit, bool* closed = nullptr) {
  std::string out;
  const auto end = Clock::now() + limit;
  char buf[65536];
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()).count();
    if (left <= 0) break;
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, static_cast<int>(left)) <= 0) break;
    const auto n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) {
      if (closed) *closed = true;
      return out;
    }
    out.append(buf, static_cast<std::size_t>(n));
  }
  if (closed) *closed = false;
  return out;
}

struct RawResponse {
  int status = 0;  // 0: no response
  std::string head, body;
  bool closed = false;  // the server closed the connection after it
  std::string header(const std::string& name) const {
    std::string h = head, n = "\r\n" + name + ":";
    for (auto& c : h) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    for (auto& c : n) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    const auto p = h.find(n);
    if (p == std::string::npos) return {};
    auto v = head.substr(p + n.size(), head.find("\r\n", p + 2) - p - n.size());
    while (!v.empty() && v.front() == ' ') v.erase(v.begin());
    return v;
  }
  json error() const {
    const auto j = json::parse(body, nullptr, false);
    return j.is_object() && j.contains("error") ? j["error"] : json();
  }
};

RawResponse parse_response(const std::string& raw, bool closed) {
  RawResponse r;
  r.closed = closed;
  const auto end = raw.find("\r\n\r\n");
  if (raw.rfind("HTTP/1.", 0) != 0 || end == std::string::npos) return r;
  r.status = std::atoi(raw.c_str() + 9);
  r.head = raw.substr(0, end);
  r.body = raw.substr(end + 4);
  return r;
}

std::string url_encode(const std::string& s) {
  std::string out;
  for (const unsigned char c : s) {
    if (std::isalnum(c) || c == '-' || c == '_' || c == '.' || c == '~') {
      out.push_back(static_cast<char>(c));
    } else {
      char b[4];
      std::snprintf(b, sizeof b, "%%%02X", c);
      out += b;
    }
  }
  return out;
}

class HostileHttp : public ::testing::Test {
 public:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("fogrig_hostile_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "www" / "sub");
    std::ofstream(dir_ / "www" / "index.html") << "<h1>operator page</h1>";
    std::ofstream(dir_ / "www" / "sub" / "app.css") << "body{}";
    std::ofstream(dir_ / "secret.txt") << kSecret;
    fs::create_directories(dir_ / "www-evil");
    std::ofstream(dir_ / "www-evil" / "x.txt") << kSecret;
    fs::create_symlink(dir_ / "secret.txt", dir_ / "www" / "link.txt");
    db_ = (dir_ / "hostile.db").string();
    viewer_ = web::random_token();
    operator_ = web::random_token();

    sim_ = new test::ChildProcess(FOGRIG_CLI, {"sim", "--free-ports", "--speed", "1"});
    const auto line = sim_->read_line(30s);
    ASSERT_TRUE(line) << "fogrig sim printed no endpoints line";
    const json ep = json::parse(*line);
    const auto config = (dir_ / "fogrigd.json").string();
    std::ofstream(config) << json{
        {"db", db_},
        {"imu", {{"device", ep["imu"]["device"]}}},
        {"http", {{"port", 0}, {"static_dir", (dir_ / "www").string()}, {"read_timeout_ms", kReadTimeoutMs}}},
        {"auth",
         {{"tokens",
           json::array(
               {{{"name", "viewer"}, {"role", "viewer"}, {"sha256", core::sha256_hex(viewer_)}},
                {{"name", "operator"}, {"role", "operator"}, {"sha256", core::sha256_hex(operator_)}}})},
          {"max_failures", kMaxFailures},
          {"failure_window_s",
           kFailureWindowS}}}}.dump();
    std::unique_ptr<test::ChildProcess> daemon;
    const std::string url = test::start_daemon(FOGRIGD, config, daemon);
    ASSERT_FALSE(url.empty()) << "fogrigd did not start";
    daemon_ = daemon.release();
    port_ = static_cast<std::uint16_t>(std::stoi(url.substr(url.rfind(':') + 1)));
    // One completed run with samples, segments, events and results.
    auto c = web::HttpClient::from_url(url);
    c.set_bearer_token(operator_);
    const auto r = c.post("/api/v1/runs", {{"procedure", "noise"}, {"params", {{"duration_s", 2}}}});
    ASSERT_EQ(r.status, 201) << r.body;
    ASSERT_TRUE(test::eventually(
        [&] {
          const auto run = c.get("/api/v1/runs/1").json();
          return run.value("status", "") == "completed" &&
                 !c.get("/api/v1/runs/1/results").json()["results"].empty();
        },
        60s, 100ms));
  }
  static void TearDownTestSuite() {
    if (daemon_) {
      daemon_->signal(SIGTERM);
      daemon_->wait(20s);
    }
    delete daemon_;
    delete sim_;
    daemon_ = nullptr;
    sim_ = nullptr;
    fs::remove_all(dir_);
  }

 protected:
  void SetUp() override {
    if (!daemon_) GTEST_SKIP() << "the daemon did not start";
  }
  void TearDown() override {
    if (!daemon_) return;
    // Server ok: it still answers, and every response of this class leaked nothing.
    const auto h =
        request("GET /api/v1/health HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n", "127.0.0.1", false);
    EXPECT_EQ(h.status, 200) << "the daemon no longer answers after " << class_;
    std::string list;
    for (const auto& [s, n] : statuses_)  // 0: no reply, the connection was cut (slowloris)
      list += (list.empty() ? "" : ", ") + (s == 0 ? std::string("cut") : std::to_string(s)) + ": " +
              std::to_string(n);
    std::printf("hostile http: %s: %d requests, statuses {%s}, server %s\n", class_.c_str(), requests_,
                list.c_str(), h.status == 200 ? "ok" : "NOT ok");
  }

  // Sends one raw request on a fresh connection from `source` and reads the response to the
  // close (requests say Connection: close); counts it for the summary line.
  RawResponse request(const std::string& raw, const std::string& source = "127.0.0.1", bool count = true,
                      std::chrono::milliseconds limit = 20s) {
    const int fd = connect_from(source, port_);
    EXPECT_GE(fd, 0) << "cannot connect from " << source;
    if (fd < 0) return {};
    send_all(fd, raw);
    bool closed = false;
    const std::string text = read_until_close(fd, limit, &closed);
    ::close(fd);
    RawResponse r = parse_response(text, closed);
    if (count) note(r);
    return r;
  }
  RawResponse get(const std::string& target, const std::string& token,
                  const std::string& source = "127.0.0.1") {
    std::string raw = "GET " + target + " HTTP/1.1\r\nHost: x\r\nConnection: close\r\n";
    if (!token.empty()) raw += "Authorization: Bearer " + token + "\r\n";
    return request(raw + "\r\n", source);
  }
  RawResponse post(const std::string& target, const std::string& body, const std::string& content_type,
                   const std::string& token) {
    std::string raw = "POST " + target + " HTTP/1.1\r\nHost: x\r\nConnection: close\r\n";
    if (!token.empty()) raw += "Authorization: Bearer " + token + "\r\n";
    if (!content_type.empty()) raw += "Content-Type: " + content_type + "\r\n";
    raw += "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
    return request(raw);
  }
  void note(const RawResponse& r) {
    ++requests_;
    ++statuses_[r.status];
    expect_no_leak(r.head + "\r\n\r\n" + r.body);
  }
  void expect_no_leak(const std::string& text) {
    for (const std::string& f : {viewer_, operator_, core::sha256_hex(viewer_), core::sha256_hex(operator_),
                                 dir_.string(), std::string(kSecret), std::string("terminate called"),
                                 std::string("what():"), std::string(".cpp:"), std::string("Traceback")})
      EXPECT_EQ(text.find(f), std::string::npos) << class_ << ": a response leaks '" << f << "':\n"
                                                 << text.substr(0, 400);
  }
  // The rows of every table and PRAGMA integrity_check, read directly with SQLite.
  static std::pair<std::map<std::string, long long>, std::string> db_state() {
    sqlite3* db = nullptr;
    std::map<std::string, long long> rows;
    std::string integrity;
    if (sqlite3_open_v2(db_.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK)
      return {rows, "cannot open"};
    sqlite3_busy_timeout(db, 5000);
    std::vector<std::string> tables;
    sqlite3_stmt* st = nullptr;
    sqlite3_prepare_v2(db, "SELECT name FROM sqlite_master WHERE type='table'", -1, &st, nullptr);
    while (sqlite3_step(st) == SQLITE_ROW)
      tables.emplace_back(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)));
    sqlite3_finalize(st);
    for (const auto& t : tables) {
      // The audit trail grows with every POST, refused ones too (docs/api.md "Tokens, who am I,
      // audit"), and with it AUTOINCREMENT's sqlite_sequence: that is the point, not a change.
      if (t == "audit" || t == "sqlite_sequence") continue;
      sqlite3_prepare_v2(db, ("SELECT count(*) FROM \"" + t + "\"").c_str(), -1, &st, nullptr);
      if (sqlite3_step(st) == SQLITE_ROW) rows[t] = sqlite3_column_int64(st, 0);
      sqlite3_finalize(st);
    }
    sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &st, nullptr);
    if (sqlite3_step(st) == SQLITE_ROW) integrity = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
    sqlite3_finalize(st);
    sqlite3_close(db);
    return {rows, integrity};
  }

  std::string class_;
  int requests_ = 0;
  std::map<int, int> statuses_;

  static fs::path dir_;
  static std::string db_, viewer_, operator_;
  static std::uint16_t port_;
  static test::ChildProcess* sim_;
  static test::ChildProcess* daemon_;
};

fs::path HostileHttp::dir_;
std::string HostileHttp::db_, HostileHttp::viewer_, HostileHttp::operator_;
std::uint16_t HostileHttp::port_ = 0;
test::ChildProcess* HostileHttp::sim_ = nullptr;
test::ChildProcess* HostileHttp::daemon_ = nullptr;

TEST_F(HostileHttp, OversizedBodiesAndHeadersAre413And431AndClose) {
  class_ = "oversized bodies and headers";
  const std::string start = "POST /api/v1/runs HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer " + operator_ +
                            "\r\nContent-Type: application/json\r\n";
  // A body over the 1 MiB limit, sent whole: 413 and the connection closes.
  const std::string big(2 << 20, 'x');
  auto r = request(start + "Content-Length: " + std::to_string(big.size()) + "\r\n\r\n" + big);
  EXPECT_EQ(r.status, 413) << r.head;
  EXPECT_EQ(r.error().value("code", ""), "payload_too_large") << r.body;
  EXPECT_NE(r.error().value("message", "").find("1048576"), std::string::npos) << r.body;
  EXPECT_TRUE(r.closed);
  // A length announced far over the limit: refused from the header alone.
  r = request(start + "Content-Length: 10000000000\r\n\r\n{");
  EXPECT_EQ(r.status, 413) << r.head;
  EXPECT_TRUE(r.closed);
  // Chunked, growing past the limit.
  std::string chunked = start + "Transfer-Encoding: chunked\r\n\r\n";
  const std::string chunk(64 << 10, 'y');
  for (int i = 0; i < 20; ++i) chunked += "10000\r\n" + chunk + "\r\n";
  r = request(chunked + "0\r\n\r\n");
  EXPECT_EQ(r.status, 413) << r.head;
  EXPECT_TRUE(r.closed);
  // One header line of 20 KiB, then 2000 small headers: over the 16 KiB header limit.
  r = request("GET /api/v1/health HTTP/1.1\r\nHost: x\r\nX-Pad: " + std::string(20 << 10, 'p') + "\r\n\r\n");
  EXPECT_EQ(r.status, 431) << r.head;
  EXPECT_EQ(r.error().value("code", ""), "header_too_large") << r.body;
  EXPECT_TRUE(r.closed);
  std::string many = "GET /api/v1/health HTTP/1.1\r\nHost: x\r\n";
  for (int i = 0; i < 2000; ++i) many += "X-H" + std::to_string(i) + ": v\r\n";
  r = request(many + "\r\n");
  EXPECT_EQ(r.status, 431) << r.head;
  EXPECT_TRUE(r.closed);
  // A target of 20 KiB (the request line counts against the header limit).
  r = request("GET /api/v1/runs?procedure=" + std::string(20 << 10, 'a') + " HTTP/1.1\r\nHost: x\r\n\r\n");
  EXPECT_EQ(r.status, 431) << r.head;
  EXPECT_TRUE(r.closed);
  // Malformed framing: a bad Content-Length, garbage instead of HTTP.
  r = request(start + "Content-Length: -5\r\n\r\n");
  EXPECT_EQ(r.status, 400) << r.head;
  r = request(std::string("\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03", 11) + std::string(300, '\x00'));
  EXPECT_EQ(r.status, 400) << r.head;  // a TLS ClientHello
  EXPECT_TRUE(r.closed);
}

TEST_F(HostileHttp, SlowlorisIsCappedPerAddressAndCutAtTheReadTimeout) {
  class_ = "slowloris";
  constexpr int kConnections = 2000;
  rlimit lim{};
  ::getrlimit(RLIMIT_NOFILE, &lim);
  if (lim.rlim_cur < kConnections + 200) {
    lim.rlim_cur = std::min<rlim_t>(lim.rlim_max, kConnections + 200);
    ::setrlimit(RLIMIT_NOFILE, &lim);
  }
  ASSERT_GE(lim.rlim_cur, static_cast<rlim_t>(kConnections + 100))
      << "the test needs " << kConnections << " fds";
  auto daemon_fds = [] {
    std::error_code ec;
    long n = 0;
    for (auto it = fs::directory_iterator("/proc/" + std::to_string(daemon_->pid()) + "/fd", ec);
         !ec && it != fs::directory_iterator(); it.increment(ec))
      ++n;
    return n;
  };
  const long fds_before = daemon_fds();

  struct Conn {
    int fd;
    Clock::time_point opened;
    std::string got;
    std::optional<Clock::time_point> closed;
  };
  std::vector<Conn> conns;
  conns.reserve(kConnections);
  // Each sends the start of a request and then trickles one more header byte every 250 ms.
  for (int i = 0; i < kConnections; ++i) {
    const int fd = connect_from("127.0.0.2", port_);
    ASSERT_GE(fd, 0) << "connection " << i << ": " << std::strerror(errno);
    send_all(fd, "GET /api/v1/health HTTP/1.1\r\nHost: x\r\nX-Slow: ");
    conns.push_back({fd, Clock::now(), {}, {}});
  }
  requests_ += kConnections;

  // Meanwhile a normal client (127.0.0.1) keeps being answered, each within the bound.
  std::atomic<bool> attack{true};
  std::atomic<int> normal_ok{0}, normal_slow{0};
  double worst_ms = 0;
  std::thread normal([&] {
    while (attack) {
      const auto t0 = Clock::now();
      const int fd = connect_from("127.0.0.1", port_);
      if (fd >= 0) {
        send_all(fd, "GET /api/v1/health HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
        const auto r = parse_response(read_until_close(fd, 10s), true);
        ::close(fd);
        const double ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
        worst_ms = std::max(worst_ms, ms);
        (r.status == 200 && ms < 2000 ? normal_ok : normal_slow)++;
      } else {
        normal_slow++;
      }
      std::this_thread::sleep_for(100ms);
    }
  });

  long fds_peak = 0;
  auto last_trickle = Clock::now();
  const auto deadline = Clock::now() + std::chrono::milliseconds(kReadTimeoutMs) + 15s;
  std::size_t open = conns.size();
  while (open > 0 && Clock::now() < deadline) {
    std::vector<pollfd> ps;
    std::vector<std::size_t> idx;
    for (std::size_t i = 0; i < conns.size(); ++i)
      if (!conns[i].closed) {
        ps.push_back({conns[i].fd, POLLIN, 0});
        idx.push_back(i);
      }
    ::poll(ps.data(), ps.size(), 50);
    for (std::size_t k = 0; k < ps.size(); ++k) {
      if (!(ps[k].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      Conn& c = conns[idx[k]];
      char buf[4096];
      const auto n = ::recv(c.fd, buf, sizeof buf, 0);
      if (n > 0) {
        c.got.append(buf, static_cast<std::size_t>(n));
      } else {
        c.closed = Clock::now();
        --open;
      }
    }
    if (Clock::now() - last_trickle > 250ms) {
      last_trickle = Clock::now();
      for (auto& c : conns)
        if (!c.closed) ::send(c.fd, "a", 1, MSG_NOSIGNAL);
      fds_peak = std::max(fds_peak, daemon_fds());
    }
  }
  attack = false;
  normal.join();

  int refused = 0, held = 0, cut_in_time = 0, other = 0;
  double held_min_s = 1e9, held_max_s = 0;
  for (auto& c : conns) {
    ::close(c.fd);
    const double life = c.closed ? std::chrono::duration<double>(*c.closed - c.opened).count() : 1e9;
    if (c.got.rfind("HTTP/1.1 503", 0) == 0) {
      ++refused;
      ++statuses_[503];
      EXPECT_NE(c.got.find("too_many_connections"), std::string::npos) << c.got;
    } else if (c.got.empty()) {
      ++held;
      ++statuses_[0];
      held_min_s = std::min(held_min_s, life);
      held_max_s = std::max(held_max_s, life);
      if (life >= kReadTimeoutMs / 1000.0 - 0.5 && life <= kReadTimeoutMs / 1000.0 + 6) ++cut_in_time;
    } else {
      ++other;
      ADD_FAILURE() << "a trickling connection got: " << c.got.substr(0, 200);
    }
  }
  std::printf(
      "[ slowloris ] %d connections from one address: %d held (closed after %.1f..%.1f s), %d refused "
      "(503); daemon fds %ld before, %ld at peak; normal client %d answered, %d slow or failed, worst "
      "%.0f ms\n",
      kConnections, held, held_min_s, held_max_s, refused, fds_before, fds_peak, normal_ok.load(),
      normal_slow.load(), worst_ms);
  EXPECT_EQ(other, 0);
  // At most the per-address cap held at once (a few more over the run: a cut one frees a place
  // for a connection still in the listen backlog), the rest refused at once.
  EXPECT_GE(held, kPerAddressCap / 2);
  EXPECT_LE(held, kPerAddressCap + 64);
  EXPECT_EQ(refused + held, kConnections);
  EXPECT_EQ(cut_in_time, held) << "held connections must be cut at the read timeout";
  EXPECT_LE(fds_peak, fds_before + kPerAddressCap + 32) << "the daemon's descriptors must stay bounded";
  EXPECT_GE(normal_ok.load(), 10);
  EXPECT_EQ(normal_slow.load(), 0) << "the normal client waited " << worst_ms << " ms at worst";
  // Once they are gone the address may connect again.
  EXPECT_EQ(get("/api/v1/health", "", "127.0.0.2").status, 200);
}

TEST_F(HostileHttp, MalformedJsonBodiesAre400NamingTheProblem) {
  class_ = "malformed JSON";
  const std::string ct = "application/json";
  struct Case {
    std::string body, field, says;
  };
  const std::vector<Case> cases = {
      {"{", "body", "does not parse"},
      {"{\"procedure\": }", "body", "does not parse"},
      {"{\"procedure\": \"noise\",}", "body", "does not parse"},
      {"[]", "body", "JSON object"},
      {"\"noise\"", "body", "JSON object"},
      {"null", "body", "JSON object"},
      {"", "body", "does not parse"},
      {"{\"procedure\": \"\xff\xfe\"}", "body", "does not parse"},  // invalid UTF-8
      {std::string("{\"procedure\": \"no\0ise\"}", 23), "body", "does not parse"},
      {std::string(100000, '[') + std::string(100000, ']'), "body", "JSON object"},
      {"{\"procedure\": 5}", "procedure", "must be a string"},
      {"{\"params\": {}}", "procedure", "required"},
      {"{\"procedure\": \"noise\", \"params\": [1]}", "params", "object"},
      {"{\"procedure\": \"noise\", \"operator\": {}}", "operator", "string"},
      {"{\"procedure\": \"noise\", \"extra\": 1}", "extra", "unknown"},
      {"{\"procedure\": \"nope\"}", "procedure", "unknown procedure"},
      {"{\"procedure\": \"noise\", \"params\": {\"duration_s\": \"long\"}}", "params.duration_s", "number"},
      {"{\"procedure\": \"noise\", \"params\": {\"duration_s\": 1e400}}", "body", "does not parse"},
      {"{\"procedure\": \"noise\", \"params\": {\"duration_s\": -1}}", "params.duration_s", "≥"},
  };
  for (const auto& c : cases) {
    const auto r = post("/api/v1/runs", c.body, ct, operator_);
    EXPECT_EQ(r.status, 400) << c.body.substr(0, 80) << " -> " << r.body;
    EXPECT_EQ(r.error().value("field", ""), c.field) << c.body.substr(0, 80) << " -> " << r.body;
    EXPECT_NE(r.error().value("message", "").find(c.says), std::string::npos)
        << c.body.substr(0, 80) << " -> " << r.body;
  }
  // The prompt answer as well.
  for (const std::string body : {"{", "{\"answer\": 3}", "{}", "[\"done\"]"}) {
    const auto r = post("/api/v1/runs/1/prompt", body, ct, operator_);
    EXPECT_EQ(r.status, 400) << body << " -> " << r.body;
    EXPECT_FALSE(r.error().value("field", "").empty()) << r.body;
  }
  // Nothing was started by any of it: still the one run.
  const auto runs = json::parse(get("/api/v1/runs", viewer_).body);
  EXPECT_EQ(runs["runs"].size(), 1u) << runs.dump();
}

TEST_F(HostileHttp, PathTraversalNeverReachesAFileOutsideTheStaticDir) {
  class_ = "path traversal";
  const std::string abs = (dir_ / "secret.txt").string();
  const std::vector<std::string> targets = {
      "/../secret.txt",
      "/sub/../../secret.txt",
      "/%2e%2e/secret.txt",
      "/%2E%2E/secret.txt",
      "/%2e%2e%2fsecret.txt",
      "/..%2fsecret.txt",
      "/sub%2f..%2f..%2fsecret.txt",
      "/.%2e/secret.txt",
      "/%252e%252e/secret.txt",
      "/..\\secret.txt",
      "/%5c..%5csecret.txt",
      "/sub\\..\\..\\secret.txt",
      "/" + abs,
      "/%2f" + url_encode(abs.substr(1)),
      "/" + url_encode(abs),
      "/index.html%00",
      "/%00../secret.txt",
      "/sub/%00/../../secret.txt",
      "/../www-evil/x.txt",
      "/link.txt",
      "/....//secret.txt",
      "/./../secret.txt",
      "/%c0%ae%c0%ae/secret.txt",
      "/api/../../secret.txt",
      "http://x/../secret.txt",
      "../secret.txt",
      "*",
  };
  // With a token, so that the /api/ ones reach the router (the static files need none).
  for (const auto& t : targets) {
    const auto r = get(t, viewer_);
    EXPECT_TRUE(r.status == 400 || r.status == 404) << t << " -> " << r.status << " " << r.body;
    EXPECT_EQ(r.body.find(kSecret), std::string::npos) << t;
    if (r.status == 400 || r.status == 404) {
      EXPECT_TRUE(r.error().contains("code")) << t << " -> " << r.body;
    }
  }
  // The files inside are served.
  EXPECT_EQ(get("/", "").body, "<h1>operator page</h1>");
  EXPECT_EQ(get("/sub/app.css", "").body, "body{}");
}

TEST_F(HostileHttp, WrongContentTypesOnPostAre415) {
  class_ = "wrong content types";
  const std::string body = R"({"procedure": "no-such-procedure"})";
  for (const std::string ct :
       {"text/plain", "application/x-www-form-urlencoded", "multipart/form-data; boundary=x",
        "application/xml", "text/json", "application/jsonp", ""}) {
    const auto r = post("/api/v1/runs", body, ct, operator_);
    EXPECT_EQ(r.status, 415) << "'" << ct << "' -> " << r.body;
    EXPECT_EQ(r.error().value("code", ""), "unsupported_media_type") << r.body;
    EXPECT_EQ(r.error().value("field", ""), "Content-Type") << r.body;
  }
  // A declared non-JSON type on a POST without a body (a browser form) is refused too.
  auto r = post("/api/v1/runs/1/stop", "", "application/x-www-form-urlencoded", operator_);
  EXPECT_EQ(r.status, 415) << r.body;
  // JSON in its spellings passes the check (and reaches the procedure lookup: a 400 for it).
  for (const std::string ct : {"application/json", "application/json; charset=utf-8", "Application/JSON",
                               "application/vnd.fogrig+json"}) {
    r = post("/api/v1/runs", body, ct, operator_);
    EXPECT_EQ(r.status, 400) << ct << " -> " << r.body;
    EXPECT_EQ(r.error().value("field", ""), "procedure") << r.body;
  }
  // Authorisation first: without a token a wrong type is still a 401.
  EXPECT_EQ(post("/api/v1/runs", body, "text/plain", "").status, 401);
}

TEST_F(HostileHttp, TokenBruteForceIsRateLimitedAndTheBlockEnds) {
  class_ = "token brute force";
  const std::string attacker = "127.0.0.3";
  const auto first = Clock::now();
  for (int i = 0; i < kMaxFailures; ++i) {
    const auto r = get("/api/v1/runs", "guess-" + std::to_string(i), attacker);
    EXPECT_EQ(r.status, 401) << "guess " << i << ": " << r.body;
    EXPECT_NE(r.header("WWW-Authenticate").find("invalid_token"), std::string::npos) << r.head;
  }
  int blocked = 0;
  for (int i = 0; i < 20; ++i) {
    const auto r = get("/api/v1/runs", "guess-more-" + std::to_string(i), attacker);
    blocked += r.status == 429;
    EXPECT_EQ(r.status, 429) << r.body;
    const int retry = std::atoi(r.header("Retry-After").c_str());
    EXPECT_GE(retry, 1) << r.head;
    EXPECT_LE(retry, kFailureWindowS) << r.head;
  }
  // While blocked even the right token is refused (docs/api.md); health stays open; another
  // address is not affected.
  auto r = get("/api/v1/runs", viewer_, attacker);
  EXPECT_EQ(r.status, 429) << r.body;
  EXPECT_EQ(get("/api/v1/health", "", attacker).status, 200);
  EXPECT_EQ(get("/api/v1/runs", viewer_, "127.0.0.1").status, 200);
  // The block ends once the window since the first failure has passed.
  RawResponse after;
  ASSERT_TRUE(test::eventually(
      [&] {
        after = get("/api/v1/runs", viewer_, attacker);
        return after.status == 200;
      },
      std::chrono::seconds(kFailureWindowS + 10), 200ms))
      << after.status << " " << after.body;
  const double blocked_s = std::chrono::duration<double>(Clock::now() - first).count();
  std::printf("[ brute    ] %d guesses: %d refused with 429; the right token answered again after %.1f s\n",
              kMaxFailures + 20, blocked, blocked_s);
  EXPECT_GE(blocked_s, kFailureWindowS - 0.5);
  EXPECT_LE(blocked_s, kFailureWindowS + 8.0);
}

TEST_F(HostileHttp, SqlLookingInputIs400Or404AndLeavesTheDatabaseAlone) {
  class_ = "SQL-looking input";
  const auto [rows_before, integrity_before] = db_state();
  ASSERT_EQ(integrity_before, "ok");
  ASSERT_GE(rows_before.at("runs"), 1);
  const std::vector<std::string> evil = {"1 OR 1=1",
                                         "'; DROP TABLE runs;--",
                                         "1; DELETE FROM sample_chunks",
                                         "\" OR \"\"=\"",
                                         "1 UNION SELECT * FROM runs",
                                         "1' --",
                                         "%",
                                         "*",
                                         "-1",
                                         "0x1",
                                         "1e3"};
  struct Param {
    std::string path, key;
  };
  const std::vector<Param> params = {
      {"/api/v1/runs", "status"},
      {"/api/v1/runs", "limit"},
      {"/api/v1/runs", "before"},
      {"/api/v1/runs", "procedure"},
      {"/api/v1/runs", "q"},
      {"/api/v1/runs/1/events", "after"},
      {"/api/v1/runs/1/events", "limit"},
      {"/api/v1/runs/1/samples", "stream"},
      {"/api/v1/runs/1/samples", "channel"},
      {"/api/v1/runs/1/samples", "from"},
      {"/api/v1/runs/1/samples", "to"},
      {"/api/v1/runs/1/samples", "max_points"},
      {"/api/v1/runs/1/samples", "unit"},
      {"/api/v1/runs", "'; DROP TABLE runs;--"},
  };
  for (const auto& p : params) {
    for (const auto& v : evil) {
      const auto r = get(p.path + "?" + url_encode(p.key) + "=" + url_encode(v), viewer_);
      if (p.key == "procedure" || p.key == "q") {
        // Free-text filters: they match no run (a bound parameter, never SQL text).
        EXPECT_EQ(r.status, 200) << v << " -> " << r.body;
        EXPECT_TRUE(json::parse(r.body)["runs"].empty()) << v << " -> " << r.body;
        continue;
      }
      EXPECT_EQ(r.status, 400) << p.path << "?" << p.key << "=" << v << " -> " << r.body;
      EXPECT_EQ(r.error().value("field", ""), p.key)
          << p.path << "?" << p.key << "=" << v << " -> " << r.body;
    }
  }
  // In every path segment: the id, the sub-resource, the API version.
  for (const auto& v : evil) {
    const std::string e = url_encode(v);
    for (const std::string& t :
         {"/api/v1/runs/" + e, "/api/v1/runs/" + e + "/events", "/api/v1/runs/" + e + "/samples",
          "/api/v1/runs/1/" + e, "/api/" + e + "/runs", "/" + e}) {
      const auto r = get(t, viewer_);
      EXPECT_TRUE(r.status == 400 || r.status == 404) << t << " -> " << r.status << " " << r.body;
      if (r.status == 400) {
        EXPECT_EQ(r.error().value("field", ""), "id") << t << " -> " << r.body;
      }
    }
    const auto r = post("/api/v1/runs/" + e + "/stop", "", "", operator_);
    EXPECT_TRUE(r.status == 400 || r.status == 404) << v << " -> " << r.body;
    const auto s = post("/api/v1/runs", json{{"procedure", v}}.dump(), "application/json", operator_);
    EXPECT_EQ(s.status, 400) << v << " -> " << s.body;
    EXPECT_EQ(s.error().value("field", ""), "procedure") << s.body;
  }
  const auto [rows_after, integrity_after] = db_state();
  EXPECT_EQ(integrity_after, "ok");
  EXPECT_EQ(rows_after, rows_before) << "the database changed";
  EXPECT_EQ(get("/api/v1/runs/1", viewer_).status, 200);
}

TEST_F(HostileHttp, NoResponseLeaksTokensPathsOrTraces) {
  class_ = "leaks";
  // Every GET route with and without a token, a wrong one, a viewer on a POST; each response is
  // checked by note() (tokens, their hashes, the test's directory, the secret, traces).
  for (const std::string t :
       {"/api/v1/health", "/api/v1/openapi.json", "/api/v1/runs", "/api/v1/runs/1", "/api/v1/runs/1/segments",
        "/api/v1/runs/1/events", "/api/v1/runs/1/results", "/api/v1/runs/1/streams", "/api/v1/runs/1/samples",
        "/api/v1/runs/1/report.json", "/api/v1/runs/1/report.html", "/api/v1/runs/1/report.csv",
        "/api/v1/rig", "/api/v1/procedures", "/metrics", "/api/v1/runs/999", "/nope"}) {
    get(t, "");
    const auto r = get(t, viewer_);
    EXPECT_LT(r.status, 500) << t << " -> " << r.body;
  }
  get("/api/v1/runs", "not-a-token");
  EXPECT_EQ(post("/api/v1/runs/1/stop", "", "", viewer_).status, 403);
  // The health check names the database file, not where it is.
  const auto h = json::parse(get("/api/v1/health", "").body);
  EXPECT_EQ(h.value("db", ""), "hostile.db");
}

}  // namespace
}  // namespace fogrig
