// `fogrig lab serve` end to end: the built CLI as a child process over a throwaway PostgreSQL
// cluster with one pushed rig; its {"url"} line, real HTTP, the refusals, SIGTERM.
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "core/sha256.hpp"
#include "lab/push.hpp"
#include "lab/testing/pg_server.hpp"
#include "lab/testing/rig_tables.hpp"
#include "lab_api/serve_api.hpp"
#include "web/auth.hpp"
#include "web/client.hpp"
#include "web/testing/tls_certs.hpp"

namespace fogrig::lab_api {
namespace {

// The CLI with `args`, stdout and stderr on one pipe.
class Cli {
 public:
  explicit Cli(const std::vector<std::string>& args) {
    int fds[2];
    if (::pipe(fds) != 0) throw std::runtime_error("pipe");
    pid_ = ::fork();
    if (pid_ == 0) {
      ::dup2(fds[1], 1);
      ::dup2(fds[1], 2);
      ::close(fds[0]);
      ::close(fds[1]);
      std::vector<char*> argv{const_cast<char*>(FOGRIG_CLI)};
      for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
      argv.push_back(nullptr);
      ::execv(FOGRIG_CLI, argv.data());
      ::_exit(127);
    }
    ::close(fds[1]);
    fd_ = fds[0];
  }
  ~Cli() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    ::close(fd_);
  }
  // The next line, or nullopt at EOF or after 15 s.
  std::optional<std::string> line() {
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(15);
    while (true) {
      if (const auto nl = buf_.find('\n'); nl != std::string::npos) {
        auto l = buf_.substr(0, nl);
        buf_.erase(0, nl + 1);
        return l;
      }
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now());
      if (left.count() <= 0) return std::nullopt;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) return std::nullopt;
      char b[4096];
      const auto n = ::read(fd_, b, sizeof b);
      if (n <= 0) return std::nullopt;
      buf_.append(b, static_cast<std::size_t>(n));
    }
  }
  int wait_exit() {
    int st = 0;
    ::waitpid(pid_, &st, 0);
    exited_ = true;
    return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  }
  void signal(int sig) { ::kill(pid_, sig); }

 private:
  pid_t pid_ = -1;
  int fd_ = -1;
  bool exited_ = false;
  std::string buf_;
};

TEST(LabServeCli, ServesTheLabOverHttpWithTokensAndStopsOnSigterm) {
  if (!lab_testing::postgres_bin_dir()) GTEST_SKIP() << "no PostgreSQL binaries under /usr/lib/postgresql";
  lab_testing::PgServer server;
  storage::testing::TempDir tmp;
  const auto db = tmp.file("rig.db");
  {
    lab_test::RigBuilder b(db);
    b.add_run(600, false, 1);
  }
  lab::PushOptions po;
  po.rig_id = "rig-cli";
  lab::LabPusher(db, server.conninfo(), po).push_all();

  const std::string viewer = web::random_token();
  const auto tokens = tmp.file("tokens.json");
  {
    std::ofstream f(tokens);
    f << nlohmann::json{{"tokens",
                         {{{"name", "v"}, {"role", "viewer"}, {"sha256", core::sha256_hex(viewer)}}}}}
             .dump();
  }
  Cli cli({"lab", "serve", "--postgres", server.url(), "--port", "0", "--token-file", tokens});
  std::optional<std::string> first;  // the JSON line (log lines may come before it)
  for (int i = 0; i < 20 && (!first || first->rfind("{", 0) != 0); ++i) first = cli.line();
  ASSERT_TRUE(first && first->rfind("{", 0) == 0) << "no JSON line from fogrig lab serve";
  const auto j = nlohmann::json::parse(*first);
  ASSERT_TRUE(j.contains("url")) << *first;
  auto c = web::HttpClient::from_url(j["url"].get<std::string>());
  EXPECT_EQ(c.get("/api/v1/health").status, 200);
  EXPECT_EQ(c.get("/api/v1/runs").status, 401);
  c.set_bearer_token(viewer);
  const auto runs = c.get("/api/v1/runs?rig=rig-cli");
  ASSERT_EQ(runs.status, 200) << runs.body;
  ASSERT_EQ(runs.json()["runs"].size(), 1u);
  EXPECT_EQ(runs.json()["runs"][0]["rig"], "rig-cli");
  const auto samples = c.get("/api/v1/rigs/rig-cli/runs/1/samples?max_points=3");
  ASSERT_EQ(samples.status, 200) << samples.body;
  EXPECT_EQ(samples.json()["count"].size(), 3u);
  // The built CLI's unit page, acceptance record and OpenAPI document.
  const auto unit = c.get("/api/v1/units/SN-1");
  ASSERT_EQ(unit.status, 200) << unit.body;
  EXPECT_EQ(unit.json()["rigs"][0]["rig"], "rig-cli");
  EXPECT_EQ(c.get("/api/v1/rigs/rig-cli/acceptances/1").status, 404);
  const auto doc = c.get("/api/v1/openapi.json");
  ASSERT_EQ(doc.status, 200);
  EXPECT_EQ(doc.body, LabApi::openapi_document());
  cli.signal(SIGTERM);
  EXPECT_EQ(cli.wait_exit(), 0);
}

// The first JSON line of the server (log lines may come before it), or "".
std::string url_line(Cli& cli) {
  for (int i = 0; i < 20; ++i) {
    const auto l = cli.line();
    if (!l) return "";
    if (l->rfind("{", 0) == 0) return nlohmann::json::parse(*l).value("url", std::string());
  }
  return "";
}

TEST(LabServeCli, ServesHttpsWithTheGivenCertificate) {
  if (!lab_testing::postgres_bin_dir()) GTEST_SKIP() << "no PostgreSQL binaries under /usr/lib/postgresql";
  lab_testing::PgServer server;
  storage::testing::TempDir tmp;
  const auto db = tmp.file("rig.db");
  {
    lab_test::RigBuilder b(db);
    b.add_run(300, false, 1);
  }
  lab::PushOptions po;
  po.rig_id = "rig-tls";
  lab::LabPusher(db, server.conninfo(), po).push_all();
  web::testing::TestCertificates certs;
  Cli cli({"lab", "serve", "--postgres", server.url(), "--port", "0", "--tls-cert", certs.server, "--tls-key",
           certs.server_key});
  const auto url = url_line(cli);
  ASSERT_EQ(url.rfind("https://127.0.0.1:", 0), 0u) << url;
  auto c = web::HttpClient::from_url(url, std::chrono::seconds(10), web::ClientTlsOptions{certs.ca, "", ""});
  const auto rigs = c.get("/api/v1/rigs");
  ASSERT_EQ(rigs.status, 200) << rigs.body;
  EXPECT_EQ(rigs.json()["rigs"][0]["rig"], "rig-tls");
  // The same port over plain HTTP gets no answer.
  auto plain = web::HttpClient::from_url("http://" + url.substr(8), std::chrono::seconds(5));
  EXPECT_THROW(plain.get("/api/v1/health"), web::ClientError);
  cli.signal(SIGINT);
  EXPECT_EQ(cli.wait_exit(), 0);
}

TEST(LabServeCli, RefusesAnOpenNonLoopbackBindAndAnUnreachableStore) {
  if (!lab_testing::postgres_bin_dir()) GTEST_SKIP() << "no PostgreSQL binaries under /usr/lib/postgresql";
  storage::testing::TempDir tmp;
  {
    Cli cli(
        {"lab", "serve", "--postgres", "host=" + tmp.file("none") + " user=postgres", "--bind", "0.0.0.0"});
    const auto l = cli.line();
    ASSERT_TRUE(l);
    EXPECT_NE(l->find("--token-file"), std::string::npos) << *l;
    EXPECT_EQ(cli.wait_exit(), 2);
  }
  {
    Cli cli({"lab", "serve", "--postgres", "host=" + tmp.file("none") + " user=postgres", "--port", "0"});
    const auto l = cli.line();
    ASSERT_TRUE(l);
    EXPECT_NE(l->find("cannot connect"), std::string::npos) << *l;
    EXPECT_EQ(cli.wait_exit(), 2);
  }
}

}  // namespace
}  // namespace fogrig::lab_api
