#include "core/unit_type.hpp"

#include <gtest/gtest.h>

#include <string>

namespace fogrig::core {
namespace {

TEST(UnitType, TheContractNamesMapBothWays) {
  EXPECT_EQ(std::string(storage_name(UnitType::space)), "space4");
  EXPECT_EQ(std::string(storage_name(UnitType::launch_vehicle)), "lv6");
  EXPECT_EQ(unit_type_from_storage_name("lv6"), UnitType::launch_vehicle);
  EXPECT_EQ(unit_type_from_storage_name("space4"), UnitType::space);
  EXPECT_EQ(unit_type_from_storage_name("space"), std::nullopt) << "a unit name is not a storage name";
  EXPECT_EQ(unit_type_from_storage_name("auto"), std::nullopt);
  EXPECT_EQ(std::string(name_of(UnitType::launch_vehicle, kUnitTypeNames)), "launch-vehicle");
  EXPECT_EQ(value_of("space", kUnitTypeNames), UnitType::space);
  static_assert(storage_name(UnitType::space)[0] == 's');
}

}  // namespace
}  // namespace fogrig::core
