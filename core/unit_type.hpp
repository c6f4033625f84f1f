// The FOG unit types a rig may carry, and their names in the contracts. daq::UnitType is this
// type (daq/fog_frame.hpp); it lives in core so that storage, which does not link daq, can
// carry it too.
//
//   value           unit name          storage name
//   space           "space"            "space4"   (4 FOG, 200 Hz)
//   launch_vehicle  "launch-vehicle"   "lv6"      (3 FOG + 3 accelerometers, 800 Hz)
//
// The unit names are the sim config's imu.unit and the CLI's --unit; the storage names are the
// stored stream layouts', the units table's and the configs' "type". Both are contracts: the
// strings never change.
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

#include "core/enum_names.hpp"

namespace fogrig::core {

enum class UnitType : std::uint8_t { space = 0, launch_vehicle = 1 };

inline constexpr EnumName<UnitType> kUnitTypeNames[] = {{"space", UnitType::space},
                                                        {"launch-vehicle", UnitType::launch_vehicle}};
inline constexpr EnumName<UnitType> kUnitTypeStorageNames[] = {{"space4", UnitType::space},
                                                               {"lv6", UnitType::launch_vehicle}};

// "space4" | "lv6".
constexpr const char* storage_name(UnitType t) { return name_of(t, kUnitTypeStorageNames); }
// The type of a storage name, or nullopt.
constexpr std::optional<UnitType> unit_type_from_storage_name(std::string_view s) {
  return value_of(s, kUnitTypeStorageNames);
}

}  // namespace fogrig::core
