#include "storage/unit_store.hpp"

#include <gtest/gtest.h>

#include <thread>

#include "storage/testing/support.hpp"

namespace fogrig::storage {
namespace {

UnitRecord reported(const std::string& serial, const std::string& firmware = "1.2.3") {
  return make_unit_record(serial, "FOG-S4-200", "space4", "A", firmware);
}

TEST(UnitStore, UpsertKeepsFirstSeenMovesLastSeenAndKeepsKnownFields) {
  testing::TempDir dir;
  UnitStore units(dir.file("u.db"));
  EXPECT_FALSE(units.get_unit("SIM-0001"));
  const UnitRecord first = units.upsert_unit(reported("SIM-0001"));
  EXPECT_EQ(first.serial, "SIM-0001");
  EXPECT_EQ(first.part_number, "FOG-S4-200");
  EXPECT_EQ(first.firmware, "1.2.3");
  EXPECT_EQ(first.first_seen, first.last_seen);
  EXPECT_EQ(first.runs, 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  // A newer firmware is recorded; an update with only the serial erases nothing.
  units.upsert_unit(reported("SIM-0001", "1.3.0"));
  const UnitRecord again = units.upsert_unit(make_unit_record("SIM-0001"));
  EXPECT_EQ(again.first_seen, first.first_seen);
  EXPECT_GT(again.last_seen, first.last_seen);
  EXPECT_EQ(again.part_number, "FOG-S4-200");
  EXPECT_EQ(again.hardware_revision, "A");
  EXPECT_EQ(again.unit_type, "space4");
  EXPECT_EQ(again.firmware, "1.3.0");
  EXPECT_THROW(units.upsert_unit(UnitRecord{}), std::invalid_argument);
}

TEST(UnitStore, RunStreamsLinkToUnitsBothWays) {
  testing::TempDir dir;
  const auto path = dir.file("u.db");
  RunStore runs(path);
  UnitStore units(path);
  const auto r1 = runs.create_run("noise", {}, {}, {}, nullptr, "alice");
  const auto r2 = runs.create_run("static-bias", {}, {}, {}, nullptr, "bob");
  units.upsert_unit(reported("A-1"));
  units.link_run_unit(r1, 0, "A-1", "imu", "reported");
  units.link_run_unit(r1, 1, "B-2", "lv", "request");  // unknown serial: upserted with only its serial
  units.link_run_unit(r2, 0, "A-1", "imu", "reported");

  const auto list = units.list_units();
  ASSERT_EQ(list.size(), 2u);
  EXPECT_EQ(list[0].serial, "A-1");
  EXPECT_EQ(list[0].runs, 2);
  EXPECT_EQ(list[1].serial, "B-2");
  EXPECT_EQ(list[1].part_number, "");
  EXPECT_EQ(list[1].runs, 1);

  const auto of_a = units.runs_of_unit("A-1");
  ASSERT_EQ(of_a.size(), 2u);
  EXPECT_EQ(of_a[0].run_id, r2);  // newest first
  EXPECT_EQ(of_a[0].procedure, "static-bias");
  EXPECT_EQ(of_a[0].status, "planned");
  EXPECT_EQ(of_a[1].run_id, r1);
  EXPECT_EQ(of_a[1].unit_name, "imu");
  EXPECT_EQ(of_a[1].source, "reported");

  const auto of_r1 = units.units_of_run(r1);
  ASSERT_EQ(of_r1.size(), 2u);
  EXPECT_EQ(of_r1[1].stream, 1);
  EXPECT_EQ(of_r1[1].serial, "B-2");
  EXPECT_EQ(of_r1[1].source, "request");

  // Relinking a run stream replaces its unit.
  units.link_run_unit(r1, 1, "A-1", "lv", "reported");
  EXPECT_EQ(units.units_of_run(r1)[1].serial, "A-1");
  EXPECT_EQ(units.get_unit("B-2")->runs, 0);

  EXPECT_THROW(units.link_run_unit(999, 0, "A-1", "imu", "reported"), StorageError);
  EXPECT_THROW(units.link_run_unit(r1, 0, "", "imu", "reported"), std::invalid_argument);
  EXPECT_TRUE(units.runs_of_unit("nobody").empty());
}

TEST(UnitStore, SurvivesReopeningAndRunStoreAndUnitStoreShareTheFile) {
  testing::TempDir dir;
  const auto path = dir.file("u.db");
  std::int64_t run = 0;
  {
    UnitStore units(path);  // migrates a fresh file itself
    RunStore runs(path);
    run = runs.create_run("noise", {}, {}, {}, nullptr, "");
    units.link_run_unit(run, 0, "X-9", "imu", "reported");
  }
  UnitStore units(path);
  ASSERT_TRUE(units.get_unit("X-9"));
  EXPECT_EQ(units.runs_of_unit("X-9").at(0).run_id, run);
}

}  // namespace
}  // namespace fogrig::storage
