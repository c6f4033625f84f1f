// The push into a real, throwaway PostgreSQL cluster (lab/testing/pg_server.hpp): everything
// arrives byte for byte, once; a second push sends nothing; growth is sent as it happens; two
// rigs share one lab; a newer lab schema is refused; a server killed mid-push loses nothing.
#include "lab/push.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <memory>
#include <thread>

#include "lab/lab_schema.hpp"
#include "lab/pg.hpp"
#include "lab/testing/pg_server.hpp"
#include "lab/testing/rig_tables.hpp"

namespace fogrig::lab {
namespace {

using lab_test::RigBuilder;

class LabPush : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!lab_testing::postgres_bin_dir())
      GTEST_SKIP() << "no PostgreSQL binaries under /usr/lib/postgresql (scripts/install-deps installs them)";
    server = std::make_unique<lab_testing::PgServer>();
  }
  PushOptions rig(const std::string& id) {
    PushOptions o;
    o.rig_id = id;
    return o;
  }
  std::int64_t lab_count(const std::string& sql) {
    PgConnection pg(server->conninfo());
    return std::atoll(cell(pg.exec(sql, "count"), 0, 0).c_str());
  }
  std::unique_ptr<lab_testing::PgServer> server;
  storage::testing::TempDir tmp;
};

TEST_F(LabPush, EverythingArrivesByteForByteAndASecondPushSendsNothing) {
  const auto db = tmp.file("rig.db");
  {
    RigBuilder b(db);
    b.add_run(1234, false, 1);
    const auto r2 = b.add_run(700, false, 2);
    b.add_acceptance(r2);
  }
  {
    LabPusher p(db, server->conninfo(), rig("rig-a"));
    const auto s = p.push_all();
    EXPECT_EQ(s.tables.at("runs").written, 2);
    EXPECT_EQ(s.tables.at("acceptances").written, 1);
    EXPECT_EQ(s.tables.at("units").written, 2);
    EXPECT_GT(s.tables.at("sample_chunks").written, 10);
    EXPECT_GT(s.chunk_bytes_sent, 10'000);
    EXPECT_EQ(p.backlog().rows, 0);
  }
  PgConnection pg(server->conninfo());
  lab_test::expect_lab_equals_rig(pg, db, "rig-a");
  {
    LabPusher p(db, server->conninfo(), rig("rig-a"));
    const auto s = p.push_all();
    for (const auto& [name, c] : s.tables) {
      // The units seen last are re-sent (a unit seen again in the same millisecond is not missed).
      if (name != "units") {
        EXPECT_EQ(c.sent, 0) << name;
      }
      EXPECT_EQ(c.written, 0) << name;
    }
    EXPECT_LE(s.tables.at("units").sent, 2);
    EXPECT_EQ(s.chunk_bytes_sent, 0);
  }
  lab_test::expect_lab_equals_rig(pg, db, "rig-a");
  EXPECT_EQ(lab_schema_version(pg), kLabSchemaVersion);
  // The chunks' bytea columns are stored EXTERNAL (no second compression) in their partition.
  const auto st = pg.exec(
      "SELECT a.attname, a.attstorage FROM pg_attribute a JOIN pg_class c ON c.oid = a.attrelid "
      "WHERE c.relname LIKE 'sample_chunks_%' AND a.attname IN ('data', 'summary') ORDER BY 1",
      "storage");
  ASSERT_EQ(rows(st), 2);
  EXPECT_EQ(cell(st, 0, 1), "e");
  EXPECT_EQ(cell(st, 1, 1), "e");
  EXPECT_EQ(lab_count("SELECT count(*) FROM ONLY sample_chunks"), 0);  // all rows in partitions
}

TEST_F(LabPush, ARunInProgressIsSentAsItGrowsAndAgainWhenItEnds) {
  const auto db = tmp.file("rig.db");
  std::int64_t run = 0;
  {
    RigBuilder b(db);
    b.add_run(300, false, 1);
    run = b.add_run(333, true, 3);  // running: its last chunk is partial
  }
  PgConnection pg(server->conninfo());
  {
    LabPusher p(db, server->conninfo(), rig("rig-a"));
    p.push_all();
  }
  lab_test::expect_lab_equals_rig(pg, db, "rig-a");
  // The run grows: more samples (the partial chunk fills, new ones follow), events, the segment
  // ends, a result, it completes; then a new run, a new unit and an acceptance.
  {
    storage::RunStore rs(db);
    {
      storage::SampleWriter w(db);
      storage::StreamLayout lv;
      lv.unit_type = "lv6";
      lv.rate_channels = 6;
      lv.channel_names = {"gx", "gy", "gz", "ax", "ay", "az"};
      w.open_stream(run, 0, storage::StreamLayout{});
      storage::testing::RealisticStream s(9);
      for (int i = 0; i < 500; ++i) {
        auto x = s.next();
        x.index = 333 + i;
        w.push(run, 0, x);
      }
      w.flush();
    }
    rs.add_event(run, "warning", "daq", "late frame");
    rs.add_event(run, "info", "engine", "run completed");
    const auto segs = rs.segments(run);
    rs.end_segment(segs.at(0).id, 832);
    rs.put_result(run, "allan", 1, {{"arw_deg_rth", 0.006}});
    rs.set_progress(run, {{"fraction", 1.0}});
    rs.set_status(run, storage::RunStatus::completed);
  }
  std::int64_t run3 = 0;
  {
    RigBuilder b(db);
    run3 = b.add_run(250, false, 4);
    b.add_acceptance(run3);
    b.units.upsert_unit(storage::make_unit_record("SN-NEW", "PN-1", "space4"));
  }
  {
    LabPusher p(db, server->conninfo(), rig("rig-a"));
    const auto s = p.push_all();
    EXPECT_EQ(s.tables.at("runs").written, 2);  // the grown run and the new one
    EXPECT_EQ(s.tables.at("events").written, 2 + 2);
    EXPECT_EQ(s.tables.at("results").written, 2);
    EXPECT_EQ(s.tables.at("acceptances").written, 1);
    EXPECT_EQ(s.tables.at("units").written, 2);     // SN-<run3> and SN-NEW
    EXPECT_EQ(s.tables.at("segments").written, 2);  // the ended one and the new run's
  }
  lab_test::expect_lab_equals_rig(pg, db, "rig-a");
  {
    LabPusher p(db, server->conninfo(), rig("rig-a"));
    const auto s = p.push_all();
    for (const auto& [name, c] : s.tables) EXPECT_EQ(c.written, 0) << name;
    EXPECT_EQ(s.tables.at("runs").sent, 0);  // every run is final: nothing is re-sent
  }
}

// Two rigs pushing at once into a new lab: both migrate it (one waits for the other's
// advisory lock), both need the same month's chunk partition; each arrives whole.
TEST_F(LabPush, TwoRigsPushingAtOnceIntoANewLab) {
  const auto a = tmp.file("a.db"), b = tmp.file("b.db");
  {
    RigBuilder ra(a);
    ra.add_run(3000, false, 1);
    RigBuilder rb(b);
    rb.add_run(3000, false, 2);
  }
  std::string err_a, err_b;
  const auto push = [&](const std::string& path, const std::string& id, std::string& err) {
    try {
      PushOptions o = rig(id);
      o.max_chunk_bytes = 8192;
      LabPusher(path, server->conninfo(), o).push_all();
    } catch (const std::exception& e) {
      err = e.what();
    }
  };
  std::thread ta(push, a, "rig-a", std::ref(err_a)), tb(push, b, "rig-b", std::ref(err_b));
  ta.join();
  tb.join();
  EXPECT_EQ(err_a, "");
  EXPECT_EQ(err_b, "");
  PgConnection pg(server->conninfo());
  lab_test::expect_lab_equals_rig(pg, a, "rig-a");
  lab_test::expect_lab_equals_rig(pg, b, "rig-b");
  EXPECT_EQ(lab_count("SELECT count(*) FROM lab_schema_version"), kLabSchemaVersion);
}

// A crash after the lab's commit and before the position is written (docs/lab.md, step 7):
// the next push sends the batch again, the lab writes nothing and holds every row once.
TEST_F(LabPush, APositionLostAfterTheLabsCommitResendsAndTheLabAbsorbsIt) {
  const auto db = tmp.file("rig.db");
  {
    RigBuilder b(db);
    b.add_acceptance(b.add_run(900, false, 1));
    b.add_run(300, true, 2);  // one still running
  }
  {
    LabPusher p(db, server->conninfo(), rig("rig-a"));
    p.push_all();
  }
  {
    storage::Database d(db);
    d.exec("DELETE FROM lab_uploads");  // as if the position's transaction never committed
  }
  LabPusher p(db, server->conninfo(), rig("rig-a"));
  const auto s = p.push_all();
  EXPECT_EQ(s.tables.at("runs").sent, 2);
  EXPECT_GT(s.tables.at("sample_chunks").sent, 0);
  for (const auto& [name, c] : s.tables) EXPECT_EQ(c.written, 0) << name;
  PgConnection pg(server->conninfo());
  lab_test::expect_lab_equals_rig(pg, db, "rig-a");
}

TEST_F(LabPush, TwoRigsShareOneLab) {
  const auto a = tmp.file("a.db"), b = tmp.file("b.db");
  {
    RigBuilder ra(a);
    ra.add_run(400, false, 1);
    RigBuilder rb(b);
    rb.add_run(500, false, 2);
    rb.add_run(200, false, 3);
  }
  LabPusher(a, server->conninfo(), rig("rig-a")).push_all();
  LabPusher(b, server->conninfo(), rig("rig-b")).push_all();
  PgConnection pg(server->conninfo());
  lab_test::expect_lab_equals_rig(pg, a, "rig-a");
  lab_test::expect_lab_equals_rig(pg, b, "rig-b");
  EXPECT_EQ(lab_count("SELECT count(*) FROM runs"), 3);
  EXPECT_EQ(lab_count("SELECT count(DISTINCT rig_id) FROM sample_chunks"), 2);
}

TEST_F(LabPush, ANewerLabSchemaIsRefusedAndNothingMoves) {
  const auto db = tmp.file("rig.db");
  {
    RigBuilder b(db);
    b.add_run(200, false, 1);
  }
  {
    PgConnection pg(server->conninfo());
    migrate_lab(pg);
    pg.exec("INSERT INTO lab_schema_version(version) VALUES (99)", "newer");
  }
  try {
    LabPusher p(db, server->conninfo(), rig("rig-a"));
    FAIL() << "a lab store of schema 99 was accepted";
  } catch (const LabError& e) {
    EXPECT_EQ(e.kind(), LabErrorKind::schema);
    EXPECT_NE(std::string(e.what()).find("99"), std::string::npos) << e.what();
  }
  storage::Database d(db);
  EXPECT_EQ(d.query_int("SELECT count(*) FROM lab_uploads"), 0);
  EXPECT_EQ(lab_count("SELECT count(*) FROM runs"), 0);
}

TEST_F(LabPush, ABadAddressFailsAsAConnectionError) {
  const auto db = tmp.file("rig.db");
  {
    RigBuilder b(db);
    b.add_run(200, false, 1);
  }
  try {
    LabPusher p(db, "host=" + tmp.file("nowhere") + " user=postgres connect_timeout=2", rig("rig-a"));
    FAIL() << "connected to nothing";
  } catch (const LabError& e) {
    EXPECT_EQ(e.kind(), LabErrorKind::connection);
    EXPECT_NE(std::string(e.what()).find("cannot connect"), std::string::npos) << e.what();
  }
  EXPECT_THROW(LabPusher(db, server->conninfo(), rig("bad id!")), std::invalid_argument);
}

TEST_F(LabPush, AServerKilledMidPushLosesNothingAndDuplicatesNothing) {
  const auto db = tmp.file("rig.db");
  {
    RigBuilder b(db);
    for (int i = 0; i < 4; ++i) b.add_run(20'000, false, static_cast<std::uint64_t>(i + 1));
  }
  PushOptions o = rig("rig-a");
  o.max_chunk_bytes = 4096;  // many small batches, so the kill lands inside one
  std::atomic<bool> failed{false};
  std::string error;
  int batches = 0;
  std::thread pusher([&] {
    try {
      LabPusher p(db, server->conninfo(), o);
      for (;;) {
        const auto s = p.push_batch();
        ++batches;
        if (!s.more) break;
      }
    } catch (const LabError& e) {
      error = e.what();
      failed = e.kind() == LabErrorKind::connection;
    }
  });
  // Kill once some chunks have arrived (the tables may not exist yet: that read fails).
  const auto chunks_in_lab = [&] {
    try {
      return lab_count("SELECT count(*) FROM sample_chunks");
    } catch (const LabError&) {
      return std::int64_t{0};
    }
  };
  for (int i = 0; i < 4000 && chunks_in_lab() == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  server->kill_immediately();
  pusher.join();
  ASSERT_TRUE(failed) << "the push did not fail with a connection error (it ran " << batches
                      << " batches): " << error;
  server->start();
  {
    storage::Database d(db);
    EXPECT_LT(lab_count("SELECT count(*) FROM sample_chunks"),
              d.query_int("SELECT count(*) FROM sample_chunks"))
        << "the kill came after the push had sent everything";
  }
  {
    LabPusher p(db, server->conninfo(), rig("rig-a"));
    p.push_all();
    EXPECT_EQ(p.backlog().rows, 0);
  }
  PgConnection pg(server->conninfo());
  lab_test::expect_lab_equals_rig(pg, db, "rig-a");
}

}  // namespace
}  // namespace fogrig::lab
