// The change listener on a real throwaway PostgreSQL: every kind of write to runs (a push's
// upsert, an UPDATE, a DELETE by hand) moves the generation once it commits, a write elsewhere
// does not, an open transaction's write only at its commit; a server stopped, restarted or
// frozen stops the listening (nobody may trust the generation then) and it resumes with a new
// generation.
#include "lab/change_listener.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <memory>
#include <thread>

#include "lab/lab_schema.hpp"
#include "lab/pg.hpp"
#include "lab/testing/eventually.hpp"
#include "lab/testing/pg_server.hpp"

namespace fogrig::lab {
namespace {

using namespace std::chrono_literals;

using lab_testing::eventually;

class LabChangeListenerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!lab_testing::postgres_bin_dir())
      GTEST_SKIP() << "no PostgreSQL binaries under /usr/lib/postgresql (scripts/install-deps installs them)";
    server = std::make_unique<lab_testing::PgServer>();
    PgConnection pg(server->conninfo());
    migrate_lab(pg);
  }
  static LabChangeListener::Options quick() {
    LabChangeListener::Options o;
    o.heartbeat_ms = 200;
    o.io_timeout_ms = 500;
    o.retry_ms = 100;
    return o;
  }
  void insert_run(PgConnection& pg, int id) {
    pg.exec_params(
        "INSERT INTO runs VALUES ('rig-a', $1, 'noise', '{}', 'null', 'null', 'null', 'running', "
        "'2026-12-21T00:00:00.000Z', '', '', '', '', '{}') ON CONFLICT (rig_id, id) DO UPDATE SET "
        "status = excluded.status",
        {std::to_string(id)}, "a run");
  }
  std::unique_ptr<lab_testing::PgServer> server;
};

TEST_F(LabChangeListenerTest, EveryWriteToTheRunsMovesTheGenerationOnceItCommits) {
  LabChangeListener listener(server->conninfo(), quick());
  ASSERT_TRUE(listener.wait_listening(5s)) << listener.status().last_error;
  PgConnection pg(server->conninfo());

  auto g = listener.generation();
  insert_run(pg, 1);  // the upsert of a push: an insert
  ASSERT_TRUE(eventually([&] { return listener.generation() > g; }));
  g = listener.generation();
  insert_run(pg, 1);  // and its update
  ASSERT_TRUE(eventually([&] { return listener.generation() > g; }));
  g = listener.generation();
  pg.exec("UPDATE runs SET reason = 'by hand'", "an update by hand");
  ASSERT_TRUE(eventually([&] { return listener.generation() > g; }));
  g = listener.generation();
  pg.exec("DELETE FROM runs WHERE id = 1", "a delete by hand");
  ASSERT_TRUE(eventually([&] { return listener.generation() > g; }));

  // A write to another table is no change of the run list (heartbeats included).
  g = listener.generation();
  pg.exec("INSERT INTO rigs VALUES ('rig-a', now()) ON CONFLICT (rig_id) DO UPDATE SET last_upload = now()",
          "a rig's upload time");
  std::this_thread::sleep_for(600ms);  // three heartbeats
  EXPECT_EQ(listener.generation(), g);

  // In an open transaction the write is not a change yet: only its commit is.
  pg.exec("BEGIN", "a transaction");
  insert_run(pg, 2);
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(listener.generation(), g);
  pg.exec("COMMIT", "its commit");
  EXPECT_TRUE(eventually([&] { return listener.generation() > g; }));
  // And a rolled-back one never is.
  g = listener.generation();
  pg.exec("BEGIN", "a transaction");
  insert_run(pg, 3);
  pg.exec("ROLLBACK", "its rollback");
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(listener.generation(), g);

  const auto s = listener.status();
  EXPECT_TRUE(s.listening);
  EXPECT_GE(s.notifications, 5u);
  EXPECT_EQ(s.connections, 1u);
}

TEST_F(LabChangeListenerTest, AServerStoppedOrFrozenStopsTheListeningUntilItIsBack) {
  LabChangeListener listener(server->conninfo(), quick());
  ASSERT_TRUE(listener.wait_listening(5s));
  auto g = listener.generation();

  server->stop();
  ASSERT_TRUE(eventually([&] { return !listener.listening(); }));
  EXPECT_GT(listener.generation(), g);
  EXPECT_FALSE(listener.status().last_error.empty());
  server->start();
  ASSERT_TRUE(eventually([&] { return listener.listening(); }, 10s)) << listener.status().last_error;
  EXPECT_EQ(listener.status().connections, 2u);
  // Changes are seen again.
  g = listener.generation();
  {
    PgConnection pg(server->conninfo());
    insert_run(pg, 7);
  }
  ASSERT_TRUE(eventually([&] { return listener.generation() > g; }));

  // A server that hangs answers no heartbeat: not listening within heartbeat + I/O timeout.
  server->freeze();
  const auto frozen = std::chrono::steady_clock::now();
  const bool lost = eventually([&] { return !listener.listening(); }, 5s);
  const auto took = std::chrono::steady_clock::now() - frozen;
  server->thaw();
  ASSERT_TRUE(lost);
  EXPECT_LT(took, 2s);
  ASSERT_TRUE(eventually([&] { return listener.listening(); }, 10s)) << listener.status().last_error;
  EXPECT_EQ(listener.status().connections, 3u);
}

TEST_F(LabChangeListenerTest, AStoreThatCannotBeReachedIsRetriedAndTheDestructorIsPrompt) {
  server->stop();
  std::unique_ptr<LabChangeListener> listener =
      std::make_unique<LabChangeListener>(server->conninfo(), quick());
  EXPECT_FALSE(listener->wait_listening(300ms));
  EXPECT_TRUE(eventually([&] { return !listener->status().last_error.empty(); }));
  server->start();
  EXPECT_TRUE(eventually([&] { return listener->listening(); }, 10s)) << listener->status().last_error;
  const auto t0 = std::chrono::steady_clock::now();
  listener.reset();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s);
}

}  // namespace
}  // namespace fogrig::lab
