// The chamber emulator over a real loopback socket, driven by a plain libmodbus client.
#include "sim/chamber_emulator.hpp"

#include <gtest/gtest.h>
#include <modbus/modbus.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <memory>

namespace fogrig::sim {
namespace {

struct Client {
  explicit Client(int port, double timeout_s = 1.0) : ctx(modbus_new_tcp("127.0.0.1", port)) {
    modbus_set_response_timeout(ctx, 0, static_cast<std::uint32_t>(timeout_s * 1e6));
    connected = modbus_connect(ctx) == 0;
  }
  ~Client() {
    modbus_close(ctx);
    modbus_free(ctx);
  }
  // The register value as int16, or −100000 − errno on failure.
  int read(int reg) {
    std::uint16_t v = 0;
    if (modbus_read_registers(ctx, reg, 1, &v) != 1) return -100000 - errno;
    return static_cast<std::int16_t>(v);
  }
  int write(int reg, int value) {
    return modbus_write_register(ctx, reg, static_cast<std::uint16_t>(value)) == 1 ? 0 : errno;
  }
  modbus_t* ctx;
  bool connected = false;
};

constexpr int kIlVal = -100000 - EMBXILVAL;
constexpr int kIlAdd = -100000 - EMBXILADD;

struct ChamberEmulatorTest : ::testing::Test {
  std::atomic<double> now{0.0};
  ChamberConfig cfg = [] {
    ChamberConfig c;
    c.port = 0;
    return c;
  }();
  ChamberEmulator emu{cfg, [this] { return now.load(); }};
};

TEST_F(ChamberEmulatorTest, BindsAFreePortAndReadsTheInitialState) {
  ASSERT_GT(emu.port(), 0);
  Client c(emu.port());
  ASSERT_TRUE(c.connected);
  EXPECT_EQ(c.read(100), 220);
  EXPECT_EQ(c.read(300), 220);
  EXPECT_EQ(c.read(200), 0);
  EXPECT_EQ(c.read(602), -400);  // negative values are two's complement
  EXPECT_EQ(c.read(603), 850);
  EXPECT_EQ(c.read(4003), 2);
  EXPECT_EQ(c.read(103), 0);
  EXPECT_EQ(c.read(107), 0);
}

TEST_F(ChamberEmulatorTest, SetPointWriteDrivesTheModelAtSimTime) {
  Client c(emu.port());
  EXPECT_EQ(c.write(300, 300), 0);  // 30.0 °C: 1.6 °C/min initial slope, below the 3 °C/min limit
  EXPECT_EQ(c.read(300), 300);
  now = 300.0;
  EXPECT_NEAR(c.read(100), 10.0 * (22.0 + 8.0 * (1.0 - std::exp(-1.0))), 1.0);
  // Heat power: slope (30 − 27.06)/300 °C/s over the 3 °C/min capacity = 19.6 % → 1962.
  EXPECT_NEAR(c.read(103), 1962, 10);
  EXPECT_EQ(c.read(107), 0);
  const ChamberThermalState s = emu.advance_to(300.0);
  EXPECT_NEAR(s.air_c, 27.06, 0.01);
  EXPECT_GT(s.imu_temp_rate_c_per_s, 0.0);
}

TEST_F(ChamberEmulatorTest, OutOfRangeWritesAreRefusedAndChangeNothing) {
  Client c(emu.port());
  EXPECT_EQ(c.write(300, 900), EMBXILVAL);   // 90.0 °C > 85.0
  EXPECT_EQ(c.write(300, -401), EMBXILVAL);  // −40.1 °C
  EXPECT_EQ(c.write(4003, 1), EMBXILVAL);    // only ramp-rate steps
  EXPECT_EQ(c.write(4043, 0), EMBXILVAL);    // 0 °C/min
  EXPECT_EQ(c.write(4000, 5), EMBXILVAL);    // commands take 1
  EXPECT_EQ(c.write(1210, 1), EMBXILVAL);    // pause with no profile
  EXPECT_EQ(c.write(603, -500), EMBXILVAL);  // max below min
  EXPECT_EQ(c.read(300), 220);
  EXPECT_EQ(c.read(200), 0);
  EXPECT_EQ(c.read(603), 850);
  // A multi-register write is all or nothing: the good rate is not kept with the bad target.
  const std::uint16_t step[2] = {25, 900};
  EXPECT_EQ(modbus_write_registers(c.ctx, 4043, 2, step), -1);
  EXPECT_EQ(errno, EMBXILVAL);
  EXPECT_EQ(c.read(4043), 10);
}

TEST_F(ChamberEmulatorTest, UnknownRegistersAndFunctionsAreRefused) {
  Client c(emu.port());
  EXPECT_EQ(c.read(101), kIlAdd);
  EXPECT_EQ(c.read(0), kIlAdd);
  EXPECT_EQ(c.read(5000), kIlAdd);
  std::uint16_t v[4];
  EXPECT_EQ(modbus_read_registers(c.ctx, 100, 4, v), -1);  // 101, 102 are not in the map
  EXPECT_EQ(errno, EMBXILADD);
  EXPECT_EQ(c.write(100, 250), EMBXILADD);  // the process value is read-only
  EXPECT_EQ(c.write(200, 2), EMBXILADD);
  EXPECT_EQ(modbus_read_input_registers(c.ctx, 100, 1, v), -1);
  EXPECT_EQ(errno, EMBXILFUN);
  EXPECT_EQ(c.read(100), 220);  // the connection survives exceptions
}

TEST_F(ChamberEmulatorTest, RampStepPauseResumeTerminate) {
  Client c(emu.port());
  const std::uint16_t step[2] = {5, 320};  // 0.5 °C/min to 32.0 °C
  ASSERT_EQ(modbus_write_registers(c.ctx, 4043, 2, step), 2);
  ASSERT_EQ(c.write(4000, 1), 0);
  EXPECT_EQ(c.read(200), 2);
  EXPECT_EQ(c.write(300, 250), EMBXILVAL);  // no static set point while a profile runs
  now = 600.0;
  EXPECT_EQ(c.read(300), 270);
  ASSERT_EQ(c.write(1210, 1), 0);
  EXPECT_EQ(c.read(200), 3);
  now = 1200.0;
  EXPECT_EQ(c.read(300), 270);
  ASSERT_EQ(c.write(1209, 1), 0);
  EXPECT_EQ(c.read(200), 2);
  now = 1500.0;
  EXPECT_EQ(c.read(300), 295);
  ASSERT_EQ(c.write(1217, 1), 0);
  EXPECT_EQ(c.read(200), 0);
  now = 3000.0;
  EXPECT_EQ(c.read(300), 295);
}

TEST_F(ChamberEmulatorTest, PerHourTimeBaseCarriesAQuarterDegreePerMinute) {
  Client c(emu.port());
  EXPECT_EQ(c.read(4042), 0);
  const std::uint16_t step[3] = {1, 150, 320};  // per hour, 15.0 °C/h = 0.25 °C/min, 32.0 °C
  ASSERT_EQ(modbus_write_registers(c.ctx, 4042, 3, step), 3);
  ASSERT_EQ(c.write(4000, 1), 0);
  now = 1200.0;
  EXPECT_EQ(c.read(300), 270);
  EXPECT_EQ(c.read(4043), 150);
  ASSERT_EQ(c.write(4042, 0), 0);  // the rate stays; its register now counts °C/min
  EXPECT_EQ(c.read(4043), 3);      // 0.25 rounds to 0.3 in tenths of °C/min
  EXPECT_EQ(c.write(4042, 2), EMBXILVAL);
  now = 2400.0;
  EXPECT_EQ(c.read(300), 320);
}

TEST_F(ChamberEmulatorTest, FaultsNoReplyAndDisconnect) {
  {
    Client c(emu.port(), 0.2);
    ASSERT_EQ(c.read(100), 220);
    emu.set_comm_fault(ChamberCommFault::no_reply);
    EXPECT_EQ(c.read(100), -100000 - ETIMEDOUT);
  }
  emu.set_comm_fault(ChamberCommFault::disconnect);
  {
    Client c(emu.port(), 0.5);
    EXPECT_LT(c.read(100), -100000);  // closed by the emulator (reset or EOF)
  }
  emu.set_comm_fault(ChamberCommFault::none);
  Client c(emu.port());
  EXPECT_EQ(c.read(100), 220);
  emu.set_reply_delay_s(0.3);
  Client slow(emu.port(), 0.1);
  EXPECT_EQ(slow.read(100), -100000 - ETIMEDOUT);
}

TEST_F(ChamberEmulatorTest, ServesSeveralClients) {
  // A generous reply timeout: under a sanitizer on a loaded machine the emulator's thread can
  // take longer than the default second to answer a client that just connected.
  Client a(emu.port(), 5.0), b(emu.port(), 5.0);
  ASSERT_TRUE(a.connected && b.connected);
  ASSERT_EQ(a.write(300, 250), 0);
  EXPECT_EQ(b.read(300), 250);
  EXPECT_EQ(a.read(300), 250);
  EXPECT_GE(emu.requests_served(), 3);
}

TEST(ChamberEmulator, BusyPortIsNamed) {
  ChamberConfig c;
  c.port = 0;
  ChamberEmulator first(c, [] { return 0.0; });
  c.port = first.port();
  try {
    ChamberEmulator second(c, [] { return 0.0; });
    FAIL() << "bound a busy port";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(std::to_string(c.port)), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace fogrig::sim
