// The driver table: one entry per FOG unit type (gpsd style). Each entry names the unit, its
// sync word, frame length, nominal rate, channel names and SI units, the LSB of each channel,
// and the functions that parse and encode its frame. The FrameDecoder finds the entry by the
// sync's last byte (all syncs share FE 81 FF); everything unit-specific goes through here.
//
//   type            name              sync         bytes  rate    channels
//   space           "space"           FE 81 FF 5A  44     200 Hz  g1..g4 (°/s), t1..t4 (°C)
//   launch_vehicle  "launch-vehicle"  FE 81 FF 5B  42     800 Hz  g1..g3 (°/s), a1..a3 (m/s²), t1 (°C)
#pragma once

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "daq/fog_frame.hpp"

namespace fogrig::daq {

enum class ChannelKind : std::uint8_t { rate, acceleration };

struct ChannelInfo {
  const char* name;      // "g1", "a1"
  const char* csv_name;  // "g1_dps", "a1_mps2"
  ChannelKind kind;
  double lsb;     // physical unit per count (°/s or m/s²)
  double lsb_si;  // SI unit per count (rad/s or m/s²)
};

struct UnitDriver {
  UnitType type;
  const char* name;          // "space", "launch-vehicle" (sim config imu.unit, CLI --unit)
  const char* storage_type;  // storage StreamLayout::unit_type: "space4", "lv6"
  std::array<std::uint8_t, 4> sync;
  std::size_t frame_size;
  double rate_hz;  // nominal output rate
  std::vector<ChannelInfo> channels;
  int temps;  // temperature channels (LSB kTempLsbC)
  // Parses frame_size bytes that start with the sync (the CRC is checked by the decoder).
  FogFrame (*parse)(const std::uint8_t* bytes);
  std::vector<std::uint8_t> (*encode)(const FogFrame& f);
};

// The table, indexed by UnitType.
const std::vector<UnitDriver>& unit_drivers();
const UnitDriver& unit_driver(UnitType type);
// By name ("space", "launch-vehicle"); nullopt when unknown.
std::optional<UnitType> unit_type_from_name(std::string_view name);
const char* to_string(UnitType type);
// The driver whose sync is s[0..3], or nullptr.
const UnitDriver* driver_for_sync(std::span<const std::uint8_t, 4> s);

// The CSV header of `fogrig acquire` / `fogrig replay` for a unit type.
std::string csv_header(UnitType type);

// The stored stream layout of a unit type, in the JSON that storage::StreamLayout::from_json
// reads: {"unit_type": "space4"|"lv6", "rate_hz", "rate_channels", "temp_channels",
// "channel_names": ["g1",…,"a3"], "channel_lsb": [SI per count: rad/s or m/s²], "temp_lsb_c"}.
// (daq does not depend on storage; the JSON is the contract between them.)
nlohmann::json stream_layout_json(UnitType type, double rate_hz = 0.0);

}  // namespace fogrig::daq
