// Several units on one virtual fixture (sim config `units`): each on its own pty with its own
// identity and errors, all on one clock and one motion; a unit nobody reads does not stop the
// world; IMU control ops name a unit.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <set>
#include <thread>

#include "core/units.hpp"
#include "daq/frame_decoder.hpp"
#include "sim/testing/imu_reader.hpp"
#include "sim/testing/rig_helpers.hpp"
#include "sim/virtual_rig.hpp"

namespace fogrig::sim {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;

using testing::eventually;
using testing::free_ports;

// Four units: the first and two more error- and noise-free, one with a 100 °/h bias on gyro 1.
SimConfig batch_config() {
  return parse_sim_config(json::parse(R"({
    "imu": {"noise": false, "errors": false, "serial": "B-1"},
    "turntable": {"rate_stability_ppm": 0, "wobble_arcsec": 0, "axis_nonorthogonality_arcsec": 0,
                  "level_error_arcsec": [0, 0]},
    "units": [{"serial": "B-2"},
              {"serial": "B-3", "errors": true, "gyros": [{"bias_dph": 100}, {}, {}, {}],
               "part_number": "FOG-S4-201"},
              {"serial": "B-4"}]})"));
}

// The identity reply of the unit on `device` to one ?ID.
std::optional<daq::IdentityReply> ask_id(const std::string& device) {
  const int fd = ::open(device.c_str(), O_RDWR | O_NOCTTY);
  if (fd < 0) return std::nullopt;
  termios t{};
  ::tcgetattr(fd, &t);
  ::cfmakeraw(&t);
  ::tcsetattr(fd, TCSANOW, &t);
  daq::FrameDecoder dec;
  std::optional<daq::IdentityReply> id;
  dec.set_identity_callback([&](const daq::IdentityReply& r) { id = r; });
  const std::string q = "?ID\r\n";
  if (::write(fd, q.data(), q.size()) != static_cast<ssize_t>(q.size())) return std::nullopt;
  std::vector<daq::FogFrame> frames;
  std::array<std::uint8_t, 4096> buf{};
  const auto end = std::chrono::steady_clock::now() + 10s;
  while (!id && std::chrono::steady_clock::now() < end) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 50) <= 0) continue;
    const ssize_t n = ::read(fd, buf.data(), buf.size());
    if (n > 0) dec.feed(std::span<const std::uint8_t>(buf.data(), static_cast<std::size_t>(n)), frames);
  }
  ::close(fd);
  return id;
}

TEST(MultiUnit, EachUnitHasItsOwnPtyAndAnswersIdWithItsSerial) {
  VirtualRig rig(batch_config(), free_ports());
  ASSERT_EQ(rig.unit_count(), 4u);
  const json e = rig.endpoints();
  ASSERT_EQ(e["units"].size(), 4u);
  EXPECT_EQ(e["units"][0]["device"], e["imu"]["device"]);
  std::set<std::string> devices;
  for (const auto& u : e["units"]) devices.insert(u["device"].get<std::string>());
  EXPECT_EQ(devices.size(), 4u);
  rig.start(Speed{false, 1.0});
  const char* serials[] = {"B-1", "B-2", "B-3", "B-4"};
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_EQ(e["units"][k]["serial"], serials[k]);
    const auto id = ask_id(e["units"][k]["device"].get<std::string>());
    ASSERT_TRUE(id.has_value()) << serials[k];
    EXPECT_EQ(id->serial, serials[k]);
    EXPECT_EQ(id->part_number, k == 2 ? "FOG-S4-201" : "FOG-S4-200");
  }
  const json s = rig.state();
  ASSERT_EQ(s["units"].size(), 4u);
  EXPECT_EQ(s["units"][2]["serial"], "B-3");
  EXPECT_EQ(s["imu"]["serial"], "B-1");
}

TEST(MultiUnit, AllUnitsEmitTheSameSampleOfTheSameMotion) {
  VirtualRig rig(batch_config(), free_ports());
  std::vector<std::unique_ptr<testing::ImuReader>> readers;
  for (std::size_t k = 0; k < 4; ++k)
    readers.push_back(std::make_unique<testing::ImuReader>(rig.unit(k).device()));
  ASSERT_EQ(rig.turntable().handle_line(":mode 1,rate"), "OK");
  ASSERT_EQ(rig.turntable().handle_line(":dem:rate 1,10"), "OK");
  rig.start(Speed::maximum());
  // Sample 4000 (20 s: the table long at 10 °/s) and after, from every unit.
  std::vector<std::vector<testing::IndexedFrame>> f;
  for (auto& r : readers) f.push_back(r->frames_from(4000, 200, 30s));
  for (std::size_t k = 0; k < 4; ++k) ASSERT_EQ(f[k].size(), 200u) << "unit " << k + 1;
  auto dps = [](std::int32_t counts) { return counts * daq::kRateLsbDps; };
  for (std::size_t i = 0; i < 200; ++i) {
    const daq::FogFrame& a = f[0][i].frame;
    for (std::size_t k = 1; k < 4; ++k) {
      const daq::FogFrame& b = f[k][i].frame;
      EXPECT_EQ(b.time_us, a.time_us) << "unit " << k + 1 << " sample " << f[0][i].index;
      if (k == 2) continue;                                                          // the unit with errors
      EXPECT_EQ(b.rate, a.rate) << "unit " << k + 1 << " sample " << f[0][i].index;  // same motion, no errors
      EXPECT_EQ(b.temp, a.temp);
    }
    // Gyro 3 (Z_P, up) sees the table's 10 °/s on every unit.
    for (std::size_t k = 0; k < 4; ++k)
      EXPECT_NEAR(dps(f[k][i].frame.rate[2]), 10.0, 0.01) << "unit " << k + 1;
  }
  // The unit with a 100 °/h bias on gyro 1 reads it on top of the same motion.
  double diff_dph = 0;
  for (std::size_t i = 0; i < 200; ++i)
    diff_dph += 3600.0 * (dps(f[2][i].frame.rate[0]) - dps(f[0][i].frame.rate[0]));
  EXPECT_NEAR(diff_dph / 200, 100.0, 5.0);
}

TEST(MultiUnit, AUnitNobodyReadsDoesNotStallTheWorld) {
  VirtualRig rig(batch_config(), free_ports());
  testing::ImuReader first(rig.unit(0).device());
  testing::ImuReader second(rig.unit(1).device());
  // Unit 3 is never opened; unit 4 is opened and never read (its line fills).
  const int stuck = ::open(rig.unit(3).device().c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK);
  ASSERT_GE(stuck, 0);
  rig.start(Speed::maximum());
  // Beyond what the stuck unit's pty and queue (64 KiB) hold, after its UnitClock::kStallS.
  ASSERT_TRUE(eventually([&] { return rig.samples_emitted() > 20000; }, 30s)) << rig.samples_emitted();
  const json s = rig.state();
  EXPECT_GT(s["units"][2]["frames_dropped"].get<std::int64_t>(), 0);  // no reader
  EXPECT_GT(s["units"][3]["frames_dropped"].get<std::int64_t>(), 0);  // a reader that reads nothing
  EXPECT_EQ(s["units"][1]["frames_dropped"], 0);                      // read: back-pressure, no loss
  EXPECT_EQ(s["units"][0]["frames_dropped"], 0);
  // The read units kept the sample index: their newest frames are within the window of the clock.
  EXPECT_GT(second.newest(), rig.samples_emitted() - 4 * UnitClock::kWindow);
  ::close(stuck);
}

TEST(MultiUnit, PowerCycleAndCableNameAUnitByIndexOrSerial) {
  VirtualRig rig(batch_config(), free_ports());
  rig.start(Speed{false, 1.0});
  EXPECT_EQ(rig.control({{"op", "power_cycle"}, {"device", "imu"}, {"unit_serial", "B-3"}})["device"], "imu");
  ASSERT_TRUE(eventually([&] { return rig.unit(2).power_cycles() == 1; }));
  EXPECT_EQ(rig.unit(0).power_cycles(), 0u);
  EXPECT_EQ(rig.unit(1).power_cycles(), 0u);
  rig.control({{"op", "cable"}, {"device", "imu"}, {"connected", false}, {"unit_index", 2}});
  EXPECT_FALSE(rig.unit(1).cable_connected());
  EXPECT_TRUE(rig.unit(0).cable_connected());
  rig.control({{"op", "power_cycle"}, {"device", "imu"}});  // every unit
  ASSERT_TRUE(eventually([&] { return rig.unit(3).power_cycles() == 1 && rig.unit(0).power_cycles() == 1; }));
  auto error = [&](const json& r) {
    try {
      rig.control(r);
    } catch (const ControlError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_EQ(error({{"op", "power_cycle"}, {"device", "imu"}, {"unit_serial", "B-9"}}),
            "power_cycle: unit_serial: no unit 'B-9' on the fixture (units: B-1, B-2, B-3, B-4)");
  EXPECT_EQ(error({{"op", "power_cycle"}, {"device", "imu"}, {"unit_index", 5}}),
            "power_cycle: unit_index: 5 is not a unit on the fixture (1..4)");
  EXPECT_EQ(error({{"op", "power_cycle"}, {"device", "turntable"}, {"unit_index", 1}}),
            "power_cycle: unit_index, unit_serial: only with device \"imu\"");
  rig.control(
      {{"op", "fault"}, {"device", "imu"}, {"kind", "bit_failure"}, {"sensors", {2}}, {"unit_index", 4}});
  EXPECT_EQ(rig.unit(3).bit_failures(), 2u);
  EXPECT_EQ(rig.unit(0).bit_failures(), 0u);
}

}  // namespace
}  // namespace fogrig::sim
