#include "certificate/equipment.hpp"

#include <gtest/gtest.h>

namespace fogrig::certificate {
namespace {

using nlohmann::json;

std::string error_of(const json& j) {
  try {
    equipment_from_json(j);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "no error";
}

TEST(Equipment, ParsesTheConfigArray) {
  const auto items = equipment_from_json(json::parse(R"([
    {"kind": "turntable", "model": "Acutrol ACT2000", "serial": "T-1001", "calibration_due": "2027-03-31", "name": "table A"},
    {"kind": "reference", "model": "FOG-R", "serial": "R-9", "calibration_due": "2028-02-29"}])"));
  ASSERT_EQ(items.size(), 2u);
  EXPECT_EQ(items[0].name, "table A");
  EXPECT_EQ(items[1].calibration_due, "2028-02-29");
  EXPECT_EQ(items[1].to_json().dump(),
            R"({"calibration_due":"2028-02-29","kind":"reference","model":"FOG-R","serial":"R-9"})");
}

TEST(Equipment, ErrorsNameTheField) {
  EXPECT_EQ(error_of(json::object()).rfind("equipment: must be an array", 0), 0u);
  EXPECT_EQ(error_of(json::parse(R"([{"kind": "chamber", "serial": "C1", "calibration_due": "2027-1-5"}])")),
            "equipment[0].calibration_due: must be a date YYYY-MM-DD (got '2027-1-5')");
  EXPECT_EQ(
      error_of(json::parse(R"([{"kind": "chamber", "serial": "C1", "calibration_due": "2027-02-29"}])")),
      "equipment[0].calibration_due: must be a date YYYY-MM-DD (got '2027-02-29')");
  EXPECT_EQ(error_of(json::parse(R"([{"kind": "chamber", "calibration_due": "2027-01-05"}])")),
            "equipment[0].serial: is required");
  EXPECT_EQ(error_of(json::parse(R"([{"kind": "chamber", "serial": "C1"}])")),
            "equipment[0].calibration_due: is required (YYYY-MM-DD)");
  EXPECT_EQ(error_of(json::parse(R"([{"kind": "chamber", "serial": 5, "calibration_due": "2027-01-05"}])")),
            "equipment[0].serial: must be a string");
  EXPECT_EQ(error_of(json::parse(
                R"([{"kind": "chamber", "serial": "C1", "calibration_due": "2027-01-05", "due": 1}])")),
            "equipment[0].due: unknown key");
  EXPECT_EQ(error_of(json::parse(R"([{"kind": "chamber", "serial": "C1", "calibration_due": "2027-01-05"},
                                    {"kind": "chamber", "serial": "C1", "calibration_due": "2028-01-05"}])")),
            "equipment[1].serial: duplicate chamber serial 'C1' (also equipment[0])");
}

TEST(Equipment, OverdueIsAfterTheDueDay) {
  const std::vector<Equipment> items = {{"turntable", "ACT2000", "T-1", "2026-12-19", ""},
                                        {"chamber", "F4T", "C-1", "2026-12-20", ""},
                                        {"reference", "FOG-R", "R-1", "2027-01-01", ""}};
  EXPECT_TRUE(overdue_equipment(items, "2026-12-19").empty());
  const auto today = overdue_equipment(items, "2026-12-20");  // the chamber's last valid day
  ASSERT_EQ(today.size(), 1u);
  EXPECT_EQ(today[0].serial, "T-1");
  EXPECT_EQ(describe_equipment(today), "turntable ACT2000 s/n T-1 (calibration due 2026-12-19)");
  EXPECT_EQ(overdue_equipment(items, "2027-01-02").size(), 3u);
  EXPECT_THROW(overdue_equipment(items, "20261220"), std::invalid_argument);
}

TEST(Equipment, IsoDates) {
  EXPECT_TRUE(is_iso_date("2024-02-29"));
  EXPECT_TRUE(is_iso_date("2000-02-29"));
  EXPECT_FALSE(is_iso_date("1900-02-29"));
  EXPECT_FALSE(is_iso_date("2026-13-01"));
  EXPECT_FALSE(is_iso_date("2026-04-31"));
  EXPECT_FALSE(is_iso_date("2026-04-3x"));
  EXPECT_FALSE(is_iso_date("2026-04-01T00:00:00Z"));
}

}  // namespace
}  // namespace fogrig::certificate
