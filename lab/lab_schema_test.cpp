// The lab schema's migrations on a real throwaway PostgreSQL: a store left at version 2 (as the
// previous build made it) is migrated in place to the current version with every row kept, and the
// reads that had no index of their own (the acceptance list across rigs, a part's serials) use the
// indexes version 3 added.
#include "lab/lab_schema.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>

#include "lab/pg.hpp"
#include "lab/reader.hpp"
#include "lab/testing/pg_server.hpp"

namespace fogrig::lab {
namespace {

class LabSchema : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!lab_testing::postgres_bin_dir())
      GTEST_SKIP() << "no PostgreSQL binaries under /usr/lib/postgresql (scripts/install-deps installs them)";
    server = std::make_unique<lab_testing::PgServer>();
  }
  std::unique_ptr<lab_testing::PgServer> server;
};

// Every table's rows, as one digest and a count (the order of the rows' text: independent of
// their physical order).
std::string table_digest(PgConnection& pg, const std::string& table) {
  const auto r = pg.exec(fmt::format("SELECT count(*), md5(coalesce(string_agg(t::text, '|' ORDER BY "
                                     "t::text COLLATE \"C\"), '')) FROM {} t",
                                     table),
                         "digest of " + table);
  return cell(r, 0, 0) + " " + cell(r, 0, 1);
}

// The rows of a v2 store: 3 rigs × 200 runs, each with 4 units (2 parts) and an acceptance whose
// created_at repeats across rigs (the order then falls to rig and id).
void fill_v2(PgConnection& pg) {
  pg.exec(R"sql(
INSERT INTO runs SELECT 'rig-' || r, i, 'noise', '{}', 'null', 'null', 'null', 'completed',
  to_char(timestamp '2026-12-01' + i * interval '1 minute', 'YYYY-MM-DD"T"HH24:MI:SS.MS"Z"'), '', '', '', '', '{}'
  FROM generate_series(1, 3) r, generate_series(1, 200) i;
INSERT INTO rigs SELECT 'rig-' || r, now() FROM generate_series(1, 3) r;
INSERT INTO units SELECT 'rig-' || r, 'SN-' || r || '-' || i || '-' || u, 'PN-' || (u % 2), 'space4', 'A', '1.0',
  '2026-12-01T00:00:00.000Z', '2026-12-01T00:00:00.000Z'
  FROM generate_series(1, 3) r, generate_series(1, 200) i, generate_series(1, 4) u;
INSERT INTO acceptances SELECT 'rig-' || r, i,
  to_char(timestamp '2026-12-01' + (i / 2) * interval '1 minute', 'YYYY-MM-DD"T"HH24:MI:SS.MS"Z"'),
  'SN-' || r || '-' || i || '-1', 'spec', '1', 'sha', '{}', 'simple', CASE WHEN i % 7 = 0 THEN 'fail' ELSE 'pass' END,
  '[' || i || ']', '{}', 'op'
  FROM generate_series(1, 3) r, generate_series(1, 200) i;
)sql",
          "filling a v2 store");
}

TEST_F(LabSchema, AVersion2StoreIsMigratedInPlaceKeepingEveryRow) {
  PgConnection pg(server->conninfo());
  migrate_lab_to(pg, 2);
  ASSERT_EQ(lab_schema_version(pg), 2);
  fill_v2(pg);
  const auto has_index = [&](const char* name) {
    return cell(pg.exec_params("SELECT to_regclass($1) IS NOT NULL", {name}, "index"), 0, 0) == "t";
  };
  EXPECT_FALSE(has_index("acceptances_by_created_rig"));
  EXPECT_FALSE(has_index("units_by_part"));
  const char* tables[] = {"lab_info", "rigs", "runs", "units", "acceptances", "run_units", "segments"};
  std::vector<std::string> before;
  for (const char* t : tables) before.push_back(table_digest(pg, t));
  EXPECT_EQ(before[2].substr(0, 4), "600 ");

  migrate_lab(pg);
  EXPECT_EQ(lab_schema_version(pg), kLabSchemaVersion);
  EXPECT_EQ(
      cell(pg.exec("SELECT string_agg(version::text, ',' ORDER BY version) FROM lab_schema_version", "v"), 0,
           0),
      "1,2,3,4,5");
  EXPECT_EQ(cell(pg.exec("SELECT count(*) FROM pg_trigger WHERE tgname = 'runs_changed'", "trigger"), 0, 0),
            "1");
  EXPECT_TRUE(has_index("acceptances_by_created_rig"));
  EXPECT_TRUE(has_index("certificates_by_cid"));
  EXPECT_TRUE(has_index("units_by_part"));
  for (std::size_t i = 0; i < std::size(tables); ++i)
    EXPECT_EQ(table_digest(pg, tables[i]), before[i]) << tables[i];
  migrate_lab(pg);  // current: nothing to do
  EXPECT_EQ(cell(pg.exec("SELECT count(*) FROM lab_schema_version", "v"), 0, 0), "5");
  EXPECT_THROW(migrate_lab_to(pg, kLabSchemaVersion + 1), std::invalid_argument);
}

TEST_F(LabSchema, TheAcceptanceListAcrossRigsAndAPartsSerialsReadTheirIndexes) {
  {
    PgConnection pg(server->conninfo());
    migrate_lab_to(pg, 2);
    fill_v2(pg);
  }
  // The reader migrates the v2 store on opening it (as a push would). Sequential scans off, so
  // the planner takes an index whenever one can serve the read; the counts of index scans below
  // say which.
  std::vector<LabAcceptanceRecord> list;
  std::vector<std::string> serials, serials_b;
  {
    LabReader reader(server->conninfo() + " options='-c enable_seqscan=off'");
    LabAcceptanceFilter f;
    f.limit = 50;
    list = reader.acceptances(f);
    serials = reader.serials_of_part("PN-1", std::nullopt);
    serials_b = reader.serials_of_part("PN-0", std::string("rig-2"));
  }
  ASSERT_EQ(list.size(), 50u);
  // Newest created_at first, then rig ("C" order), then id descending: id 200 is alone in the
  // last minute (on each rig), then 199 and 198 share one.
  EXPECT_EQ(list[0].rig_id, "rig-1");
  EXPECT_EQ(list[0].acceptance.id, 200);
  EXPECT_EQ(list[1].rig_id, "rig-2");
  EXPECT_EQ(list[3].rig_id, "rig-1");
  EXPECT_EQ(list[3].acceptance.id, 199);
  EXPECT_EQ(list[4].acceptance.id, 198);
  EXPECT_EQ(serials.size(), 3u * 200u * 2u);
  EXPECT_TRUE(std::is_sorted(serials.begin(), serials.end()));
  EXPECT_EQ(serials_b.size(), 200u * 2u);

  PgConnection pg(server->conninfo());
  // The reader's session has ended: its statistics reach the shared counters at its exit.
  std::string counts;
  for (int i = 0; i < 50; ++i) {
    counts =
        cell(pg.exec("SELECT string_agg(indexrelname || '=' || idx_scan, ',' ORDER BY indexrelname) FROM "
                     "pg_stat_user_indexes WHERE indexrelname IN ('acceptances_by_created_rig', "
                     "'units_by_part') AND idx_scan > 0",
                     "index scans"),
             0, 0);
    if (counts.find("acceptances_by_created_rig=") != std::string::npos &&
        counts.find("units_by_part=2") != std::string::npos)
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_NE(counts.find("acceptances_by_created_rig=1"), std::string::npos) << counts;
  EXPECT_NE(counts.find("units_by_part=2"), std::string::npos) << counts;
}

}  // namespace
}  // namespace fogrig::lab
