// The coil source's model: its SCPI subset (docs/protocols/coil.md), limits, error queue and
// first-order response, and the coil's field in L.
#include "sim/coil_model.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace fogrig::sim {
namespace {

CoilConfig coil_test_config() {
  CoilConfig c;
  c.ut_per_a = 200.0;
  c.max_current_a = 5.0;
  c.azimuth_deg = 90.0;  // East
  c.elevation_deg = 30.0;
  c.time_constant_s = 0.05;
  c.resolution_a = 1e-4;
  return c;
}

TEST(CoilModel, SetPointOutputAndReadBackFollowTheCommands) {
  CoilModel m(coil_test_config());
  EXPECT_EQ(m.execute("*IDN?").rfind("FOGRIG,", 0), 0U);
  EXPECT_EQ(m.execute("CURR 2.5;*OPC?"), "1");
  EXPECT_EQ(m.execute("CURR?"), "2.500000");
  EXPECT_EQ(m.execute("OUTP?"), "0");
  m.advance_to(1.0);
  EXPECT_EQ(m.execute("MEAS:CURR?"), "0.000000");  // output off: no current
  EXPECT_EQ(m.execute("outp on"), "");             // any case; no reply to a set command
  m.advance_to(1.05);                              // one time constant
  EXPECT_NEAR(m.current_a(), 2.5 * (1 - std::exp(-1.0)), 1e-9);
  m.advance_to(2.0);
  EXPECT_EQ(m.execute("MEASure:CURRent?;OUTPut?"), "2.500000;1");  // long forms, two replies
  EXPECT_EQ(m.execute("SOUR:CURR -1.25;:SYST:ERR?"), "0,\"No error\"");
  m.advance_to(3.0);
  EXPECT_NEAR(m.current_a(), -1.25, 1e-7);  // 20 time constants: e^-20 of the 3.75 A step
  EXPECT_EQ(m.execute("CURR? MAX"), "5.000000");
}

TEST(CoilModel, TheFieldIsAlongTheCoilsAxisInTheLab) {
  CoilModel m(coil_test_config());
  m.execute("CURR 1;OUTP ON");
  m.advance_to(10.0);
  const core::Vec3 b = m.field_L_tesla() * 1e6;  // µT
  // 200 µT along azimuth 90° (East = −y in NWU), 30° up.
  EXPECT_NEAR(b.x(), 0.0, 1e-9);
  EXPECT_NEAR(b.y(), -200.0 * std::cos(M_PI / 6), 1e-9);
  EXPECT_NEAR(b.z(), 200.0 * std::sin(M_PI / 6), 1e-9);
  EXPECT_NEAR(coil_axis_L(0.0, 0.0).x(), 1.0, 1e-15);
}

TEST(CoilModel, ErrorsAreQueuedAndChangeNothing) {
  CoilModel m(coil_test_config());
  m.execute("CURR 1");
  EXPECT_EQ(m.execute("CURR 6;*OPC?"), "1");
  EXPECT_EQ(m.execute("CURR?"), "1.000000");  // refused: unchanged
  EXPECT_EQ(m.execute("SYST:ERR?"), "-222,\"Data out of range (6 A is beyond the limit 5 A)\"");
  m.execute("CURR abc");
  m.execute("OUTP maybe");
  m.execute("VOLT 3");
  m.execute("CURR");
  EXPECT_EQ(m.execute("SYST:ERR?"), "-104,\"Data type error\"");
  EXPECT_EQ(m.execute("SYST:ERR?"), "-224,\"Illegal parameter value\"");
  EXPECT_EQ(m.execute("SYST:ERR?"), "-113,\"Undefined header\"");
  EXPECT_EQ(m.execute("SYST:ERR?"), "-109,\"Missing parameter\"");
  EXPECT_EQ(m.execute("SYST:ERR?"), "0,\"No error\"");
  for (int i = 0; i < 20; ++i) m.execute("BOGUS");
  for (int i = 0; i < 15; ++i) EXPECT_EQ(m.execute("SYST:ERR?"), "-113,\"Undefined header\"");
  EXPECT_EQ(m.execute("SYST:ERR?"), "-350,\"Queue overflow\"");
  EXPECT_EQ(m.execute("SYST:ERR?"), "0,\"No error\"");
  m.execute("CURR 3;OUTP ON");
  m.execute("*RST");
  EXPECT_EQ(m.execute("CURR?;OUTP?"), "0.000000;0");
  m.execute("CURR MAX");
  EXPECT_EQ(m.execute("CURR?"), "5.000000");
}

TEST(CoilModel, TheReadBackHasTheSourcesResolution) {
  CoilConfig c = coil_test_config();
  c.time_constant_s = 0.0;
  CoilModel m(c);
  m.execute("CURR 1.23456;OUTP ON");
  m.advance_to(1.0);
  EXPECT_NEAR(m.current_a(), 1.23456, 1e-12);
  EXPECT_EQ(m.execute("MEAS:CURR?"), "1.234600");
}

}  // namespace
}  // namespace fogrig::sim
