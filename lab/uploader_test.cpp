// The background uploader: its backoff and status (pure), and on a real throwaway PostgreSQL
// cluster (lab/testing/pg_server.hpp): it uploads everything, shows an outage (error, growing
// backlog) and drains the backlog after it, with every row present once, byte for byte; stop()
// is prompt even with a batch blocked in the lab store.
#include "lab/uploader.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <iostream>
#include <memory>
#include <thread>

#include "lab/pg.hpp"
#include "lab/testing/pg_server.hpp"
#include "lab/testing/rig_tables.hpp"

namespace fogrig::lab {
namespace {

using namespace std::chrono_literals;
using lab_test::RigBuilder;

TEST(LabUploaderBackoff, DoublesFromTheMinimumUpToTheMaximum) {
  const auto d = [](int n) { return backoff_delay(n, 1000ms, 60000ms).count(); };
  EXPECT_EQ(d(0), 0);
  EXPECT_EQ(d(1), 1000);
  EXPECT_EQ(d(2), 2000);
  EXPECT_EQ(d(3), 4000);
  EXPECT_EQ(d(6), 32000);
  EXPECT_EQ(d(7), 60000);
  EXPECT_EQ(d(1000), 60000);  // no overflow
  EXPECT_EQ(backoff_delay(3, 300ms, 1000ms).count(), 1000);
}

TEST(LabUploaderStatus, JsonShowsEveryFieldAndNullsForWhatIsNotKnown) {
  UploaderStatus off;
  EXPECT_EQ(off.to_json(), nlohmann::json({{"enabled", false}}));
  UploaderStatus s;
  s.enabled = true;
  s.rig_id = "rig-a";
  EXPECT_TRUE(s.to_json()["last_upload"].is_null());
  EXPECT_TRUE(s.to_json()["last_error"].is_null());
  EXPECT_TRUE(s.to_json()["backlog"].is_null());
  EXPECT_TRUE(s.to_json()["lab_id"].is_null());
  s.last_upload = std::chrono::system_clock::time_point(std::chrono::milliseconds(1'766'282'400'250));
  s.last_error = "cannot connect to the lab store: refused";
  s.last_error_at = s.last_upload;
  s.backlog = Backlog{12, 3456};
  s.rows_sent = 7;
  s.consecutive_failures = 2;
  const auto j = s.to_json();
  EXPECT_EQ(j["rig_id"], "rig-a");
  EXPECT_EQ(j["last_upload"], "2025-12-21T02:00:00.250Z");
  EXPECT_EQ(j["last_error"]["message"], "cannot connect to the lab store: refused");
  EXPECT_EQ(j["last_error"]["time"], "2025-12-21T02:00:00.250Z");
  EXPECT_EQ(j["backlog"]["rows"], 12);
  EXPECT_EQ(j["backlog"]["chunk_bytes"], 3456);
  EXPECT_EQ(j["pushed"]["rows_sent"], 7);
  EXPECT_EQ(j["consecutive_failures"], 2);
  EXPECT_FALSE(j["connected"].get<bool>());
}

TEST(LabUploaderOptions, ABadRigIdFailsTheStart) {
  UploaderOptions o;
  o.db_path = "/nonexistent/rig.db";
  o.conninfo = "host=/nonexistent";
  o.push.rig_id = "rig a";
  EXPECT_THROW(LabUploader{o}, std::invalid_argument);
}

class LabUploaderPg : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!lab_testing::postgres_bin_dir())
      GTEST_SKIP() << "no PostgreSQL binaries under /usr/lib/postgresql (scripts/install-deps installs them)";
    server = std::make_unique<lab_testing::PgServer>();
    db = tmp.file("rig.db");
  }
  UploaderOptions options() {
    UploaderOptions o;
    o.db_path = db;
    o.conninfo = server->conninfo() + " connect_timeout=2";
    o.push.rig_id = "rig-a";
    o.interval = 100ms;
    o.backoff_min = 100ms;
    o.backoff_max = 400ms;
    return o;
  }
  template <class F>
  static bool eventually(F f, std::chrono::milliseconds limit = 20s) {
    const auto until = std::chrono::steady_clock::now() + limit;
    while (std::chrono::steady_clock::now() < until) {
      if (f()) return true;
      std::this_thread::sleep_for(20ms);
    }
    return f();
  }
  std::unique_ptr<lab_testing::PgServer> server;
  storage::testing::TempDir tmp;
  std::string db;
};

TEST_F(LabUploaderPg, UploadsEverythingThenRidesOutAnOutageAndDrainsTheBacklog) {
  {
    RigBuilder b(db);
    b.add_run(1500, false, 1);
  }
  LabUploader up(options());
  ASSERT_TRUE(up.flush(20s)) << up.status().last_error;
  auto st = up.status();
  EXPECT_TRUE(st.connected);
  EXPECT_FALSE(st.lab_id.empty());
  ASSERT_TRUE(st.backlog);
  EXPECT_EQ(st.backlog->rows, 0);
  EXPECT_TRUE(st.last_upload);
  EXPECT_GT(st.chunk_bytes_sent, 1000);
  EXPECT_EQ(st.consecutive_failures, 0);
  {
    PgConnection pg(server->conninfo());
    lab_test::expect_lab_equals_rig(pg, db, "rig-a");
  }

  // The lab store goes away: the uploader records the error and backs off; the rig keeps
  // writing, and the backlog (read from the rig database alone) grows.
  server->stop();
  ASSERT_TRUE(eventually([&] { return up.status().consecutive_failures >= 1; }));
  {
    RigBuilder b(db);
    b.add_run(900, false, 2);
  }
  ASSERT_TRUE(eventually([&] {
    const auto s = up.status();
    return s.backlog && s.backlog->rows > 0 && s.backlog->chunk_bytes > 0;
  }));
  st = up.status();
  EXPECT_FALSE(st.connected);
  EXPECT_NE(st.last_error.find("lab store"), std::string::npos) << st.last_error;
  EXPECT_TRUE(st.last_error_at);
  EXPECT_GE(st.errors_total, 1);
  const auto during = st.backlog->rows;
  {
    RigBuilder b(db);
    b.add_run(40'000, false, 3);  // ~200 s at 200 Hz on two streams: a backlog worth timing
  }
  ASSERT_TRUE(eventually([&] { return up.status().backlog->rows > during; })) << "the backlog grows";

  // Back: the backlog drains to 0 and the lab holds everything once, byte for byte.
  const auto backlog = *up.status().backlog;
  server->start();
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(up.flush(30s)) << up.status().last_error;
  const double drain_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "[ figures ] backlog " << backlog.rows << " rows, " << backlog.chunk_bytes
            << " chunk bytes drained in " << drain_s << " s after the restart (incl. ≤ 0.4 s backoff): "
            << static_cast<double>(backlog.chunk_bytes) / 1e6 / drain_s << " MB/s\n";
  st = up.status();
  EXPECT_TRUE(st.connected);
  EXPECT_EQ(st.backlog->rows, 0);
  EXPECT_EQ(st.backlog->chunk_bytes, 0);
  EXPECT_EQ(st.consecutive_failures, 0);
  EXPECT_FALSE(st.last_error.empty()) << "the last error stays visible";
  PgConnection pg(server->conninfo());
  lab_test::expect_lab_equals_rig(pg, db, "rig-a");
  EXPECT_EQ(cell(pg.exec("SELECT count(*) FROM runs", "count"), 0, 0), "3");
}

TEST_F(LabUploaderPg, StopIsPromptWhileABatchIsBlockedInTheLabStore) {
  {
    RigBuilder b(db);
    b.add_run(300, false, 1);
  }
  LabUploader up(options());
  ASSERT_TRUE(up.flush(20s)) << up.status().last_error;
  // Another session holds the lab's runs table: the next batch blocks on its upsert.
  PgConnection holder(server->conninfo());
  holder.exec("BEGIN; LOCK TABLE runs IN ACCESS EXCLUSIVE MODE", "lock");
  {
    RigBuilder b(db);
    b.add_run(300, false, 2);
  }
  // The uploader's next round starts and waits on the lock (a backend waiting on a lock).
  ASSERT_TRUE(eventually(
      [&] {
        return cell(holder.exec("SELECT count(*) FROM pg_stat_activity WHERE wait_event_type = 'Lock'",
                                "waiting"),
                    0, 0) != "0";
      },
      10s));
  EXPECT_EQ(up.status().consecutive_failures, 0) << up.status().last_error;
  const auto t0 = std::chrono::steady_clock::now();
  up.stop();
  const auto took = std::chrono::steady_clock::now() - t0;
  EXPECT_LT(took, 1s) << "stop() waited " << std::chrono::duration<double>(took).count() << " s";
  EXPECT_FALSE(up.status().connected);
  holder.exec("ROLLBACK", "unlock");
  // Nothing of the interrupted batch moved the position: a new uploader sends it all.
  LabUploader again(options());
  ASSERT_TRUE(again.flush(20s)) << again.status().last_error;
  lab_test::expect_lab_equals_rig(holder, db, "rig-a");
}

TEST_F(LabUploaderPg, AnUnreachableLabIsRetriedWithBackoffAndTheWholeDatabaseIsBacklog) {
  {
    RigBuilder b(db);
    b.add_run(300, false, 1);
  }
  auto o = options();
  o.conninfo = "host=" + tmp.file("nowhere") + " user=postgres connect_timeout=1";
  LabUploader up(o);
  ASSERT_TRUE(eventually([&] { return up.status().consecutive_failures >= 2; }));
  const auto st = up.status();
  EXPECT_NE(st.last_error.find("cannot connect"), std::string::npos) << st.last_error;
  ASSERT_TRUE(st.backlog);
  EXPECT_GT(st.backlog->rows, 0);  // never uploaded: everything is backlog
  EXPECT_FALSE(up.flush(300ms));
}

}  // namespace
}  // namespace fogrig::lab
