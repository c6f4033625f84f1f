#include "daq/link_counters.hpp"

#include <string>

#include "daq/fog_frame.hpp"
#include "daq/frame_decoder.hpp"
#include "daq/serial_link.hpp"
#include "daq/unit_driver.hpp"

namespace fogrig::daq {

using nlohmann::json;

LinkCounters LinkCounters::of(const DecoderStats& d) {
  LinkCounters c;
  c.frames = d.frames;
  c.bytes = d.bytes;
  c.garbage_bytes = d.garbage_bytes;
  c.sync_losses = d.sync_losses;
  c.crc_errors = d.crc_errors;
  c.lost_samples = d.lost_samples;
  c.status_faults = d.status_faults;
  c.bit_replies = d.bit_replies;
  return c;
}

json LinkCounters::to_json() const {
  return {{"frames", frames},
          {"bytes", bytes},
          {"garbage_bytes", garbage_bytes},
          {"sync_losses", sync_losses},
          {"crc_errors", crc_errors},
          {"lost_samples", lost_samples},
          {"status_faults", status_faults},
          {"bit_replies", bit_replies}};
}

json to_json(const BitReply& r) {
  json failed = json::array();
  const bool lv = r.unit == UnitType::launch_vehicle;
  for (int i = 0; i < (lv ? 6 : 4); ++i)
    if ((r.failed >> i) & 1u)
      failed.push_back(lv && i >= 3 ? "a" + std::to_string(i - 2) : "g" + std::to_string(i + 1));
  if (r.failed & kBitUnitFailure) failed.push_back("unit");
  return {{"passed", r.passed()},     {"unit", to_string(r.unit)},
          {"failed", failed},         {"firmware", r.firmware_string()},
          {"bit_counter", r.counter}, {"temp_c", r.temp[0] * kTempLsbC},
          {"message", r.describe()}};
}

json to_json(const LinkStats& s) {
  json j = LinkCounters::of(s.decoder).to_json();
  j["device"] = s.device;
  j["baud"] = s.baud;
  j["connected"] = s.connected;
  j["reconnects"] = s.reconnects;
  j["losses"] = s.losses;
  j["in_sync"] = s.in_sync;
  j["bytes_since_frame"] = s.bytes_since_frame;
  j["no_sync_episodes"] = s.no_sync_episodes;
  j["last_error"] = s.last_error;
  j["bit"] = s.last_bit ? to_json(*s.last_bit) : json(nullptr);
  return j;
}

}  // namespace fogrig::daq
