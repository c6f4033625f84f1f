#include "storage/acceptance_store.hpp"

#include <gtest/gtest.h>

#include "storage/database.hpp"
#include "storage/run_store.hpp"
#include "storage/testing/support.hpp"

namespace fogrig::storage {
namespace {

using nlohmann::json;

NewAcceptance sample(const std::string& serial, const std::string& outcome) {
  NewAcceptance a;
  a.unit_serial = serial;
  a.spec_name = "space-4fog-ieee952";
  a.spec_version = "1.0";
  a.spec_sha256 = std::string(64, 'a');
  a.spec_text = R"({"name": "space-4fog-ieee952"})";
  a.decision_rule = "ilac-g8";
  a.outcome = outcome;
  a.runs = {3, 4};
  a.record = {
      {"id", nullptr}, {"created_at", nullptr}, {"outcome", outcome}, {"measurements", json::array()}};
  a.authorised_by = "alice";
  return a;
}

TEST(AcceptanceStore, AddGetListOnARealFile) {
  testing::TempDir dir;
  const std::string path = dir.file("a.db");
  std::int64_t first = 0;
  {
    AcceptanceStore store(path);
    const AcceptanceRecord r = store.add(sample("SN-1", "pass"));
    first = r.id;
    EXPECT_GT(r.id, 0);
    EXPECT_EQ(r.record["id"], r.id);
    EXPECT_EQ(r.record["created_at"], r.created_at);
    store.add(sample("SN-2", "fail"));
    store.add(sample("SN-1", "error"));
  }
  AcceptanceStore store(path);  // reopened: what was written is there
  const auto got = store.get(first);
  ASSERT_TRUE(got);
  EXPECT_EQ(got->unit_serial, "SN-1");
  EXPECT_EQ(got->spec_text, R"({"name": "space-4fog-ieee952"})");
  EXPECT_EQ(got->runs, (std::vector<std::int64_t>{3, 4}));
  EXPECT_EQ(got->record["outcome"], "pass");
  EXPECT_EQ(got->record["id"], first);
  EXPECT_EQ(got->authorised_by, "alice");
  EXPECT_FALSE(store.get(first + 100));
  EXPECT_EQ(store.count(), 3);
  AcceptanceFilter f;
  f.unit_serial = "SN-1";
  const auto sn1 = store.list(f);
  ASSERT_EQ(sn1.size(), 2u);
  EXPECT_GT(sn1[0].id, sn1[1].id);  // newest first
  f.outcome = "error";
  EXPECT_EQ(store.list(f).size(), 1u);
  f = {};
  f.outcome = "fail";
  EXPECT_EQ(store.list(f).at(0).unit_serial, "SN-2");
  f.limit = 0;
  EXPECT_THROW(store.list(f), std::invalid_argument);
  RunStore runs(path);  // the same file serves runs too
  EXPECT_TRUE(runs.integrity_ok());
}

TEST(AcceptanceStore, RefusesBadInputAndStoresNothing) {
  testing::TempDir dir;
  AcceptanceStore store(dir.file("a.db"));
  EXPECT_THROW(store.add(sample("SN-1", "maybe")), std::invalid_argument);
  EXPECT_THROW(store.add(sample("", "pass")), std::invalid_argument);
  NewAcceptance a = sample("SN-1", "pass");
  a.record = json::array();
  EXPECT_THROW(store.add(a), std::invalid_argument);
  EXPECT_EQ(store.count(), 0);
  // The table's own check holds for a writer that bypasses the store.
  Database db(dir.file("a.db"));
  EXPECT_THROW(
      db.exec(
          "INSERT INTO acceptances(created_at, unit_serial, spec_name, spec_version, spec_sha256, spec, "
          "decision_rule, outcome, record) VALUES ('t', 's', 'n', 'v', 'h', '{}', 'simple', 'maybe', '{}')"),
      StorageError);
}

}  // namespace
}  // namespace fogrig::storage
