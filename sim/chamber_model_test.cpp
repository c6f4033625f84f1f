#include "sim/chamber_model.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace fogrig::sim {
namespace {

ChamberModelParams params() {
  ChamberModelParams p;  // τ_air 300 s, τ_imu 900 s, ambient 22 °C, self-heating +3 °C
  return p;
}

TEST(ChamberModel, SmallStepFollowsWithTheAirTimeConstant) {
  ChamberModel m(params());
  m.set_set_point(23.0);  // initial slope 1/300 °C/s = 0.2 °C/min: below the power limits
  m.advance_to(300.0);
  EXPECT_NEAR(m.air_c(), 22.0 + (1.0 - std::exp(-1.0)), 1e-3);
  m.advance_to(900.0);
  EXPECT_NEAR(m.air_c(), 22.0 + (1.0 - std::exp(-3.0)), 1e-3);
  EXPECT_GT(m.heat_power_pct(), 0.0);
  EXPECT_EQ(m.cool_power_pct(), 0.0);
}

TEST(ChamberModel, LargeStepsArePowerLimited) {
  ChamberModel up(params());
  up.set_set_point(40.0);  // unlimited slope would be 3.6 °C/min > 3 °C/min heating
  up.advance_to(1.0);
  EXPECT_DOUBLE_EQ(up.heat_power_pct(), 100.0);
  up.advance_to(60.0);
  EXPECT_NEAR(up.air_c(), 25.0, 1e-9);  // exactly 3 °C in one minute at full power

  ChamberModel down(params());
  down.set_set_point(0.0);  // 4.4 °C/min wanted, 2 °C/min cooling available
  down.advance_to(120.0);
  EXPECT_NEAR(down.air_c(), 18.0, 1e-9);
  EXPECT_DOUBLE_EQ(down.cool_power_pct(), 100.0);
  EXPECT_EQ(down.heat_power_pct(), 0.0);
}

TEST(ChamberModel, ImuWarmsWithItsOwnTimeConstantToTheSelfHeatingOffset) {
  ChamberModel m(params());  // air stays at ambient; the IMU just powered on
  EXPECT_DOUBLE_EQ(m.imu_temp_c(), 22.0);
  EXPECT_NEAR(m.imu_temp_rate_c_per_s(), 3.0 / 900.0, 1e-12);
  m.advance_to(900.0);
  EXPECT_NEAR(m.imu_temp_c(), 22.0 + 3.0 * (1.0 - std::exp(-1.0)), 1e-4);
  EXPECT_NEAR(m.imu_temp_rate_c_per_s(), 3.0 * std::exp(-1.0) / 900.0, 1e-7);
  m.advance_to(20000.0);
  EXPECT_NEAR(m.imu_temp_c() - m.air_c(), 3.0, 1e-6);
  EXPECT_NEAR(m.imu_temp_rate_c_per_s(), 0.0, 1e-9);
}

// A ramp at ±0.25 °C/min from steady state, against the exact response of the two cascaded
// first-order lags (air τa behind the set point, IMU τi behind the air).
void check_ramp(double from_c, double to_c) {
  const double ta = 300.0, ti = 900.0, sh = 3.0;
  ChamberModel m(params());
  m.set_set_point(from_c);
  m.advance_to(30000.0);  // steady: air = from_c, IMU = from_c + 3
  ASSERT_NEAR(m.imu_temp_c(), from_c + sh, 1e-6);
  const double t0 = m.time_s();
  const double r = (to_c > from_c ? 0.25 : -0.25) / 60.0;  // °C/s
  m.set_ramp_rate(0.25);
  m.set_ramp_target(to_c);
  m.start();
  EXPECT_EQ(m.state(), ChamberProfileState::running);
  for (double t = 600.0; t < 7000.0; t += 600.0) {
    if (std::abs(r * t) > std::abs(to_c - from_c)) break;
    m.advance_to(t0 + t);
    const double air = from_c + r * (t - ta * (1.0 - std::exp(-t / ta)));
    const double imu =
        from_c + sh +
        r * (t - (ta + ti) + (ta * ta * std::exp(-t / ta) - ti * ti * std::exp(-t / ti)) / (ta - ti));
    const double imu_rate = r * (1.0 + (ti * std::exp(-t / ti) - ta * std::exp(-t / ta)) / (ta - ti));
    SCOPED_TRACE(t);
    EXPECT_NEAR(m.set_point_c(), from_c + r * t, 1e-9);
    EXPECT_NEAR(m.air_c(), air, 2e-4);
    EXPECT_NEAR(m.imu_temp_c(), imu, 2e-3);
    EXPECT_NEAR(m.imu_temp_rate_c_per_s(), imu_rate, 2e-7);
  }
  // Late in the ramp both follow at the ramp rate with lags r·τa and r·(τa + τi).
  const double t_late = std::abs((to_c - from_c) / r) - 60.0;
  m.advance_to(t0 + t_late);
  EXPECT_NEAR(m.set_point_c() - m.air_c(), r * ta, 1e-3);
  EXPECT_NEAR(m.air_c() + sh - m.imu_temp_c(), r * ti, 0.1);  // still 1 % short of steady
  EXPECT_NEAR(m.imu_temp_rate_c_per_s() / r, 1.0, 0.02);
  m.advance_to(t0 + t_late + 120.0);
  EXPECT_EQ(m.state(), ChamberProfileState::idle);
  EXPECT_DOUBLE_EQ(m.set_point_c(), to_c);
}

TEST(ChamberModel, RampUpAtQuarterDegreePerMinute) { check_ramp(10.0, 40.0); }
TEST(ChamberModel, RampDownAtQuarterDegreePerMinute) { check_ramp(40.0, 10.0); }

TEST(ChamberModel, PauseFreezesTheSetPointAndResumeContinues) {
  ChamberModel m(params());
  m.set_ramp_rate(0.5);
  m.set_ramp_target(32.0);  // 20 min at 0.5 °C/min
  m.start();
  m.advance_to(600.0);
  EXPECT_NEAR(m.set_point_c(), 27.0, 1e-9);
  m.pause();
  EXPECT_EQ(m.state(), ChamberProfileState::holding);
  m.advance_to(1200.0);
  EXPECT_NEAR(m.set_point_c(), 27.0, 1e-9);
  m.pause();  // no-op
  m.resume();
  EXPECT_EQ(m.state(), ChamberProfileState::running);
  m.advance_to(1800.0);
  EXPECT_NEAR(m.set_point_c(), 32.0, 1e-9);
  EXPECT_EQ(m.state(), ChamberProfileState::idle);
  EXPECT_THROW(m.pause(), ChamberCommandError);
  EXPECT_THROW(m.resume(), ChamberCommandError);
  m.terminate();  // always accepted
}

TEST(ChamberModel, TerminateStopsTheRampWhereItIs) {
  ChamberModel m(params());
  m.set_ramp_rate(1.0);
  m.set_ramp_target(40.0);
  m.start();
  m.advance_to(300.0);
  m.terminate();
  m.advance_to(900.0);
  EXPECT_EQ(m.state(), ChamberProfileState::idle);
  EXPECT_NEAR(m.set_point_c(), 27.0, 1e-9);
}

TEST(ChamberModel, LimitsRefuseAndChangeNothing) {
  ChamberModel m(params());
  EXPECT_THROW(m.set_set_point(85.1), ChamberCommandError);
  EXPECT_THROW(m.set_set_point(-40.1), ChamberCommandError);
  EXPECT_THROW(m.set_set_point(std::nan("")), ChamberCommandError);
  EXPECT_THROW(m.set_sp_range(-50.0, 50.0), ChamberCommandError);
  EXPECT_THROW(m.set_sp_range(30.0, 20.0), ChamberCommandError);
  EXPECT_THROW(m.set_ramp_rate(0.0), ChamberCommandError);
  EXPECT_THROW(m.set_ramp_rate(101.0), ChamberCommandError);
  EXPECT_DOUBLE_EQ(m.set_point_c(), 22.0);
  EXPECT_DOUBLE_EQ(m.sp_min_c(), -40.0);
  EXPECT_DOUBLE_EQ(m.sp_max_c(), 85.0);
  EXPECT_DOUBLE_EQ(m.ramp_rate_c_per_min(), 1.0);

  m.set_sp_range(0.0, 50.0);
  EXPECT_THROW(m.set_set_point(55.0), ChamberCommandError);
  EXPECT_THROW(m.set_ramp_target(-5.0), ChamberCommandError);
  m.set_set_point(45.0);
  m.set_sp_range(0.0, 40.0);  // narrowing clamps the set point
  EXPECT_DOUBLE_EQ(m.set_point_c(), 40.0);

  m.set_ramp_target(30.0);
  m.start();
  EXPECT_THROW(m.set_set_point(25.0), ChamberCommandError);  // busy with the profile
}

TEST(ChamberModel, AdvanceIsMonotonicAndStepSizeIndependent) {
  ChamberModel a(params()), b(params());
  a.set_set_point(35.0);
  b.set_set_point(35.0);
  a.advance_to(1000.0);
  for (double t = 0.01; t < 1000.0; t += 7.3) b.advance_to(t);
  b.advance_to(1000.0);
  b.advance_to(500.0);  // going back changes nothing
  EXPECT_DOUBLE_EQ(b.time_s(), 1000.0);
  EXPECT_NEAR(a.air_c(), b.air_c(), 1e-3);
  EXPECT_NEAR(a.imu_temp_c(), b.imu_temp_c(), 1e-3);
}

TEST(ChamberModel, BadParamsAreRefused) {
  ChamberModelParams p = params();
  p.air_time_constant_s = 0.0;
  EXPECT_THROW(ChamberModel{p}, std::invalid_argument);
  p = params();
  p.ambient_c = 90.0;
  EXPECT_THROW(ChamberModel{p}, std::invalid_argument);
}

}  // namespace
}  // namespace fogrig::sim
