// The coil source's driver against the emulator over a real loopback socket: set points, the
// read-back, a refused current as DeviceError with the SCPI code, a source that does not answer
// as DeviceTimeout, a pulled cable as DeviceLost, and the reconnection after it.
#include "rig/coil_scpi.hpp"

#include <gtest/gtest.h>

#include <thread>

#include "rig/rig_error.hpp"
#include "sim/coil_emulator.hpp"

namespace fogrig::rig {
namespace {

using namespace std::chrono_literals;

struct CoilScpiTest : ::testing::Test {
  CoilScpiTest() {
    sim::CoilConfig c;
    c.port = 0;
    c.time_constant_s = 0.0;
    emu = std::make_unique<sim::CoilEmulator>(io, c, [this] { return t_s.load(); });
    emu->start();
    thread = std::thread([this] { io.run(); });
    ScpiCoilOptions o;
    o.endpoint.port = emu->port();
    o.request_timeout = 300ms;
    coil = std::make_unique<ScpiCoilSupply>(o);
  }
  ~CoilScpiTest() override {
    coil.reset();
    emu->stop();
    work.reset();
    io.stop();
    thread.join();
  }
  boost::asio::io_context io;
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type> work =
      boost::asio::make_work_guard(io);
  std::atomic<double> t_s{0.0};
  std::unique_ptr<sim::CoilEmulator> emu;
  std::thread thread;
  std::unique_ptr<ScpiCoilSupply> coil;
};

TEST_F(CoilScpiTest, SetsTheCurrentAndReadsItBack) {
  EXPECT_EQ(coil->identify().rfind("FOGRIG,VCS-5,", 0), 0U);
  EXPECT_DOUBLE_EQ(coil->max_current_a(), 5.0);
  coil->set_current_a(-2.25);
  coil->set_output(true);
  t_s = 1.0;
  EXPECT_DOUBLE_EQ(coil->set_point_a(), -2.25);
  EXPECT_TRUE(coil->output());
  EXPECT_NEAR(coil->measured_current_a(), -2.25, 1e-4);
  EXPECT_NEAR(emu->truth().current_a, -2.25, 1e-12);
  const auto st = coil->status_json();
  EXPECT_EQ(st["device"], "coil");
  EXPECT_TRUE(st["link"]["connected"].get<bool>());
  EXPECT_NEAR(st["measured_a"].get<double>(), -2.25, 1e-4);
}

TEST_F(CoilScpiTest, ARefusedCurrentIsADeviceErrorWithTheScpiCode) {
  coil->set_current_a(1.0);
  try {
    coil->set_current_a(7.5);
    FAIL() << "7.5 A accepted";
  } catch (const DeviceError& e) {
    EXPECT_EQ(e.code(), -222);
    EXPECT_NE(std::string(e.what()).find("7.5 A is beyond the limit 5 A"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("coil 127.0.0.1:"), std::string::npos) << e.what();
  }
  EXPECT_DOUBLE_EQ(coil->set_point_a(), 1.0);  // unchanged
  EXPECT_THROW(coil->set_current_a(std::nan("")), std::invalid_argument);
}

TEST_F(CoilScpiTest, ASourceThatDoesNotAnswerTimesOutThenRecovers) {
  coil->identify();
  emu->set_reply_delay(1.0);
  EXPECT_THROW(coil->measured_current_a(), DeviceTimeout);
  emu->set_reply_delay(0.0);
  std::this_thread::sleep_for(1100ms);  // the late reply went to the closed link
  EXPECT_NO_THROW(coil->measured_current_a());
  EXPECT_EQ(coil->status_json()["link"]["timeouts"].get<int>(), 1);
}

TEST_F(CoilScpiTest, APulledCableIsLostThenReconnects) {
  coil->identify();
  emu->set_cable_connected(false);
  EXPECT_THROW(coil->measured_current_a(), DeviceLost);
  EXPECT_THROW(coil->measured_current_a(), RigError);  // the connection is closed on accept
  emu->set_cable_connected(true);
  EXPECT_NO_THROW(coil->measured_current_a());
  EXPECT_GE(coil->status_json()["link"]["opens"].get<int>(), 2);
}

}  // namespace
}  // namespace fogrig::rig
