#include <fmt/format.h>

#include <cmath>
#include <numbers>

#include "core/json_reader.hpp"
#include "storage/sample_store.hpp"

namespace fogrig::storage {

double default_rate_lsb_rads() { return std::ldexp(1.0, -21) * std::numbers::pi / 180.0; }

double StreamLayout::rate_lsb(int channel) const {
  const auto c = static_cast<std::size_t>(channel);
  return c < channel_lsb.size() ? channel_lsb[c] : default_rate_lsb_rads();
}

nlohmann::json StreamLayout::to_json() const {
  nlohmann::json j = {{"unit_type", unit_type},         {"rate_hz", rate_hz},
                      {"rate_channels", rate_channels}, {"temp_channels", temp_channels},
                      {"channel_names", channel_names}, {"channel_lsb", channel_lsb},
                      {"temp_lsb_c", temp_lsb_c}};
  if (!unit_name.empty()) j["unit_name"] = unit_name;
  return j;
}

StreamLayout StreamLayout::from_json(const nlohmann::json& j) {
  StreamLayout l;
  try {
    core::ObjectReader r(j, "");
    r.get("unit_type", l.unit_type, {"space4", "lv6"});
    r.get("rate_hz", l.rate_hz);
    r.get("rate_channels", l.rate_channels, core::IntRange{});
    r.get("temp_channels", l.temp_channels, core::IntRange{});
    r.get("channel_names", l.channel_names);
    r.get("channel_lsb", l.channel_lsb);
    r.get("temp_lsb_c", l.temp_lsb_c);
    r.get("unit_name", l.unit_name);
    r.finish();
  } catch (const core::JsonFieldError& e) {
    // The one place the reader's errors become ours ("stream layout: rate_hz: must be a number, …").
    throw std::invalid_argument("stream layout: " + std::string(e.what()));
  }
  l.validate();
  return l;
}

void StreamLayout::validate() const {
  if (rate_channels < 0 || rate_channels > core::kMaxRateChannels) {
    throw std::invalid_argument(fmt::format("stream layout: rate_channels {} out of range 0..{}",
                                            rate_channels, core::kMaxRateChannels));
  }
  if (temp_channels < 0 || temp_channels > core::kMaxTempChannels) {
    throw std::invalid_argument(fmt::format("stream layout: temp_channels {} out of range 0..{}",
                                            temp_channels, core::kMaxTempChannels));
  }
  if (!(rate_hz > 0.0))
    throw std::invalid_argument(fmt::format("stream layout: rate_hz {} must be > 0", rate_hz));
  if (!channel_lsb.empty() && channel_lsb.size() != static_cast<std::size_t>(rate_channels)) {
    throw std::invalid_argument(fmt::format("stream layout: channel_lsb has {} entries for {} rate channels",
                                            channel_lsb.size(), rate_channels));
  }
}

std::string StreamLayout::rate_channel_name(int channel) const {
  const auto c = static_cast<std::size_t>(channel);
  return c < channel_names.size() ? channel_names[c] : fmt::format("g{}", channel + 1);
}

}  // namespace fogrig::storage
