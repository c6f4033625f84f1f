// Eight rigs uploading at once into one lab store: one real run of the virtual rig (`fogrig
// demo`: daemon, engine, sample writer), copied into eight rig databases, each pushed by its own
// `fogrig lab push` process with its own rig id, all eight at the same time. Every rig's rows and
// chunks are then in the lab exactly once, byte for byte; the wall time is printed.
// FOGRIG_LONG=1: a 600 s run instead of 60 s.
#include <gtest/gtest.h>
#include <stdio.h>
#include <sys/wait.h>

#include <array>
#include <chrono>
#include <cstdlib>
#include <iostream>
#include <string>
#include <thread>
#include <vector>

#include "lab/pg.hpp"
#include "lab/testing/pg_server.hpp"
#include "lab/testing/rig_tables.hpp"
#include "storage/database.hpp"

namespace fogrig::lab::eight_rigs {
namespace {

struct Ran {
  int code = -1;
  std::string out;
};

Ran run_cli(const std::string& args) {
  Ran r;
  FILE* p = popen((std::string("'") + FOGRIG_CLI + "' " + args + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

TEST(LabEightRigs, EightPushesAtOnceLeaveEveryRigOnceByteForByte) {
  if (!lab_testing::postgres_bin_dir())
    GTEST_SKIP() << "no PostgreSQL binaries under /usr/lib/postgresql (scripts/install-deps installs them)";
  const bool long_mode = std::getenv("FOGRIG_LONG") != nullptr;
  lab_testing::PgServer server;
  storage::testing::TempDir tmp;
  const auto recorded = tmp.file("recorded.db");
  const auto demo = run_cli(std::string("demo --param duration_s=") + (long_mode ? "600" : "60") +
                            " --speed max --exit --quiet --port 0 --db '" + recorded + "'");
  ASSERT_EQ(demo.code, 0) << demo.out;
  constexpr int kRigs = 8;
  std::vector<std::string> dbs;
  {
    storage::Database src(recorded);
    for (int i = 0; i < kRigs; ++i) {
      dbs.push_back(tmp.file("rig" + std::to_string(i) + ".db"));
      src.exec("VACUUM INTO '" + dbs.back() + "'");
    }
  }
  std::vector<Ran> results(kRigs);
  std::vector<std::thread> pushes;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < kRigs; ++i)
    pushes.emplace_back([&, i] {
      results[i] = run_cli("lab push --json --db '" + dbs[i] + "' --postgres '" + server.url() +
                           "' --rig-id rig-" + std::to_string(i));
    });
  for (auto& t : pushes) t.join();
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::int64_t bytes = 0, chunks = 0;
  for (int i = 0; i < kRigs; ++i) {
    ASSERT_EQ(results[i].code, 0) << "rig-" << i << ": " << results[i].out;
    const auto j = nlohmann::json::parse(results[i].out);
    EXPECT_EQ(j.at("backlog_rows"), 0) << "rig-" << i;
    bytes += j.at("chunk_bytes_sent").get<std::int64_t>();
    chunks += j.at("tables").at("sample_chunks").at("written").get<std::int64_t>();
  }
  std::cout << "[ figures ] " << kRigs << " rigs pushed at once: " << chunks << " chunks, " << bytes / 1e6
            << " MB in " << wall_s << " s wall (" << bytes / 1e6 / wall_s << " MB/s together)\n";
  PgConnection pg(server.conninfo());
  for (int i = 0; i < kRigs; ++i) lab_test::expect_lab_equals_rig(pg, dbs[i], "rig-" + std::to_string(i));
  EXPECT_EQ(cell(pg.exec("SELECT count(DISTINCT rig_id) FROM runs", "rigs"), 0, 0), std::to_string(kRigs));
}

}  // namespace
}  // namespace fogrig::lab::eight_rigs
