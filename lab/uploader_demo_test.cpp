// The uploader in the daemon, end to end: the built `fogrig demo --lab-postgres URL --rig-id ID`
// acquires a noise run on the virtual rig while a real throwaway PostgreSQL cluster is stopped
// and restarted under it. Acquisition is unaffected (no gap in the stored chunks), GET
// /api/v1/rig shows the error and a growing backlog, and after the restart the backlog drains:
// the lab holds every row and chunk of the rig database once, byte for byte.
#include <gtest/gtest.h>
#include <stdio.h>
#include <sys/wait.h>

#include <array>
#include <chrono>
#include <fstream>
#include <iostream>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "lab/pg.hpp"
#include "lab/testing/pg_server.hpp"
#include "lab/testing/rig_tables.hpp"
#include "storage/database.hpp"

namespace fogrig::lab {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

// The demo's output, read by a thread while the test polls its API.
class Demo {
 public:
  explicit Demo(const std::string& args) {
    pipe_ = popen((std::string("'") + FOGRIG_CLI + "' demo " + args + " 2>&1").c_str(), "r");
    reader_ = std::thread([this] {
      std::array<char, 4096> buf{};
      while (pipe_ && fgets(buf.data(), buf.size(), pipe_)) {
        std::lock_guard lk(mu_);
        out_ += buf.data();
      }
    });
  }
  ~Demo() { wait(); }
  int wait() {
    if (reader_.joinable()) reader_.join();
    if (pipe_) {
      const int st = pclose(pipe_);
      pipe_ = nullptr;
      code_ = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    }
    return code_;
  }
  std::string out() const {
    std::lock_guard lk(mu_);
    return out_;
  }
  // The API's base URL from the demo's first line ("… · API http://127.0.0.1:PORT").
  std::string url() const {
    const auto o = out();
    const auto at = o.find("API http://");
    if (at == std::string::npos) return {};
    const auto end = o.find('\n', at);
    return end == std::string::npos ? std::string{} : o.substr(at + 4, end - at - 4);
  }

 private:
  FILE* pipe_ = nullptr;
  std::thread reader_;
  mutable std::mutex mu_;
  std::string out_;
  int code_ = -1;
};

json get_json(const std::string& url) {
  FILE* p = popen(("curl -s -m 5 '" + url + "'").c_str(), "r");
  if (!p) return nullptr;
  std::string body;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) body.append(buf.data(), n);
  pclose(p);
  return json::parse(body, nullptr, false);
}

template <class F>
bool eventually(F f, std::chrono::milliseconds limit) {
  const auto until = Clock::now() + limit;
  while (Clock::now() < until) {
    if (f()) return true;
    std::this_thread::sleep_for(100ms);
  }
  return f();
}

TEST(LabUploaderDemo, AnOutageDuringARunLeavesAcquisitionAloneAndTheBacklogDrains) {
  if (!lab_testing::postgres_bin_dir())
    GTEST_SKIP() << "no PostgreSQL binaries under /usr/lib/postgresql (scripts/install-deps installs them)";
  if (std::system("command -v curl >/dev/null") != 0) GTEST_SKIP() << "no curl";
  lab_testing::PgServer server;
  storage::testing::TempDir tmp;
  const auto db = tmp.file("rig.db");
  // 450 s of rig time at 20× real time: ~23 s of wall time, so the run still writes while the
  // store is down even on a loaded machine (the backlog must grow then).
  Demo demo("--param duration_s=450 --speed 20 --port 0 --exit --quiet --db '" + db + "' --lab-postgres '" +
            server.conninfo() + "' --rig-id rig-e2e --lab-backoff-max 2");
  ASSERT_TRUE(eventually([&] { return demo.out().find("run 1: noise started") != std::string::npos; }, 60s))
      << demo.out();
  const std::string rig_url = demo.url() + "/api/v1/rig";
  json rig;
  auto lab = [&] {
    rig = get_json(rig_url);
    return rig.is_object() ? rig["lab"] : json(nullptr);
  };
  ASSERT_TRUE(eventually([&] { return lab().is_object() && !lab()["last_upload"].is_null(); }, 20s)) << rig;
  EXPECT_TRUE(lab()["enabled"].get<bool>());
  EXPECT_EQ(lab()["rig_id"], "rig-e2e");

  server.stop();
  ASSERT_TRUE(eventually([&] { return lab()["consecutive_failures"].get<int>() >= 1; }, 15s)) << rig;
  json l = lab();
  EXPECT_FALSE(l["connected"].get<bool>());
  ASSERT_TRUE(l["last_error"].is_object()) << l;
  EXPECT_NE(l["last_error"]["message"].get<std::string>().find("lab store"), std::string::npos) << l;
  const auto rows_then = l["backlog"]["rows"].get<std::int64_t>();
  ASSERT_TRUE(eventually([&] { return lab()["backlog"]["rows"].get<std::int64_t>() > rows_then; }, 10s))
      << "the backlog grows: " << rig;
  l = lab();
  const auto backlog_rows = l["backlog"]["rows"].get<std::int64_t>();
  const auto backlog_bytes = l["backlog"]["chunk_bytes"].get<std::int64_t>();
  const auto lock_waits_during = rig["storage"]["lock_waits"].get<std::int64_t>();
  EXPECT_EQ(rig["units"][0]["index_gaps"].get<std::int64_t>(), 0) << rig;
  const auto metrics_cmd = "curl -s -m 5 '" + demo.url() + "/metrics' | grep -c '^fogrig_lab_'";
  EXPECT_EQ(std::system((metrics_cmd + " >/dev/null").c_str()), 0) << "no fogrig_lab_ metrics";

  server.start();
  const auto t0 = Clock::now();
  // Drained: the uploader connected again and its backlog reached 0 while the run went on — or,
  // where the upload is slower than the run's production (a sanitizer on a loaded machine), the
  // demo flushed it at the run's end before exiting; either way the lab must then hold every row
  // (checked below).
  ASSERT_TRUE(eventually(
      [&] {
        const json x = lab();
        if (x.is_object() && x["consecutive_failures"].get<int>() == 0 && x["backlog"]["rows"] == 0)
          return true;
        return demo.out().find("lab: uploaded as rig rig-e2e") != std::string::npos;
      },
      // The next attempt is at most a backoff away (--lab-backoff-max 2: 2 s; with the default
      // 60 s a 90 s wait was missed once under ASan), then the drain.
      90s))
      << rig;
  const double drain_s = std::chrono::duration<double>(Clock::now() - t0).count();
  // The demo may have flushed and exited already: then its last /rig answer is not an object.
  const bool rig_seen = rig.is_object() && rig.contains("storage");
  std::cout << "[ figures ] backlog at restart " << backlog_rows << " rows, " << backlog_bytes
            << " chunk bytes; drained in " << drain_s << " s (after the uploader's backoff"
            << (rig_seen ? "" : "; flushed by the demo at its exit") << "); writer lock waits "
            << lock_waits_during << " during the outage, "
            << (rig_seen ? rig["storage"]["lock_waits"] : json("n/a")) << " after, max "
            << (rig_seen ? rig["storage"]["lock_wait_max_ms"] : json("n/a")) << " ms\n";

  EXPECT_EQ(demo.wait(), 0) << demo.out();
  EXPECT_NE(demo.out().find("lab: uploaded as rig rig-e2e"), std::string::npos) << demo.out();
  // No gap: each stream's chunks follow one another.
  {
    storage::Database d(db);
    EXPECT_EQ(
        d.query_int("SELECT count(*) FROM (SELECT first_index, lag(last_index) OVER (PARTITION BY run_id, "
                    "stream ORDER BY first_index) AS prev FROM sample_chunks) WHERE prev IS NOT NULL AND "
                    "first_index != prev + 1"),
        0);
    EXPECT_GT(d.query_int("SELECT count(*) FROM sample_chunks"), 10);
    EXPECT_EQ(d.query_int("SELECT count(*) FROM runs WHERE status = 'completed'"), 1);
  }
  PgConnection pg(server.conninfo());
  lab_test::expect_lab_equals_rig(pg, db, "rig-e2e");
  EXPECT_EQ(cell(pg.exec("SELECT status FROM runs WHERE rig_id = 'rig-e2e'", "status"), 0, 0), "completed");
}

TEST(LabUploaderDemo, ABadLabConfigIsAnErrorNamingTheKey) {
  storage::testing::TempDir tmp;
  const json imu = {{"device", "/dev/null"}};
  const std::vector<std::pair<json, std::string>> cases = {
      {{{"postgres", "host=x"}}, "lab.rig_id: is required"},
      {{{"rig_id", "rig-a"}}, "lab.postgres: is required"},
      {{{"postgres", "host=x"}, {"rig_id", "rig a"}}, "lab.rig_id: must be 1..64 of"},
      {{{"postgres", "host=x"}, {"rig_id", "rig-a"}, {"interval_s", 0}}, "lab.interval_s: must be > 0"},
      {{{"postgres", "host=x"}, {"rig_id", "rig-a"}, {"max_chunk_bytes", 10}},
       "lab.max_chunk_bytes: must be"},
      {{{"postgres", "host=x"}, {"rig_id", "rig-a"}, {"intervall_s", 5}}, "lab.intervall_s: unknown key"},
      {{{"postgres", "host=x"}, {"rig_id", "rig-a"}, {"io_timeout_s", 0}},
       "lab.io_timeout_s: must be 0.1..86400"},
      {{{"postgres", "host=x"}, {"rig_id", "rig-a"}, {"connect_timeout_s", 0}},
       "lab.connect_timeout_s: must be 1..600"},
      {{{"postgres", "host=x"}, {"rig_id", "rig-a"}, {"statement_timeout_s", -1}},
       "lab.statement_timeout_s: must be 0.1..86400"},
      {{{"postgres", "host=x"}, {"rig_id", "rig-a"}, {"backoff_max_s", 0}},
       "lab.backoff_max_s: must be 0.1..3600"},
      {{{"postgres", "host=x"}, {"rig_id", "rig-a"}, {"backoff_min_s", 5}, {"backoff_max_s", 2}},
       "lab.backoff_max_s: must be ≥ backoff_min_s (5 s; got 2 s)"},
  };
  for (const auto& [lab, message] : cases) {
    const auto config = tmp.file("fogrigd.json");
    std::ofstream(config) << json{{"db", tmp.file("x.db")}, {"imu", imu}, {"lab", lab}}.dump();
    FILE* p = popen((std::string("'") + FOGRIGD + "' --config '" + config + "' 2>&1").c_str(), "r");
    ASSERT_TRUE(p);
    std::string out;
    std::array<char, 4096> buf{};
    std::size_t n = 0;
    while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) out.append(buf.data(), n);
    const int st = pclose(p);
    EXPECT_EQ(WIFEXITED(st) ? WEXITSTATUS(st) : -1, 2) << lab.dump() << "\n" << out;
    EXPECT_NE(out.find("daemon config: " + message), std::string::npos) << lab.dump() << "\n" << out;
  }
}

}  // namespace
}  // namespace fogrig::lab
