#include "daq/link_counters.hpp"

#include <gtest/gtest.h>

#include <set>
#include <string>

#include "daq/fog_frame.hpp"
#include "daq/frame_decoder.hpp"
#include "daq/serial_link.hpp"

namespace fogrig::daq {
namespace {

std::set<std::string> keys(const nlohmann::json& j) {
  std::set<std::string> k;
  for (const auto& [key, v] : j.items()) k.insert(key);
  return k;
}

TEST(LinkCounters, TakesTheDecodersCountersUnderTheirApiNames) {
  DecoderStats d;
  d.frames = 1000;
  d.bytes = 44000;
  d.garbage_bytes = 7;
  d.sync_losses = 2;
  d.crc_errors = 3;
  d.lost_samples = 4;
  d.status_faults = 5;
  d.bit_replies = 1;
  d.identity_replies = 9;  // not a link counter of the API
  const LinkCounters c = LinkCounters::of(d);
  EXPECT_EQ(c.frames, 1000u);
  EXPECT_EQ(c.crc_errors, 3u);
  EXPECT_EQ(c.lost_samples, 4u);
  const nlohmann::json j = c.to_json();
  EXPECT_EQ(j, (nlohmann::json{{"frames", 1000},
                               {"bytes", 44000},
                               {"garbage_bytes", 7},
                               {"sync_losses", 2},
                               {"crc_errors", 3},
                               {"lost_samples", 4},
                               {"status_faults", 5},
                               {"bit_replies", 1}}));
}

TEST(LinkCounters, TheLinkObjectOfTheRigStatus) {
  LinkStats s;
  s.device = "/dev/ttyUSB0";
  s.baud = 921600;
  s.connected = true;
  s.decoder.frames = 12;
  s.decoder.crc_errors = 1;
  nlohmann::json j = to_json(s);
  EXPECT_EQ(keys(j), (std::set<std::string>{"device", "baud", "connected", "reconnects", "losses", "in_sync",
                                            "bytes_since_frame", "no_sync_episodes", "last_error", "frames",
                                            "bytes", "garbage_bytes", "sync_losses", "crc_errors",
                                            "lost_samples", "status_faults", "bit_replies", "bit"}));
  EXPECT_EQ(j["device"], "/dev/ttyUSB0");
  EXPECT_EQ(j["frames"], 12);
  EXPECT_EQ(j["crc_errors"], 1);
  EXPECT_TRUE(j["bit"].is_null());

  BitReply b;
  b.unit = UnitType::launch_vehicle;
  b.failed = 0b1010 | kBitUnitFailure;  // gyro 2, accel 1, the unit
  b.counter = 3;
  b.temp[0] = 25 * 256;
  s.last_bit = b;
  j = to_json(s);
  EXPECT_EQ(j["bit"]["passed"], false);
  EXPECT_EQ(j["bit"]["failed"], (nlohmann::json{"g2", "a1", "unit"}));
  EXPECT_EQ(j["bit"]["bit_counter"], 3);
  EXPECT_DOUBLE_EQ(j["bit"]["temp_c"].get<double>(), 25.0);
  EXPECT_EQ(j["bit"]["message"], b.describe());
}

}  // namespace
}  // namespace fogrig::daq
