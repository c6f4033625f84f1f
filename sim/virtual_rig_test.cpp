// The coupled virtual rig and its control endpoint, over real sockets and the real pty: the
// endpoints, every control op through sim::ControlClient, refusals naming the field, the IMU
// cable and power cycle, and table and chamber advancing on the sim clock (not wall time).
#include "sim/virtual_rig.hpp"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include "core/earth.hpp"
#include "core/units.hpp"
#include "sim/control_client.hpp"
#include "sim/testing/imu_reader.hpp"
#include "sim/testing/rig_helpers.hpp"

namespace fogrig::sim {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;

using testing::eventually;
using testing::free_ports;

SimConfig quiet_config(json extra = json::object()) {
  json j = {{"imu", {{"noise", false}, {"errors", false}}}};
  j.merge_patch(extra);
  return parse_sim_config(j);
}

ControlClient client(const VirtualRig& rig) {
  return ControlClient("127.0.0.1", rig.endpoints()["control"]["port"].get<unsigned short>());
}

// Connects to 127.0.0.1:port and closes: true when something listens.
bool listening(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const bool ok = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  ::close(fd);
  return ok;
}

TEST(VirtualRig, EndpointsAreValidAndServedRightAfterConstruction) {
  VirtualRig rig(quiet_config(), free_ports());
  const json e = rig.endpoints();
  ASSERT_TRUE(e["imu"]["device"].get<std::string>().starts_with("/dev/pts/")) << e.dump();
  EXPECT_EQ(e["imu"]["baud"], 921600);
  for (const char* k : {"turntable", "chamber", "control"}) {
    EXPECT_EQ(e[k]["host"], "127.0.0.1") << k;
    const int port = e[k]["port"].get<int>();
    EXPECT_GT(port, 0) << k;
    EXPECT_TRUE(listening(port)) << k;
  }
  EXPECT_EQ(client(rig).call({{"op", "state"}})["samples"], 0);  // served before start()
}

TEST(VirtualRig, ConfiguredPortsAreUsedAndABusyOneIsNamed) {
  VirtualRig a(quiet_config(), free_ports());
  const int busy = a.endpoints()["control"]["port"].get<int>();
  SimConfig c = quiet_config();
  c.turntable.port = 0;
  c.chamber.port = 0;
  c.control.port = busy;
  try {
    VirtualRig b(c);
    FAIL() << "bound a busy port";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(std::to_string(busy)), std::string::npos) << e.what();
  }
}

TEST(VirtualRig, ControlOpsChangeTheWorldAndStateReportsThem) {
  VirtualRig rig(quiet_config(), free_ports());
  ControlClient c = client(rig);
  json s = c.call({{"op", "state"}});
  EXPECT_EQ(s["ok"], true);
  EXPECT_EQ(s["setup"], "Z");
  EXPECT_EQ(s["shield"], false);
  EXPECT_EQ(s["cables"], (json{{"imu", true}, {"turntable", true}, {"chamber", true}, {"coil", true}}));
  EXPECT_EQ(s["coil"]["output"], false);
  EXPECT_EQ(s["turntable"]["axes"].size(), 2u);
  EXPECT_EQ(s["chamber"]["profile"], "idle");
  EXPECT_DOUBLE_EQ(s["imu"]["temp_c"].get<double>(), 22.0 + 3.0);  // warm: ambient + self-heating

  EXPECT_EQ(c.call({{"op", "mount"}, {"setup", "X"}})["setup"], "X");
  EXPECT_EQ(rig.setup(), FixtureSetup::x_up);
  EXPECT_TRUE(rig.R_T_P().isApprox(setup_attitude(FixtureSetup::x_up, 0.0)));
  EXPECT_EQ(c.call({{"op", "shield"}, {"fitted", true}})["shield"], true);
  EXPECT_TRUE(rig.world().state().shielded);
  c.call({{"op", "cable"}, {"device", "chamber"}, {"connected", false}});
  c.call({{"op", "interlock"}, {"axis", 2}, {"open", true}});
  c.call({{"op", "fault"}, {"device", "chamber"}, {"kind", "slow_replies"}, {"delay_s", 0.25}});
  s = c.call({{"op", "state"}});
  EXPECT_EQ(s["setup"], "X");
  EXPECT_EQ(s["shield"], true);
  EXPECT_EQ(s["cables"]["chamber"], false);
  EXPECT_EQ(s["turntable"]["axes"][1]["interlock"], "open");
  EXPECT_DOUBLE_EQ(s["chamber"]["reply_delay_s"].get<double>(), 0.25);
  c.call({{"op", "interlock"}, {"axis", 2}, {"open", false}});
  EXPECT_EQ(c.call({{"op", "state"}})["turntable"]["axes"][1]["interlock"], "closed");
  // The in-process call is the same code path.
  EXPECT_EQ(rig.control({{"op", "mount"}, {"setup", "Y"}})["setup"], "Y");
}

TEST(VirtualRig, BadRequestsAreRefusedNamingTheFieldAndChangeNothing) {
  VirtualRig rig(quiet_config(), free_ports());
  ControlClient c = client(rig);
  auto error = [&](const json& r) -> std::string {
    try {
      c.call(r);
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "(accepted)";
  };
  EXPECT_EQ(error({{"setup", "X"}}),
            "op: is required (mount, shield, cable, power_cycle, interlock, fault, state)");
  EXPECT_EQ(error({{"op", "dance"}}),
            "op: \"dance\" is not one of mount, shield, cable, power_cycle, interlock, fault, state");
  EXPECT_EQ(error({{"op", "mount"}, {"setup", "W"}}),
            "mount: setup: \"W\" is not one of \"Z\", \"X\", \"Y\"");
  EXPECT_EQ(error({{"op", "mount"}}), "mount: setup: is required");
  EXPECT_EQ(error({{"op", "shield"}, {"fitted", "yes"}}),
            "shield: fitted: must be true or false, got \"yes\"");
  EXPECT_EQ(error({{"op", "shield"}, {"fitted", true}, {"colour", 1}}), "shield: colour: unknown key");
  EXPECT_EQ(error({{"op", "cable"}, {"device", "printer"}, {"connected", false}}),
            "cable: device: \"printer\" is not one of \"imu\", \"turntable\", \"chamber\", \"coil\"");
  EXPECT_EQ(error({{"op", "interlock"}, {"axis", 3}, {"open", true}}),
            "interlock: axis: 3 is not an axis of the table (1..2)");
  EXPECT_EQ(
      error({{"op", "fault"}, {"device", "turntable"}, {"kind", "smoke"}}),
      "fault: kind: \"smoke\" is not a turntable fault (axis_fault, slow_replies, drop_connections, clear)");
  EXPECT_EQ(error({{"op", "fault"}, {"device", "chamber"}, {"kind", "slow_replies"}, {"delay_s", -1}}),
            "fault chamber slow_replies: delay_s: -1 is out of range [0, 60]");
  EXPECT_EQ(
      error({{"op", "fault"}, {"device", "turntable"}, {"kind", "axis_fault"}, {"axis", 1}, {"code", 0}}),
      "fault turntable axis_fault: code: 0 is out of range [1, 9999]");
  // Not JSON / not an object: an error reply, the connection stays usable.
  const int port = rig.endpoints()["control"]["port"].get<int>();
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  const std::string lines = "{not json\n[1,2]\n{\"op\":\"state\"}\n";
  ASSERT_EQ(::write(fd, lines.data(), lines.size()), static_cast<ssize_t>(lines.size()));
  std::string got;
  char buf[8192];
  while (std::count(got.begin(), got.end(), '\n') < 3) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    ASSERT_GT(n, 0);
    got.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  const auto l1 = json::parse(got.substr(0, got.find('\n')));
  EXPECT_EQ(l1["ok"], false);
  EXPECT_TRUE(l1["error"].get<std::string>().starts_with("request is not valid JSON")) << l1;
  const std::string rest = got.substr(got.find('\n') + 1);
  EXPECT_EQ(json::parse(rest.substr(0, rest.find('\n')))["error"],
            "request must be a JSON object, e.g. {\"op\":\"state\"}");
  EXPECT_EQ(json::parse(rest.substr(rest.find('\n') + 1))["ok"], true);
  // Nothing changed.
  const json s = c.call({{"op", "state"}});
  EXPECT_EQ(s["setup"], "Z");
  EXPECT_EQ(s["shield"], false);
  EXPECT_EQ(s["cables"]["chamber"], true);
}

TEST(VirtualRig, ClientThrowsWhenNobodyListens) {
  int port = 0;
  {
    VirtualRig rig(quiet_config(), free_ports());
    port = rig.endpoints()["control"]["port"].get<int>();
  }
  ControlClient c("127.0.0.1", static_cast<unsigned short>(port), 500ms);
  EXPECT_THROW(c.call({{"op", "state"}}), std::runtime_error);
}

TEST(VirtualRig, TableAndChamberRunOnTheSimClockNotWallTime) {
  VirtualRig rig(quiet_config(), free_ports());
  // Before start() the clock stands: a demanded move does not happen in wall time.
  ASSERT_EQ(rig.turntable().handle_line(":mode 1,rate"), "OK");
  ASSERT_EQ(rig.turntable().handle_line(":dem:rate 1,10"), "OK");
  rig.chamber().with_model([](ChamberModel& m) { m.set_set_point(40.0); });
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(rig.turntable().truth().rate_dps[0], 0.0);
  EXPECT_EQ(rig.turntable().truth().t_s, 0.0);
  // At 100× real time, 0.3 s of wall time is ~30 s of table and chamber time.
  rig.start(Speed{false, 100.0});
  ASSERT_TRUE(eventually([&] { return rig.sim_time_s() >= 20.0; }));
  const TurntableTruth t = rig.turntable().truth();
  EXPECT_NEAR(t.t_s, rig.sim_time_s(), 0.05);
  EXPECT_NEAR(t.rate_dps[0], 10.0, 1e-3);  // the default rate stability is 5 ppm
  double air = 0;
  rig.chamber().with_model([&](ChamberModel& m) { air = m.air_c(); });
  EXPECT_GT(air, 22.5);  // ≥ 20 s at the 3 °C/min heating limit
  // The world follows the table: the IMU turns with it, the table rate is in ω_rel.
  const WorldState ws = rig.world().state();
  EXPECT_NEAR(ws.omega_rel_P.z(), units::deg_to_rad(10.0), units::deg_to_rad(1e-3));
  // Remounting while the table turns is refused.
  EXPECT_THROW(rig.control({{"op", "mount"}, {"setup", "X"}}), ControlError);
  EXPECT_EQ(rig.setup(), FixtureSetup::z_up);
}

TEST(VirtualRig, ImuCablePullLosesFramesAndPowerCycleRestartsTheCounter) {
  VirtualRig rig(quiet_config(), free_ports());
  rig.start(Speed{false, 20.0});  // paced: the clock runs whatever the host does
  testing::ImuReader reader(rig.imu().device());
  ASSERT_TRUE(eventually([&] { return reader.frames_read() > 100; }));
  ControlClient c = client(rig);
  c.call({{"op", "cable"}, {"device", "imu"}, {"connected", false}});
  std::this_thread::sleep_for(100ms);  // what was in flight arrives
  const std::uint64_t before = reader.frames_read();
  const std::int64_t newest = reader.newest();
  std::this_thread::sleep_for(300ms);
  EXPECT_EQ(reader.frames_read(), before);  // nothing while pulled
  c.call({{"op", "cable"}, {"device", "imu"}, {"connected", true}});
  ASSERT_TRUE(eventually([&] { return reader.frames_read() > before + 50; }));
  // The counter ran on: the host sees the gap (~300 ms × 20 × 200 Hz = 1200 frames).
  const auto after = reader.frames_from(reader.newest() - 10, 10);
  ASSERT_FALSE(after.empty());
  EXPECT_GT(after.front().index - newest, 600);

  const std::uint64_t mark = reader.frames_read();
  c.call({{"op", "power_cycle"}, {"device", "imu"}});
  ASSERT_TRUE(eventually([&] { return reader.frames_read() > mark + 100; }));
  // The unit restarted: the counter starts again at 0 and counts on from there.
  const auto since = reader.read_since(mark);
  std::size_t zero = since.size();
  for (std::size_t i = 0; i < since.size(); ++i)
    if (since[i].frame.counter == 0) {
      zero = i;
      break;
    }
  ASSERT_LT(zero + 50, since.size()) << "no restart at counter 0";
  for (std::size_t i = zero; i < zero + 50; ++i) EXPECT_EQ(since[i].frame.counter, i - zero);
}

// The table's own errors move the IMU: R_L_P = R_L_T(true angles, levelling, wobble,
// non-orthogonality) · R_T_P(face), through the emulator's sample path.
TEST(VirtualRig, TheTablesGeometryErrorsReachTheGyros) {
  SimConfig c = quiet_config(json{{"turntable",
                                   {{"level_error_arcsec", {300.0, -200.0}},
                                    {"wobble_arcsec", 150.0},
                                    {"axis_nonorthogonality_arcsec", 120.0},
                                    {"rate_stability_ppm", 0.0}}}});
  VirtualRig rig(c, free_ports());
  for (const char* line : {":mode 1,pos", ":dem:pos 1,70", ":mode 2,pos", ":dem:pos 2,10"})
    ASSERT_EQ(rig.turntable().handle_line(line), "OK") << line;
  rig.control({{"op", "mount"}, {"setup", "Y"}});
  rig.start(Speed::maximum());
  testing::ImuReader reader(rig.imu().device());
  ASSERT_TRUE(eventually(
      [&] {
        const auto t = rig.turntable().truth();
        return t.position_deg[0] == 70.0 && t.position_deg[1] == 10.0 && t.rate_dps[0] == 0.0 &&
               t.rate_dps[1] == 0.0;
      },
      20s));
  const TurntableTruth t = rig.turntable().truth();
  const core::Mat3 R_L_P = t.R_L_T * setup_attitude(FixtureSetup::y_up, 0.0);
  const core::Mat3 perfect = core::rot_z(units::deg_to_rad(70.0)) * core::rot_x(units::deg_to_rad(10.0)) *
                             setup_attitude(FixtureSetup::y_up, 0.0);
  const core::Vec3 earth_L = core::earth_rate_L(c.site_si());
  const auto frames = reader.frames_from(rig.samples_emitted(), 10);
  ASSERT_EQ(frames.size(), 10u);
  int differs = 0;
  for (int g = 1; g <= 4; ++g) {
    const std::int32_t want = daq::rate_rads_to_counts(rig.world().axis(g).dot(R_L_P.transpose() * earth_L));
    const std::int32_t ideal =
        daq::rate_rads_to_counts(rig.world().axis(g).dot(perfect.transpose() * earth_L));
    differs = std::max(differs, std::abs(want - ideal));
    for (const auto& f : frames) EXPECT_EQ(f.frame.rate[g - 1], want) << "gyro " << g;
  }
  EXPECT_GE(differs, 5);  // the errors are visible: the test can tell a perfect table from this one
}

// The coupled rig at --speed max with the default (full) error and noise models and the table
// turning: how many samples per wall second the one clock makes (printed for the record). The
// floor is the release build's (>= 50x real time even on a loaded 2-core machine); under a
// sanitizer's instrumentation (TSan measured 7 900 samples/s beside another test) only 10x.
#if defined(__SANITIZE_THREAD__) || defined(__SANITIZE_ADDRESS__)
constexpr double kMinCoupledSamplesPerS = 2000.0;
#else
constexpr double kMinCoupledSamplesPerS = 10000.0;
#endif
TEST(VirtualRig, CoupledMaxSpeedThroughput) {
  VirtualRig rig(parse_sim_config(json::object()), free_ports());
  ASSERT_EQ(rig.turntable().handle_line(":mode 1,rate"), "OK");
  ASSERT_EQ(rig.turntable().handle_line(":dem:rate 1,1"), "OK");
  rig.start(Speed::maximum());
  testing::ImuReader reader(rig.imu().device(), 1000);
  ASSERT_TRUE(eventually([&] { return reader.frames_read() > 2000; }));
  const auto t0 = std::chrono::steady_clock::now();
  const std::int64_t n0 = rig.samples_emitted();
  std::this_thread::sleep_for(1500ms);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double rate = static_cast<double>(rig.samples_emitted() - n0) / wall;
  std::printf(
      "[ coupled rig ] %.0f samples/s wall at --speed max (%.0fx real time at %.0f Hz; 10 h = %.0f s)\n",
      rate, rate / rig.config().imu.rate_hz, rig.config().imu.rate_hz,
      36000.0 * rig.config().imu.rate_hz / rate);
  EXPECT_GT(rate, kMinCoupledSamplesPerS);
  // The table kept up with the clock. Stopped first: read while the rig runs at > 1000× real
  // time, the two clocks are read a few µs apart, which is tens of ms of rig time (a CI run
  // failed its first attempt by 25 ms).
  rig.stop();
  EXPECT_NEAR(rig.turntable().truth().t_s, rig.sim_time_s(), 0.01);
}

}  // namespace
}  // namespace fogrig::sim
