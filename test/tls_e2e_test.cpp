// TLS end to end (issue 21, part 1): fogrigd with http.tls from a config file, driven over
// https by HttpClient (verifying the test CA), curl and openssl s_client; a run started, its
// live stream read and the run stopped over TLS; SIGHUP swaps the certificate while the run
// goes on, and a shutdown closes an open live stream cleanly; the hostile-HTTP classes that
// concern the transport repeated over TLS (slowloris, oversized headers, stalled handshakes,
// plain HTTP on the TLS port) with HttpClient's raw writes, which go through TLS; the start-up
// refusals (a non-loopback bind without TLS, a missing certificate file, a key of another
// certificate); `fogrig demo --tls-cert`. Certificates are made at test time
// (web/testing/tls_certs.hpp).
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <regex>

#include "core/sha256.hpp"
#include "test/child_process.hpp"
#include "web/auth.hpp"
#include "web/client.hpp"
#include "web/testing/tls_certs.hpp"

namespace fogrig::tls_e2e {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;
using web::testing::TestCertificates;

constexpr int kReadTimeoutMs = 5000;  // also the keep-alive idle limit

web::ClientTlsOptions trust(const std::string& ca) {
  web::ClientTlsOptions o;
  o.ca_file = ca;
  return o;
}

std::uint16_t port_of(const std::string& url) {
  return static_cast<std::uint16_t>(std::stoi(url.substr(url.rfind(':') + 1)));
}

class TlsE2E : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("fogrig_tls_e2e_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    sim_ = std::make_unique<test::ChildProcess>(
        FOGRIG_CLI, std::vector<std::string>{"sim", "--free-ports", "--speed", "1"});
    const auto line = sim_->read_line(30s);
    ASSERT_TRUE(line) << "fogrig sim printed no endpoints line";
    imu_ = json::parse(*line)["imu"]["device"].get<std::string>();
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write_config(const json& http, bool with_auth = true) {
    json c{{"db", (dir_ / "rig.db").string()}, {"imu", {{"device", imu_}}}, {"http", http}};
    if (with_auth)
      c["auth"] = {{"tokens",
                    {{{"name", "otto"}, {"role", "operator"}, {"sha256", core::sha256_hex(token_)}},
                     {{"name", "ada"}, {"role", "admin"}, {"sha256", core::sha256_hex(admin_token_)}}}}};
    const auto path = (dir_ / "fogrigd.json").string();
    std::ofstream(path) << c.dump();
    return path;
  }

  TestCertificates certs_;
  fs::path dir_;
  std::string imu_;
  std::string token_ = web::random_token();
  std::string admin_token_ = web::random_token();
  std::unique_ptr<test::ChildProcess> sim_;
};

TEST_F(TlsE2E, ARunOverHttpsTheLiveStreamAndACertificateReloadWhileItRuns) {
  const std::string cert = (dir_ / "live.pem").string();
  const std::string key = (dir_ / "live.key").string();
  fs::copy_file(certs_.server, cert);
  fs::copy_file(certs_.server_key, key);
  const auto config = write_config(
      {{"port", 0}, {"read_timeout_ms", kReadTimeoutMs}, {"tls", {{"cert_file", cert}, {"key_file", key}}}});
  std::unique_ptr<test::ChildProcess> daemon;
  const std::string url = test::start_daemon(FOGRIGD, config, daemon);
  ASSERT_EQ(url.rfind("https://127.0.0.1:", 0), 0u) << url;
  const auto port = port_of(url);

  auto c = web::HttpClient::from_url(url, 10s, trust(certs_.ca));
  c.set_bearer_token(token_);
  auto r = c.post("/api/v1/runs", {{"procedure", "noise"}, {"params", {{"duration_s", 60}}}});
  ASSERT_EQ(r.status, 201) << r.body;
  const auto run = r.json()["id"].get<std::int64_t>();
  const std::string run_path = "/api/v1/runs/" + std::to_string(run);
  ASSERT_TRUE(
      test::eventually([&] { return c.get(run_path).json().value("status", "") == "running"; }, 30s, 100ms));

  // curl, and the live stream (server-sent events) over TLS.
  const std::string curl =
      "curl -sS --max-time 4 --cacert " + certs_.ca + " -H 'Authorization: Bearer " + token_ + "' ";
  const auto health = web::testing::run_command(curl + url + "/api/v1/health");
  EXPECT_EQ(health.rc, 0) << health.output;
  EXPECT_NE(health.output.find("\"status\":\"ok\""), std::string::npos) << health.output;
  const auto live = web::testing::run_command(curl + "-N " + url + "/api/v1/live");
  EXPECT_NE(live.output.find("event: samples"), std::string::npos) << live.output.substr(0, 500);

  // SIGHUP with a renewed certificate: new connections get it, the run and an open
  // connection go on.
  EXPECT_EQ(TestCertificates::served_serial(port), "1001");
  auto held = web::HttpClient::from_url(url, 10s, trust(certs_.ca));
  held.set_bearer_token(token_);
  EXPECT_EQ(held.get("/api/v1/health").status, 200);
  fs::copy_file(certs_.server2, cert, fs::copy_options::overwrite_existing);
  fs::copy_file(certs_.server2_key, key, fs::copy_options::overwrite_existing);
  daemon->signal(SIGHUP);
  EXPECT_TRUE(test::eventually([&] { return TestCertificates::served_serial(port) == "1002"; }, 4s, 100ms));
  r = held.get(run_path);
  EXPECT_EQ(r.json()["status"], "running") << r.body;
  EXPECT_EQ(held.connects(), 1) << "the open connection survived the reload";
  // A bad renewal: the daemon keeps the certificate it has.
  std::ofstream(cert, std::ios::trunc) << "garbage\n";
  daemon->signal(SIGHUP);
  std::this_thread::sleep_for(500ms);
  EXPECT_EQ(TestCertificates::served_serial(port), "1002");

  // The transport's hostile classes over TLS. Slowloris: a request trickling is cut at the
  // read timeout.
  {
    auto slow = web::HttpClient::from_url(url, 10s, trust(certs_.ca));
    slow.send_raw("GET /api/v1/health HTTP/1.1\r\nHost: x\r\n");
    const auto t0 = Clock::now();
    for (int i = 0; i < 20 && Clock::now() - t0 < 1500ms; ++i) {
      slow.send_raw("X-Drip: 1\r\n");
      std::this_thread::sleep_for(100ms);
    }
    EXPECT_TRUE(slow.wait_closed(5s));
    EXPECT_GE(Clock::now() - t0, std::chrono::milliseconds(kReadTimeoutMs - 300));
  }
  {  // Oversized headers: 431 over TLS, then the connection closes.
    auto big = web::HttpClient::from_url(url, 10s, trust(certs_.ca));
    big.send_raw("GET /api/v1/health HTTP/1.1\r\nHost: x\r\nX-Big: " + std::string(20000, 'a') + "\r\n\r\n");
    const auto resp = big.read_response();
    EXPECT_EQ(resp.status, 431) << resp.body;
    EXPECT_EQ(resp.json()["error"]["code"], "header_too_large");
  }
  {  // Stalled handshakes: TCP connections that never send a ClientHello are cut.
    std::vector<web::HttpClient> stalled;
    for (int i = 0; i < 10; ++i) {
      stalled.emplace_back("127.0.0.1", port, 10s);
      stalled.back().send_raw("");
    }
    const auto t0 = Clock::now();
    for (auto& s : stalled) EXPECT_TRUE(s.wait_closed(6s));
    EXPECT_LT(Clock::now() - t0, std::chrono::milliseconds(kReadTimeoutMs + 2000));
  }
  {  // Plain HTTP on the TLS port: closed, no answer in clear text.
    web::HttpClient plain("127.0.0.1", port, 5s);
    plain.send_raw("GET /api/v1/health HTTP/1.1\r\nHost: x\r\n\r\n");
    EXPECT_TRUE(plain.wait_closed(3s));
  }
  // TLS 1.1 refused, 1.2 accepted.
  const std::string s_client = "openssl s_client -connect 127.0.0.1:" + std::to_string(port) + " -CAfile " +
                               certs_.ca + " </dev/null ";
  EXPECT_NE(web::testing::run_command(s_client + "-tls1_1 -cipher 'DEFAULT:@SECLEVEL=0'").rc, 0);
  EXPECT_EQ(web::testing::run_command(s_client + "-tls1_2").rc, 0);

  // The run is still going; stop it over TLS (a new connection: the first one has been idle
  // longer than the read timeout, which closed it).
  c = web::HttpClient::from_url(url, 10s, trust(certs_.ca));
  c.set_bearer_token(token_);
  EXPECT_EQ(c.get(run_path).json()["status"], "running");
  r = c.post(run_path + "/stop", json::object());
  EXPECT_EQ(r.status, 202) << r.body;
  EXPECT_TRUE(
      test::eventually([&] { return c.get(run_path).json().value("status", "") == "stopped"; }, 30s, 100ms));
  // A control request with a token the daemon does not know: refused.
  auto intruder = web::HttpClient::from_url(url, 10s, trust(certs_.ca));
  intruder.set_bearer_token(web::random_token());
  EXPECT_EQ(intruder.post(run_path + "/pause", json::object()).status, 401);
  // The audit trail holds every control request of the campaign, newest first, with the token
  // that made it ("" for the unknown one).
  auto admin = web::HttpClient::from_url(url, 10s, trust(certs_.ca));
  admin.set_bearer_token(admin_token_);
  const auto audit = admin.get("/api/v1/audit");
  ASSERT_EQ(audit.status, 200) << audit.body;
  const json entries = audit.json()["entries"];
  ASSERT_EQ(entries.size(), 3u) << audit.body;
  EXPECT_EQ(entries[0]["path"], run_path + "/pause");
  EXPECT_EQ(entries[0]["token"], "");
  EXPECT_EQ(entries[0]["status"], 401);
  EXPECT_EQ(entries[1]["path"], run_path + "/stop");
  EXPECT_EQ(entries[1]["token"], "otto");
  EXPECT_EQ(entries[1]["role"], "operator");
  EXPECT_EQ(entries[1]["status"], 202);
  EXPECT_EQ(entries[2]["path"], "/api/v1/runs");
  EXPECT_EQ(entries[2]["token"], "otto");
  EXPECT_EQ(entries[2]["status"], 201);
  EXPECT_EQ(entries[2]["client"], "127.0.0.1");
  // Shutdown with a live stream open over TLS: the client gets the closing event and a clean
  // TLS close (curl exits 0, not 56 "recv failure").
  test::ChildProcess follower("/usr/bin/curl", {"-sSN", "--max-time", "20", "--cacert", certs_.ca, "-H",
                                                "Authorization: Bearer " + token_, url + "/api/v1/live"});
  ASSERT_TRUE(follower.read_line(10s).has_value()) << "the live stream sent nothing";
  daemon->signal(SIGTERM);
  EXPECT_EQ(daemon->wait(20s), 0);
  const std::string rest = follower.read_all(10s);
  EXPECT_NE(rest.find("event: shutdown"), std::string::npos)
      << rest.substr(rest.size() > 300 ? rest.size() - 300 : 0);
  EXPECT_EQ(follower.wait(10s), 0);
}

TEST_F(TlsE2E, StartUpRefusalsNameTheFix) {
  // A non-loopback bind without TLS is refused before binding, with the fix in the message.
  {
    const auto config = write_config({{"port", 0}, {"bind", "0.0.0.0"}});
    test::ChildProcess d(FOGRIGD, {"--config", config});
    const std::string out = d.read_all(30s);
    EXPECT_EQ(d.wait(10s), 2) << out;
    EXPECT_NE(out.find("http.bind: is not a loopback address (0.0.0.0)"), std::string::npos) << out;
    EXPECT_NE(out.find("http.tls"), std::string::npos) << out;
    EXPECT_NE(out.find("\"http.allow_plain_http\": true"), std::string::npos) << out;
  }
  {  // A missing certificate file, named with its config key.
    const auto missing = (dir_ / "missing.pem").string();
    const auto config =
        write_config({{"port", 0}, {"tls", {{"cert_file", missing}, {"key_file", certs_.server_key}}}});
    test::ChildProcess d(FOGRIGD, {"--config", config});
    const std::string out = d.read_all(30s);
    EXPECT_EQ(d.wait(10s), 2) << out;
    EXPECT_NE(out.find("http.tls.cert_file: cannot read " + missing), std::string::npos) << out;
  }
  {  // A key that does not match the certificate.
    const auto config =
        write_config({{"port", 0}, {"tls", {{"cert_file", certs_.server}, {"key_file", certs_.client_key}}}});
    test::ChildProcess d(FOGRIGD, {"--config", config});
    const std::string out = d.read_all(30s);
    EXPECT_EQ(d.wait(10s), 2) << out;
    EXPECT_NE(out.find("does not match the certificate"), std::string::npos) << out;
  }
  {  // allow_plain_http: starts, with a warning.
    const auto config = write_config({{"port", 0}, {"bind", "0.0.0.0"}, {"allow_plain_http", true}});
    test::ChildProcess d(FOGRIGD, {"--config", config});
    std::string seen;
    bool ready = false;
    for (int i = 0; i < 200 && !ready; ++i) {
      const auto line = d.read_line(30s);
      if (!line) break;
      seen += *line + "\n";
      ready = line->rfind('{', 0) == 0 && line->find("\"url\"") != std::string::npos;
    }
    EXPECT_TRUE(ready) << seen;
    EXPECT_NE(seen.find("plain HTTP on 0.0.0.0 (http.allow_plain_http)"), std::string::npos) << seen;
    d.signal(SIGTERM);
    EXPECT_EQ(d.wait(20s), 0);
  }
}

TEST_F(TlsE2E, TheDemoServesTheApiAndTheOperatorPageOverTls) {
  sim_.reset();  // the demo has its own virtual rig
  test::ChildProcess demo(
      FOGRIG_CLI, {"demo", "--param", "duration_s=30", "--port", "0", "--db", (dir_ / "demo.db").string(),
                   "--quiet", "--tls-cert", certs_.server, "--tls-key", certs_.server_key});
  std::string url;
  const std::regex api_line(R"((https://127\.0\.0\.1:[0-9]+))");
  for (int i = 0; i < 100 && url.empty(); ++i) {
    auto line = demo.read_line(60s);
    ASSERT_TRUE(line) << "demo ended before printing its API URL";
    std::smatch m;
    if (std::regex_search(*line, m, api_line)) url = m[1];
  }
  ASSERT_FALSE(url.empty());
  auto c = web::HttpClient::from_url(url, 10s, trust(certs_.ca));
  const auto health = c.get("/api/v1/health");
  EXPECT_EQ(health.status, 200);
  // The operator page's files over TLS.
  const auto page = c.get("/");
  EXPECT_EQ(page.status, 200);
  EXPECT_NE(page.body.find("<html"), std::string::npos);
  demo.signal(SIGINT);
  EXPECT_TRUE(demo.wait(30s).has_value());
}

}  // namespace
}  // namespace fogrig::tls_e2e
