// One daemon per database, end to end through the CLI: while `fogrig demo` runs a procedure on
// a database, a second demo, fogrigd and the writing commands refuse to start on it, naming the
// database and the holder, and change nothing; the read-only commands keep working beside it.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <regex>

#include "storage/run_store.hpp"
#include "test/child_process.hpp"

namespace fogrig {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

class DbLockE2E : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("fogrig_dblock_e2e_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

TEST_F(DbLockE2E, ASecondWriterOnAHeldDatabaseRefusesAndChangesNothing) {
  const std::string db = path("x.db");
  // Real time (speed 1): the run stays active for the whole test.
  test::ChildProcess first(FOGRIG_CLI,
                           {"demo", "--param", "duration_s=600", "--speed", "1", "--port", "0", "--db", db});
  bool started = false;
  for (int i = 0; i < 200 && !started; ++i) {
    auto line = first.read_line(60s);
    ASSERT_TRUE(line) << "the first demo ended before its run started";
    started = line->find("run 1: noise started") != std::string::npos;
  }
  ASSERT_TRUE(started);
  // The run record goes from planned to running once the engine's run thread has begun.
  ASSERT_TRUE(test::eventually(
      [&] {
        const auto r = storage::RunStore(db).get_run(1);
        return r && r->status == storage::RunStatus::running;
      },
      30s));
  const auto events_before = storage::RunStore(db).events(1).size();

  const std::string holder = "fogrig demo (pid " + std::to_string(first.pid());
  auto expect_refused = [&](const std::vector<std::string>& args, const std::string& what) {
    auto [code, out] = test::run_command(FOGRIG_CLI, args, 120s);
    EXPECT_NE(code, 0) << what << ": " << out;
    EXPECT_NE(out.find("database " + db + " is in use by " + holder), std::string::npos)
        << what << ": " << out;
  };
  expect_refused({"demo", "--param", "duration_s=10", "--speed", "max", "--exit", "--port", "0", "--db", db},
                 "a second demo");
  expect_refused({"analyze", "noise", "--run", "1", "--db", db}, "analyze storing its result");

  // fogrigd on the same database: refused before it opens anything (its serial device does not
  // exist, which it would only notice later).
  const std::string config = path("fogrigd.json");
  std::ofstream(config) << json{
      {"db", db},
      {"imu", {{"device", path("no-such-tty")}}},
      {"http", {{"port", 0}}}}.dump();
  auto [dcode, dout] = test::run_command(FOGRIGD, {"--config", config}, 60s);
  EXPECT_NE(dcode, 0) << dout;

  // Nothing changed: the first run is still running (not marked interrupted), no second run.
  storage::RunStore store(db);
  const auto after = store.get_run(1);
  ASSERT_TRUE(after);
  EXPECT_EQ(after->status, storage::RunStatus::running) << after->reason;
  EXPECT_FALSE(store.get_run(2)) << "the refused demo created a run";
  for (const auto& e : store.events(1))
    EXPECT_EQ(e.message.find("interrupted"), std::string::npos) << e.message;
  EXPECT_GE(store.events(1).size(), events_before);

  // Read-only commands work beside the holder.
  auto [rcode, rout] = test::run_command(FOGRIG_CLI, {"runs", "--db", db}, 60s);
  EXPECT_EQ(rcode, 0) << rout;
  EXPECT_NE(rout.find("running"), std::string::npos) << rout;

  // Once the holder is gone the database is free again.
  first.signal(SIGKILL);
  first.wait(20s);
  auto [ncode, nout] = test::run_command(
      FOGRIG_CLI, {"demo", "--param", "duration_s=10", "--speed", "max", "--exit", "--port", "0", "--db", db},
      300s);
  EXPECT_EQ(ncode, 0) << nout;
  EXPECT_NE(nout.find("run 2 (noise) completed"), std::string::npos) << nout;
}

}  // namespace
}  // namespace fogrig
