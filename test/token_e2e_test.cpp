// Tokens managed at run time, end to end: `fogrig token add` beside a running fogrigd prints a
// secret that authenticates at once; `fogrig token revoke` makes the next request a 401;
// `fogrig token list` shows both sources and no secret; the audit trail names the tokens.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "core/sha256.hpp"
#include "test/child_process.hpp"
#include "web/client.hpp"

namespace fogrig {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

constexpr const char* kSeedAdmin = "seed-admin-token-for-the-e2e-test-0123456789";

std::string last_line(const std::string& out) {
  std::string s = out;
  while (!s.empty() && s.back() == '\n') s.pop_back();
  const auto nl = s.rfind('\n');
  return nl == std::string::npos ? s : s.substr(nl + 1);
}

TEST(TokenE2E, CliTokenAuthenticatesAgainstARunningDaemonAndRevocationTakesEffectAtOnce) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("fogrig_token_e2e_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string db = (dir / "rig.db").string();
  test::ChildProcess sim(FOGRIG_CLI, {"sim", "--free-ports", "--speed", "1"});
  const auto line = sim.read_line(30s);
  ASSERT_TRUE(line) << "fogrig sim printed no endpoints line";
  const json ep = json::parse(*line);
  const std::string config = (dir / "fogrigd.json").string();
  std::ofstream(config)
      << json{{"db", db},
              {"imu", {{"device", ep["imu"]["device"]}}},
              {"http", {{"port", 0}}},
              {"auth",
               {{"tokens",
                 {{{"name", "root"}, {"role", "admin"}, {"sha256", core::sha256_hex(kSeedAdmin)}}}}}}}
             .dump();
  std::unique_ptr<test::ChildProcess> daemon;
  const std::string url = test::start_daemon(FOGRIGD, config, daemon);
  ASSERT_FALSE(url.empty()) << "fogrigd did not start";
  auto c = web::HttpClient::from_url(url);

  // Added beside the running daemon (no lock): its secret works on the next request.
  auto [code, out] = test::run_command(
      FOGRIG_CLI, {"token", "add", "--db", db, "--name", "otto", "--role", "operator"}, 60s);
  ASSERT_EQ(code, 0) << out;
  const std::string secret = last_line(out);
  ASSERT_EQ(secret.size(), 43u) << out;
  c.set_bearer_token(secret);
  auto r = c.get("/api/v1/whoami");
  ASSERT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(r.json()["name"], "otto");
  EXPECT_EQ(r.json()["role"], "operator");
  EXPECT_EQ(c.get("/api/v1/runs").status, 200);
  EXPECT_EQ(c.get("/api/v1/tokens").status, 403) << "operator is not admin";

  // A duplicate name and an unknown role are refused naming the option.
  auto [dcode, dout] =
      test::run_command(FOGRIG_CLI, {"token", "add", "--db", db, "--name", "otto", "--role", "viewer"}, 60s);
  EXPECT_EQ(dcode, 2);
  EXPECT_NE(dout.find("--name: a token named 'otto' already exists"), std::string::npos) << dout;
  auto [rcode, rout] =
      test::run_command(FOGRIG_CLI, {"token", "add", "--db", db, "--name", "x", "--role", "root"}, 60s);
  EXPECT_EQ(rcode, 2);
  EXPECT_NE(rout.find("--role:"), std::string::npos) << rout;

  // The list: both sources, never the secret or its hash.
  auto [lcode, lout] =
      test::run_command(FOGRIG_CLI, {"token", "list", "--db", db, "--config", config, "--json"}, 60s);
  ASSERT_EQ(lcode, 0) << lout;
  EXPECT_EQ(lout.find(secret), std::string::npos);
  EXPECT_EQ(lout.find(core::sha256_hex(secret)), std::string::npos);
  const auto tokens = json::parse(last_line(lout))["tokens"];
  ASSERT_EQ(tokens.size(), 2u) << lout;
  EXPECT_EQ(tokens[0]["name"], "root");
  EXPECT_EQ(tokens[0]["source"], "config");
  EXPECT_EQ(tokens[1]["name"], "otto");
  EXPECT_EQ(tokens[1]["source"], "database");
  EXPECT_EQ(tokens[1]["state"], "active");

  // Revoked through the CLI: the very next request is a 401.
  auto [vcode, vout] = test::run_command(FOGRIG_CLI, {"token", "revoke", "--db", db, "otto"}, 60s);
  ASSERT_EQ(vcode, 0) << vout;
  r = c.get("/api/v1/runs");
  EXPECT_EQ(r.status, 401) << r.body;
  EXPECT_EQ(r.json()["error"]["message"], "the bearer token has been revoked");

  // The admin sees the refused control request in the audit trail.
  EXPECT_EQ(c.post("/api/v1/runs/1/stop", json::object()).status, 401);
  c.set_bearer_token(kSeedAdmin);
  r = c.get("/api/v1/audit");
  ASSERT_EQ(r.status, 200) << r.body;
  ASSERT_FALSE(r.json()["entries"].empty()) << r.body;
  EXPECT_EQ(r.json()["entries"][0]["path"], "/api/v1/runs/1/stop");
  EXPECT_EQ(r.json()["entries"][0]["status"], 401);

  daemon->signal(SIGTERM);
  daemon->wait(20s);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace fogrig
