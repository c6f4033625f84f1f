// `fogrig lab push` end to end: the built CLI against a throwaway PostgreSQL cluster.
#include <gtest/gtest.h>
#include <stdio.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <memory>
#include <string>

#include "lab/pg.hpp"
#include "lab/testing/pg_server.hpp"
#include "lab/testing/rig_tables.hpp"
#include "storage/database_lock.hpp"

namespace fogrig::lab {
namespace {

struct Ran {
  int code = -1;
  std::string out;  // stdout and stderr
};

Ran run(const std::string& args) {
  Ran r;
  const std::string cmd = std::string("'") + FOGRIG_CLI + "' " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

TEST(LabPushCli, PushesOnceReportsAndFailsCleanly) {
  if (!lab_testing::postgres_bin_dir())
    GTEST_SKIP() << "no PostgreSQL binaries under /usr/lib/postgresql (scripts/install-deps installs them)";
  lab_testing::PgServer server;
  storage::testing::TempDir tmp;
  const auto db = tmp.file("rig.db");
  {
    lab_test::RigBuilder b(db);
    b.add_run(900, false, 1);
    b.add_acceptance(b.add_run(400, false, 2));
  }
  const std::string url = server.url();
  // A refused connection: one line, exit 2, no position written.
  const auto bad = run("lab push --db '" + db + "' --postgres 'host=" + tmp.file("nothing") +
                       " user=postgres' --rig-id rig-a");
  EXPECT_EQ(bad.code, 2) << bad.out;
  EXPECT_NE(bad.out.find("cannot connect to the lab store"), std::string::npos) << bad.out;
  EXPECT_EQ(std::count(bad.out.begin(), bad.out.end(), '\n'), 1) << bad.out;
  {
    storage::Database d(db);
    EXPECT_EQ(d.query_int("SELECT count(*) FROM lab_uploads"), 0);
  }
  const auto first = run("lab push --db '" + db + "' --postgres '" + url + "' --rig-id rig-a");
  ASSERT_EQ(first.code, 0) << first.out;
  EXPECT_NE(first.out.find("backlog: 0 rows, 0 chunk bytes"), std::string::npos) << first.out;
  EXPECT_NE(first.out.find("acceptances"), std::string::npos) << first.out;
  PgConnection pg(server.conninfo());
  lab_test::expect_lab_equals_rig(pg, db, "rig-a");
  const auto second = run("lab push --json --db '" + db + "' --postgres '" + url + "' --rig-id rig-a");
  ASSERT_EQ(second.code, 0) << second.out;
  const auto j = nlohmann::json::parse(second.out);
  EXPECT_EQ(j.at("chunk_bytes_sent"), 0);
  EXPECT_EQ(j.at("backlog_rows"), 0);
  for (const auto& [name, t] : j.at("tables").items()) EXPECT_EQ(t.at("written"), 0) << name;
  // Beside a process holding the database (a daemon): refused, naming the holder.
  {
    storage::DatabaseLock held(db, "fogrigd");
    const auto busy = run("lab push --db '" + db + "' --postgres '" + url + "' --rig-id rig-a");
    EXPECT_EQ(busy.code, 2) << busy.out;
    EXPECT_NE(busy.out.find("fogrigd"), std::string::npos) << busy.out;
  }
  // A newer lab schema: refused, named.
  pg.exec("INSERT INTO lab_schema_version(version) VALUES (7)", "newer");
  const auto newer = run("lab push --db '" + db + "' --postgres '" + url + "' --rig-id rig-a");
  EXPECT_EQ(newer.code, 2) << newer.out;
  EXPECT_NE(newer.out.find("schema version 7, newer than this build"), std::string::npos) << newer.out;
}

// A real run of the virtual rig (`fogrig demo`: the daemon, the engine, the sample writer),
// pushed by the CLI and read back from the lab byte for byte.
TEST(LabPushCli, AVirtualRigRunArrivesByteForByte) {
  if (!lab_testing::postgres_bin_dir())
    GTEST_SKIP() << "no PostgreSQL binaries under /usr/lib/postgresql (scripts/install-deps installs them)";
  lab_testing::PgServer server;
  storage::testing::TempDir tmp;
  const auto db = tmp.file("demo.db");
  const auto demo = run("demo --param duration_s=60 --speed max --exit --quiet --port 0 --db '" + db + "'");
  ASSERT_EQ(demo.code, 0) << demo.out;
  const auto push =
      run("lab push --json --db '" + db + "' --postgres '" + server.url() + "' --rig-id virtual-1");
  ASSERT_EQ(push.code, 0) << push.out;
  const auto j = nlohmann::json::parse(push.out);
  EXPECT_EQ(j.at("tables").at("runs").at("written"), 1);
  EXPECT_GT(j.at("tables").at("sample_chunks").at("written"), 50);  // 60 s at 200 Hz, 200 per chunk
  EXPECT_GT(j.at("tables").at("events").at("written"), 0);
  EXPECT_EQ(j.at("backlog_rows"), 0);
  PgConnection pg(server.conninfo());
  lab_test::expect_lab_equals_rig(pg, db, "virtual-1");
}

}  // namespace
}  // namespace fogrig::lab
