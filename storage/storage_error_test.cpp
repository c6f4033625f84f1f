#include "storage/storage_error.hpp"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "storage/database.hpp"
#include "storage/database_lock.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_codec.hpp"
#include "storage/testing/support.hpp"

namespace fogrig::storage {
namespace {

// The kind of the StorageError `f` throws (fails the test when it throws none).
template <typename F>
StorageError error_of(F f) {
  try {
    f();
  } catch (const StorageError& e) {
    return e;
  }
  ADD_FAILURE() << "no StorageError";
  return StorageError("none");
}

TEST(StorageErrorKind, DiskFullFromSqliteFull) {
  testing::TempDir dir;
  Database db(dir.file("a.db"));
  db.exec("CREATE TABLE t(x BLOB)");
  // The page limit stands in for the disk: SQLite reports both as SQLITE_FULL.
  db.exec("PRAGMA max_page_count=" + std::to_string(db.query_int("PRAGMA page_count") + 2));
  const auto e = error_of([&] {
    for (int i = 0; i < 100; ++i) db.exec("INSERT INTO t VALUES (zeroblob(16384))");
  });
  EXPECT_EQ(e.kind(), StorageErrorKind::disk_full) << e.what();
  EXPECT_EQ(std::string(e.what()).rfind("disk full: ", 0), 0u) << e.what();  // the message as before
}

TEST(StorageErrorKind, BusyFromAnotherConnectionsLockAndAnotherProcesssHold) {
  testing::TempDir dir;
  const auto path = dir.file("a.db");
  DatabaseOptions no_wait;
  no_wait.busy_timeout_ms = 0;
  Database a(path), b(path, no_wait);
  a.exec("CREATE TABLE t(x)");
  a.exec("BEGIN IMMEDIATE");
  const auto e = error_of([&] { b.exec("BEGIN IMMEDIATE"); });
  EXPECT_EQ(e.kind(), StorageErrorKind::busy) << e.what();
  EXPECT_NE(std::string(e.what()).find("locked by another connection"), std::string::npos) << e.what();
  a.exec("ROLLBACK");

  DatabaseLock held(path, "fogrigd");
  EXPECT_EQ(error_of([&] { DatabaseLock again(path, "fogrig demo"); }).kind(), StorageErrorKind::busy);
}

TEST(StorageErrorKind, NotFoundConstraintCorruptIoAndOther) {
  testing::TempDir dir;
  RunStore store(dir.file("a.db"));
  const auto run = store.create_run("bias-static", nlohmann::json::object(), nlohmann::json::object(),
                                    nlohmann::json::object(), nullptr, "tester");
  EXPECT_EQ(error_of([&] { store.set_status(run + 1000, RunStatus::running); }).kind(),
            StorageErrorKind::not_found);
  EXPECT_EQ(error_of([&] { store.begin_segment(run + 10, 0, "x", "static", 0, {}); }).kind(),
            StorageErrorKind::constraint);
  const std::vector<std::uint8_t> bad{9, 0, 0, 0};
  EXPECT_EQ(error_of([&] { decode_chunk(bad); }).kind(), StorageErrorKind::corrupt);
  EXPECT_EQ(error_of([&] { Database db(dir.file("no/such/dir/a.db")); }).kind(), StorageErrorKind::io);
  Database db(dir.file("b.db"));
  EXPECT_EQ(error_of([&] { db.exec("SELEC 1"); }).kind(), StorageErrorKind::other);
}

TEST(StorageErrorKind, NamesItsKinds) {
  EXPECT_EQ(to_string(StorageErrorKind::disk_full), "disk_full");
  EXPECT_EQ(to_string(StorageErrorKind::busy), "busy");
  EXPECT_EQ(to_string(StorageErrorKind::not_found), "not_found");
}

}  // namespace
}  // namespace fogrig::storage
