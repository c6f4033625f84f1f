// The daemon's lab uploader under the two process-level failures (docs/lab.md, "What happens
// when"): fogrigd (acquiring from `fogrig sim`) killed with SIGKILL inside upload batches and
// started again on the same database, and the lab's PostgreSQL frozen (SIGSTOP) while the
// daemon records a run. After each: the rig's every row and chunk is in the lab exactly once,
// byte for byte; during the freeze the run records every sample and the daemon still stops.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <fstream>
#include <iostream>
#include <memory>
#include <thread>

#include "lab/pg.hpp"
#include "lab/push.hpp"
#include "lab/testing/pg_server.hpp"
#include "lab/testing/rig_tables.hpp"
#include "storage/database.hpp"
#include "test/child_process.hpp"
#include "web/client.hpp"

namespace fogrig {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
// The daemon's whole shutdown (the run interrupted, the writer flushed) under a sanitizer build.
#if defined(__SANITIZE_THREAD__) || defined(__SANITIZE_ADDRESS__)
constexpr double kSanitizerSlowdown = 3.0;
#else
constexpr double kSanitizerSlowdown = 1.0;
#endif

struct LabRig {
  lab_testing::PgServer server;
  storage::testing::TempDir tmp;
  std::string db = tmp.file("rig.db");
  std::string config = tmp.file("fogrigd.json");
  std::unique_ptr<test::ChildProcess> sim;
  std::unique_ptr<test::ChildProcess> daemon;
  std::string url;

  void start_sim() {
    sim = std::make_unique<test::ChildProcess>(FOGRIG_CLI, std::vector<std::string>{"sim", "--free-ports"});
    const auto line = sim->read_line(30s);
    ASSERT_TRUE(line);
    const json ep = json::parse(*line);
    std::ofstream(config) << json{
        {"db", db},
        {"imu", {{"device", ep["imu"]["device"]}}},
        {"http", {{"port", 0}}},
        {"lab",
         {{"postgres", server.conninfo()},
          {"rig_id", "rig-k"},
          {"interval_s", 0.2},
          {"max_chunk_bytes", 65536},
          {"connect_timeout_s", 2},
          {"io_timeout_s", 1},
          {"statement_timeout_s",
           0.8}}}}.dump();
  }
  void start_daemon() {
    url = test::start_daemon(FOGRIGD, config, daemon);
    ASSERT_FALSE(url.empty());
  }
  json lab_state() {
    auto c = web::HttpClient::from_url(url);
    const auto r = c.get("/api/v1/rig");
    return r.status == 200 ? r.json() : json(nullptr);
  }
  // What the stopped daemon wrote after its last upload (a unit's identity reply landing while
  // the backlog drained: its last_seen) goes up with the daemon's next start: push it as that
  // start would before comparing. An empty backlog is a moment, not a promise about the stop.
  void push_the_rest() {
    lab::PushOptions o;
    o.rig_id = "rig-k";
    lab::LabPusher(db, server.conninfo(), o).push_all();
  }
};

bool skip_without_postgres() { return !lab_testing::postgres_bin_dir(); }

TEST(LabDaemon, KilledMidUploadItResumesOnRestartWithNothingDuplicatedOrLost) {
  if (skip_without_postgres()) GTEST_SKIP() << "no PostgreSQL binaries (scripts/install-deps installs them)";
  LabRig rig;
  {
    lab_test::RigBuilder b(rig.db);
    b.add_run(std::getenv("FOGRIG_LONG") ? 400'000 : 80'000, false, 1);  // 80 000: ~1.8 MB, ~28 batches
  }
  rig.start_sim();
  lab::PgConnection watch(rig.server.conninfo());
  // The uploader's session inside a transaction, with part of the chunks in: the kill lands in a batch.
  auto in_batch = [&] {
    return lab::cell(watch.exec("SELECT count(*) FROM pg_stat_activity WHERE backend_type = 'client backend' "
                                "AND pid <> pg_backend_pid() AND state IN ('active', 'idle in transaction')",
                                "activity"),
                     0, 0) != "0";
  };
  auto lab_chunks = [&] {
    try {
      return std::stoll(lab::cell(watch.exec("SELECT count(*) FROM sample_chunks", "chunks"), 0, 0));
    } catch (const lab::LabError&) {
      return 0LL;  // the schema is not there yet
    }
  };
  constexpr int kKills = 3;
  int in_batch_kills = 0;
  long long at_kill = 0;
  for (int k = 0; k < kKills; ++k) {
    rig.start_daemon();
    const long long before = at_kill;
    ASSERT_TRUE(test::eventually([&] { return lab_chunks() > before && in_batch(); }, 30s, 1ms))
        << "kill " << k << ": no batch in flight";
    rig.daemon->signal(SIGKILL);
    ASSERT_EQ(rig.daemon->wait(10s), std::optional<int>(128 + SIGKILL));
    ++in_batch_kills;
    at_kill = lab_chunks();
    std::cout << "[ lab kill ] kill " << k + 1 << ": inside a batch, " << at_kill << " chunks in the lab\n";
  }
  rig.start_daemon();
  ASSERT_TRUE(test::eventually(
      [&] {
        const json s = rig.lab_state();
        return s.is_object() && s["lab"]["backlog"].is_object() && s["lab"]["backlog"]["rows"] == 0 &&
               !s["lab"]["last_upload"].is_null();
      },
      60s, 50ms))
      << rig.lab_state().dump();
  rig.daemon->signal(SIGTERM);
  EXPECT_EQ(rig.daemon->wait(20s), std::optional<int>(0));
  EXPECT_EQ(in_batch_kills, kKills);
  rig.push_the_rest();
  lab_test::expect_lab_equals_rig(watch, rig.db, "rig-k");
}

TEST(LabDaemon, AFrozenLabStoreNeverHoldsAcquisitionOrTheDaemonsStop) {
  if (skip_without_postgres()) GTEST_SKIP() << "no PostgreSQL binaries (scripts/install-deps installs them)";
  LabRig rig;
  rig.start_sim();
  rig.start_daemon();
  {
    auto c = web::HttpClient::from_url(rig.url);
    const auto r = c.post("/api/v1/runs", {{"procedure", "noise"}, {"params", {{"duration_s", 3600}}}});
    ASSERT_EQ(r.status, 201) << r.body;
  }
  ASSERT_TRUE(test::eventually(
      [&] {
        const json s = rig.lab_state();
        return s.is_object() && !s["lab"]["last_upload"].is_null() && s["lab"]["connected"] == true;
      },
      30s, 50ms))
      << rig.lab_state().dump();
  rig.server.freeze();
  json s;
  ASSERT_TRUE(test::eventually(
      [&] {
        s = rig.lab_state();
        return s.is_object() && s["lab"]["consecutive_failures"].get<int>() >= 2;
      },
      20s, 100ms))
      << s.dump();
  const std::string err = s["lab"]["last_error"]["message"].get<std::string>();
  EXPECT_TRUE(err.find("io_timeout") != std::string::npos || err.find("connect_timeout") != std::string::npos)
      << err;
  EXPECT_FALSE(s["lab"]["connected"].get<bool>());
  EXPECT_EQ(s["units"][0]["index_gaps"].get<std::int64_t>(), 0) << s.dump();
  const auto frames_then = s["units"][0]["frames"].get<std::int64_t>();
  std::this_thread::sleep_for(1500ms);
  s = rig.lab_state();
  const auto frames_now = s["units"][0]["frames"].get<std::int64_t>();
  EXPECT_GT(frames_now, frames_then + 200) << "acquisition goes on (200 Hz) while the lab store hangs";
  EXPECT_EQ(s["units"][0]["index_gaps"].get<std::int64_t>(), 0) << s.dump();
  EXPECT_EQ(s["units"][0]["crc_errors"].get<std::int64_t>(), 0) << s.dump();
  std::cout << "[ lab hang ] while frozen: last_error \"" << err << "\"; frames " << frames_then << " -> "
            << frames_now << " in 1.5 s, index gaps " << s["units"][0]["index_gaps"] << "\n";
  // The daemon stops while the lab store hangs.
  const auto t0 = Clock::now();
  rig.daemon->signal(SIGTERM);
  EXPECT_EQ(rig.daemon->wait(20s), std::optional<int>(0));
  const double stop_s = std::chrono::duration<double>(Clock::now() - t0).count();
  std::cout << "[ figures ] fogrigd stopped in " << stop_s << " s with the lab store frozen\n";
  EXPECT_LT(stop_s, 1.0 * kSanitizerSlowdown);
  // No gap in what was recorded.
  {
    storage::Database d(rig.db);
    EXPECT_EQ(
        d.query_int("SELECT count(*) FROM (SELECT first_index, lag(last_index) OVER (PARTITION BY run_id, "
                    "stream ORDER BY first_index) AS prev FROM sample_chunks) WHERE prev IS NOT NULL AND "
                    "first_index != prev + 1"),
        0);
  }
  // SIGCONT, the daemon again: the backlog drains.
  rig.server.thaw();
  rig.start_daemon();
  ASSERT_TRUE(test::eventually(
      [&] {
        const json x = rig.lab_state();
        return x.is_object() && x["lab"]["backlog"].is_object() && x["lab"]["backlog"]["rows"] == 0 &&
               x["lab"]["consecutive_failures"] == 0 && !x["lab"]["last_upload"].is_null();
      },
      60s, 50ms))
      << rig.lab_state().dump();
  rig.daemon->signal(SIGTERM);
  EXPECT_EQ(rig.daemon->wait(20s), std::optional<int>(0));
  rig.push_the_rest();
  lab::PgConnection pg(rig.server.conninfo());
  lab_test::expect_lab_equals_rig(pg, rig.db, "rig-k");
}

}  // namespace
}  // namespace fogrig
