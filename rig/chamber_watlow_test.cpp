// WatlowChamber against the chamber emulator over real loopback sockets, and the emulator
// against Debian's mbpoll (any Modbus client must work with it).
#include "rig/chamber_watlow.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <string>

#include "rig/rig_error.hpp"
#include "sim/chamber_emulator.hpp"

namespace fogrig::rig {
namespace {

using sim::ChamberCommFault;
using sim::ChamberEmulator;

struct WatlowChamberTest : ::testing::Test {
  std::atomic<double> now{0.0};
  sim::ChamberConfig cfg = [] {
    sim::ChamberConfig c;
    c.port = 0;
    return c;
  }();
  ChamberEmulator emu{cfg, [this] { return now.load(); }};
  WatlowOptions options(double timeout_s = 0.5) {
    WatlowOptions o;
    o.port = emu.port();
    o.response_timeout_s = timeout_s;
    return o;
  }
};

TEST_F(WatlowChamberTest, ReadsAndWritesTheSetPoint) {
  WatlowChamber ch(options());
  EXPECT_DOUBLE_EQ(ch.air_temperature_c(), 22.0);
  ch.set_set_point_c(-12.5);
  EXPECT_DOUBLE_EQ(ch.set_point_c(), -12.5);
  now = 120.0;  // cooling at the 2 °C/min limit
  EXPECT_NEAR(ch.air_temperature_c(), 18.0, 0.05);
  EXPECT_DOUBLE_EQ(ch.cool_power_pct(), 100.0);
  EXPECT_DOUBLE_EQ(ch.heat_power_pct(), 0.0);
  const auto s = ch.status();
  EXPECT_EQ(s["kind"], "chamber");
  EXPECT_TRUE(s["connected"].get<bool>());
  EXPECT_DOUBLE_EQ(s["last"]["air_c"].get<double>(), 18.0);
  EXPECT_EQ(s["link"]["errors"], 0);
}

TEST_F(WatlowChamberTest, RampPauseResumeTerminate) {
  WatlowChamber ch(options());
  ch.start_ramp(40.0, 0.25);
  EXPECT_EQ(ch.profile_state(), ChamberProfileState::running);
  now = 1200.0;  // 20 min at 0.25 °C/min
  EXPECT_NEAR(ch.set_point_c(), 27.0, 0.051);
  EXPECT_NEAR(ch.air_temperature_c(), 27.0 - 1.25, 0.15);  // lag r·τ_air = 1.25 °C
  ch.pause_profile();
  EXPECT_EQ(ch.profile_state(), ChamberProfileState::holding);
  now = 2400.0;
  EXPECT_NEAR(ch.set_point_c(), 27.0, 0.051);
  ch.resume_profile();
  EXPECT_EQ(ch.profile_state(), ChamberProfileState::running);
  now = 3600.0;
  EXPECT_NEAR(ch.set_point_c(), 32.0, 0.051);
  ch.terminate_profile();
  EXPECT_EQ(ch.profile_state(), ChamberProfileState::idle);
  now = 20000.0;
  EXPECT_NEAR(ch.set_point_c(), 32.0, 0.051);
  EXPECT_NEAR(ch.air_temperature_c(), 32.0, 0.051);
  EXPECT_NEAR(emu.advance_to(20000.0).imu_temp_c, 35.0, 0.05);  // +3 °C self-heating
}

TEST_F(WatlowChamberTest, LimitsAndRefusalsAreDeviceErrors) {
  WatlowChamber ch(options());
  const ChamberLimits l = ch.limits();
  EXPECT_DOUBLE_EQ(l.min_c, -40.0);
  EXPECT_DOUBLE_EQ(l.max_c, 85.0);
  try {
    ch.set_set_point_c(90.0);
    FAIL() << "no error";
  } catch (const DeviceError& e) {
    EXPECT_EQ(e.code(), 3);  // ILLEGAL DATA VALUE
    EXPECT_THAT(e.what(), ::testing::HasSubstr("write 300 <- 900"));
    EXPECT_THAT(e.what(), ::testing::HasSubstr(std::to_string(emu.port())));
  }
  EXPECT_DOUBLE_EQ(ch.set_point_c(), 22.0);
  ch.set_limits({10.0, 40.0});
  EXPECT_DOUBLE_EQ(ch.limits().max_c, 40.0);
  EXPECT_THROW(ch.start_ramp(45.0, 0.25), DeviceError);
  EXPECT_THROW(ch.set_limits({-50.0, 40.0}), DeviceError);
  EXPECT_THROW(ch.pause_profile(), DeviceError);  // nothing to pause
  EXPECT_THROW(ch.start_ramp(30.0, 0.0), std::invalid_argument);
  EXPECT_THROW(ch.start_ramp(30.0, 0.123), std::invalid_argument);  // not in 0.1 °C/min or °C/h
  EXPECT_THROW(ch.set_set_point_c(1e6), std::invalid_argument);
  EXPECT_EQ(ch.profile_state(), ChamberProfileState::idle);
  EXPECT_GE(ch.status()["link"]["errors"].get<long>(), 4);
}

TEST_F(WatlowChamberTest, TimeoutIsDeviceTimeoutThenRecovers) {
  WatlowChamber ch(options(0.2));
  ASSERT_DOUBLE_EQ(ch.air_temperature_c(), 22.0);
  emu.set_comm_fault(ChamberCommFault::no_reply);
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_THROW(ch.air_temperature_c(), DeviceTimeout);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(2));
  emu.set_comm_fault(ChamberCommFault::none);
  emu.set_reply_delay_s(0.5);
  EXPECT_THROW(ch.set_point_c(), DeviceTimeout);
  emu.set_reply_delay_s(0.0);
  std::this_thread::sleep_for(std::chrono::milliseconds(600));  // let the late reply go out
  EXPECT_DOUBLE_EQ(ch.set_point_c(), 22.0);                     // fresh connection: no stale reply is taken
  EXPECT_EQ(ch.status()["link"]["timeouts"], 2);
}

TEST_F(WatlowChamberTest, CommunicationLossIsDeviceLostThenReconnects) {
  WatlowChamber ch(options(0.5));
  ASSERT_DOUBLE_EQ(ch.air_temperature_c(), 22.0);
  emu.set_comm_fault(ChamberCommFault::disconnect);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // the emulator closes us
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_THROW(ch.air_temperature_c(), DeviceLost);
  EXPECT_THROW(ch.air_temperature_c(), DeviceLost);  // reconnect is accepted, then closed
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(3));
  EXPECT_FALSE(ch.status()["connected"].get<bool>());
  emu.set_comm_fault(ChamberCommFault::none);
  EXPECT_DOUBLE_EQ(ch.air_temperature_c(), 22.0);
  EXPECT_TRUE(ch.status()["connected"].get<bool>());
}

TEST(WatlowChamber, NoServerIsDeviceLost) {
  WatlowOptions o;
  o.port = 1;  // nothing listens on port 1 of the loopback
  WatlowChamber ch(o);
  EXPECT_THROW(ch.air_temperature_c(), DeviceLost);
}

// --- mbpoll -------------------------------------------------------------------------------------

constexpr const char* kMbpoll = "/usr/bin/mbpoll";

// Runs a command, returns its exit status and output (stdout + stderr).
int run(const std::string& cmd, std::string& out) {
  out.clear();
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (p == nullptr) return -1;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
  const int st = ::pclose(p);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

TEST_F(WatlowChamberTest, MbpollReadsAndWritesTheEmulator) {
  if (::access(kMbpoll, X_OK) != 0)
    GTEST_SKIP() << "mbpoll is not installed (scripts/install-deps installs it: apt-get install mbpoll)";
  // mbpoll numbers references from 1: -r 101 is PDU address 100 (use -0 for 0-based).
  const std::string base = std::string(kMbpoll) + " -m tcp -a 1 -o 2 -p " + std::to_string(emu.port()) + " ";
  std::string out;
  ASSERT_EQ(run(base + "-r 101 -c 1 -1 127.0.0.1", out), 0) << out;
  EXPECT_THAT(out, ::testing::HasSubstr("[101]: \t220")) << out;
  ASSERT_EQ(run(base + "-r 301 127.0.0.1 255", out), 0) << out;
  WatlowChamber ch(options());
  EXPECT_DOUBLE_EQ(ch.set_point_c(), 25.5);
  // mbpoll's -t 4 takes 0…65535: a negative value goes as its two's complement (65431 = −105).
  ASSERT_EQ(run(base + "-0 -r 300 127.0.0.1 65431", out), 0) << out;  // 0-based addressing
  EXPECT_DOUBLE_EQ(ch.set_point_c(), -10.5);
  ASSERT_EQ(run(base + "-r 301 -c 1 -1 127.0.0.1", out), 0) << out;
  EXPECT_THAT(out, ::testing::HasSubstr("[301]: \t65431 (-105)")) << out;
  // Refusals reach mbpoll as Modbus exceptions.
  EXPECT_NE(run(base + "-r 301 127.0.0.1 900", out), 0) << out;
  EXPECT_THAT(out, ::testing::HasSubstr("Illegal data value")) << out;
  EXPECT_NE(run(base + "-r 102 -c 1 -1 127.0.0.1", out), 0) << out;
  EXPECT_THAT(out, ::testing::HasSubstr("Illegal data address")) << out;
  EXPECT_DOUBLE_EQ(ch.set_point_c(), -10.5);
}

}  // namespace
}  // namespace fogrig::rig
