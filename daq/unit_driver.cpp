#include "daq/unit_driver.hpp"

#include <numbers>

namespace fogrig::daq {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

FogFrame parse_space(const std::uint8_t* b) {
  return parse_fog_frame(std::span<const std::uint8_t, kFogFrameSize>(b, kFogFrameSize));
}
FogFrame parse_lv(const std::uint8_t* b) {
  return parse_lv_frame(std::span<const std::uint8_t, kLvFrameSize>(b, kLvFrameSize));
}
std::vector<std::uint8_t> encode_space(const FogFrame& f) {
  const auto b = encode_fog_frame(f);
  return {b.begin(), b.end()};
}
std::vector<std::uint8_t> encode_lv(const FogFrame& f) {
  const auto b = encode_lv_frame(f);
  return {b.begin(), b.end()};
}

ChannelInfo gyro(const char* name, const char* csv) {
  return {name, csv, ChannelKind::rate, kRateLsbDps, kRateLsbDps * kDegToRad};
}
ChannelInfo accel(const char* name, const char* csv) {
  return {name, csv, ChannelKind::acceleration, kAccelLsbMps2, kAccelLsbMps2};
}

std::vector<UnitDriver> make_table() {
  std::vector<UnitDriver> t;
  t.push_back({UnitType::space,
               "space",
               "space4",
               kFogSync,
               kFogFrameSize,
               200.0,
               {gyro("g1", "g1_dps"), gyro("g2", "g2_dps"), gyro("g3", "g3_dps"), gyro("g4", "g4_dps")},
               kFogGyros,
               &parse_space,
               &encode_space});
  t.push_back({UnitType::launch_vehicle,
               "launch-vehicle",
               "lv6",
               kLvSync,
               kLvFrameSize,
               800.0,
               {gyro("g1", "g1_dps"), gyro("g2", "g2_dps"), gyro("g3", "g3_dps"), accel("a1", "a1_mps2"),
                accel("a2", "a2_mps2"), accel("a3", "a3_mps2")},
               1,
               &parse_lv,
               &encode_lv});
  return t;
}

}  // namespace

const std::vector<UnitDriver>& unit_drivers() {
  static const std::vector<UnitDriver> table = make_table();
  return table;
}

const UnitDriver& unit_driver(UnitType type) { return unit_drivers().at(static_cast<std::size_t>(type)); }

std::optional<UnitType> unit_type_from_name(std::string_view name) {
  for (const auto& d : unit_drivers())
    if (name == d.name) return d.type;
  return std::nullopt;
}

const char* to_string(UnitType type) { return unit_driver(type).name; }

const UnitDriver* driver_for_sync(std::span<const std::uint8_t, 4> s) {
  for (const auto& d : unit_drivers())
    if (s[0] == d.sync[0] && s[1] == d.sync[1] && s[2] == d.sync[2] && s[3] == d.sync[3]) return &d;
  return nullptr;
}

std::string csv_header(UnitType type) {
  const UnitDriver& d = unit_driver(type);
  std::string h = "counter,time_us";
  for (const auto& c : d.channels) {
    h += ',';
    h += c.csv_name;
  }
  for (int t = 0; t < d.temps; ++t) h += ",t" + std::to_string(t + 1) + "_c";
  h += ",status";
  return h;
}

nlohmann::json stream_layout_json(UnitType type, double rate_hz) {
  const UnitDriver& d = unit_driver(type);
  nlohmann::json names = nlohmann::json::array(), lsb = nlohmann::json::array();
  for (const auto& c : d.channels) {
    names.push_back(c.name);
    lsb.push_back(c.lsb_si);
  }
  return {{"unit_type", d.storage_type},
          {"rate_hz", rate_hz > 0.0 ? rate_hz : d.rate_hz},
          {"rate_channels", d.channels.size()},
          {"temp_channels", d.temps},
          {"channel_names", names},
          {"channel_lsb", lsb},
          {"temp_lsb_c", kTempLsbC}};
}

}  // namespace fogrig::daq
