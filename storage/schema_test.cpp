#include "storage/schema.hpp"

#include <gtest/gtest.h>

#include "storage/database.hpp"
#include "storage/run_store.hpp"
#include "storage/testing/support.hpp"

namespace fogrig::storage {
namespace {

bool has_table(Database& db, const std::string& name) {
  auto st = db.prepare("SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = ?");
  st.bind(1, name);
  st.step();
  return st.column_int64(0) == 1;
}

TEST(Database, OpensInWalWithForeignKeys) {
  testing::TempDir dir;
  Database db(dir.file("a.db"));
  EXPECT_EQ(db.query_text("PRAGMA journal_mode"), "wal");
  EXPECT_EQ(db.query_int("PRAGMA foreign_keys"), 1);
  EXPECT_EQ(db.query_int("PRAGMA synchronous"), 1);  // NORMAL
  EXPECT_EQ(db.query_int("PRAGMA busy_timeout"), 5000);
}

TEST(Database, ErrorsNameTheOperationAndSqliteMessage) {
  testing::TempDir dir;
  Database db(dir.file("a.db"));
  try {
    db.exec("SELEC 1");
    FAIL() << "no throw";
  } catch (const StorageError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("exec"), std::string::npos) << what;
    EXPECT_NE(what.find("SELEC 1"), std::string::npos) << what;
    EXPECT_NE(what.find("syntax error"), std::string::npos) << what;
  }
  DatabaseOptions no_create;
  no_create.create = false;
  EXPECT_THROW(Database(dir.file("missing.db"), no_create), StorageError);
}

TEST(Database, TransactionRollsBackUnlessCommitted) {
  testing::TempDir dir;
  Database db(dir.file("a.db"));
  db.exec("CREATE TABLE t(x INTEGER)");
  {
    Transaction tx(db);
    db.exec("INSERT INTO t VALUES (1)");
  }
  EXPECT_EQ(db.query_int("SELECT count(*) FROM t"), 0);
  {
    Transaction tx(db);
    db.prepare("INSERT INTO t VALUES (?)").bind(1, 7).run();
    tx.commit();
  }
  EXPECT_EQ(db.query_int("SELECT x FROM t"), 7);
}

TEST(Schema, FreshDatabaseGetsCurrentVersion) {
  testing::TempDir dir;
  Database db(dir.file("a.db"));
  EXPECT_EQ(schema_version(db), 0);
  migrate(db);
  EXPECT_EQ(schema_version(db), kSchemaVersion);
  for (const char* t :
       {"schema_version", "runs", "segments", "events", "results", "streams", "sample_chunks", "units",
        "run_units", "acceptances", "lab_uploads", "tokens", "audit", "certificates"}) {
    EXPECT_TRUE(has_table(db, t)) << t;
  }
  migrate(db);  // idempotent
  EXPECT_EQ(db.query_int("SELECT count(*) FROM schema_version"), kSchemaVersion);
}

TEST(Schema, VersionOneDatabaseMigratesKeepingItsRuns) {
  testing::TempDir dir;
  const auto path = dir.file("v1.db");
  {
    Database db(path);
    migrate(db, 1);
    ASSERT_EQ(schema_version(db), 1);
    EXPECT_FALSE(has_table(db, "sample_chunks"));
    db.exec(
        "INSERT INTO runs(procedure, status, created_at) VALUES ('bias-static', 'completed', "
        "'2026-01-01T00:00:00.000Z')");
    db.exec(
        "INSERT INTO results(run_id, pipeline, version, result, created_at) VALUES (1, 'bias', 1, '{}', "
        "'2026-01-01T00:00:00.000Z')");
  }
  RunStore store(path);  // migrates 1 -> current on open
  // A result stored before results had a stream is stream 0's.
  const auto old_results = store.results(1);
  ASSERT_EQ(old_results.size(), 1u);
  EXPECT_EQ(old_results[0].stream, 0);
  EXPECT_EQ(store.results(1, 0).size(), 1u);
  const auto run = store.get_run(1);
  ASSERT_TRUE(run);
  EXPECT_EQ(run->procedure, "bias-static");
  EXPECT_EQ(run->status, RunStatus::completed);
  Database db(path);
  EXPECT_EQ(schema_version(db), kSchemaVersion);
  EXPECT_TRUE(has_table(db, "streams"));
  EXPECT_TRUE(has_table(db, "sample_chunks"));
  // The new tables work with the old rows.
  db.exec("INSERT INTO streams(run_id, stream, layout) VALUES (1, 0, '{}')");
  EXPECT_THROW(db.exec("INSERT INTO streams(run_id, stream, layout) VALUES (99, 0, '{}')"), StorageError);
}

TEST(Schema, NewerDatabaseIsRefused) {
  testing::TempDir dir;
  const auto path = dir.file("new.db");
  {
    Database db(path);
    migrate(db);
    db.exec("INSERT INTO schema_version(version, applied_at) VALUES (99, 'x')");
  }
  try {
    RunStore store(path);
    FAIL() << "no throw";
  } catch (const StorageError& e) {
    EXPECT_NE(std::string(e.what()).find("99"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace fogrig::storage
