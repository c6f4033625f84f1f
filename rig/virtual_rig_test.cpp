// The coupled virtual rig through the real drivers: rig::AcutrolTurntable over TCP moves the
// table, rig::WatlowChamber over Modbus TCP drives the chamber, the gyros are read from the IMU
// pty through the real frame decoder, and faults injected through the sim's control endpoint
// (sim::ControlClient) surface as typed rig errors.
#include "sim/virtual_rig.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>

#include "core/earth.hpp"
#include "core/units.hpp"
#include "rig/chamber_watlow.hpp"
#include "rig/coil_scpi.hpp"
#include "rig/rig_error.hpp"
#include "rig/turntable_acutrol.hpp"
#include "sim/control_client.hpp"
#include "sim/testing/imu_reader.hpp"

namespace fogrig::rig {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;
using sim::FixtureSetup;
namespace daq = fogrig::daq;

// The largest |counts − expected counts| seen by the physics tests, for the record.
std::int64_t g_max_residual_lsb = 0;
std::size_t g_frames_checked = 0;

// Noise and IMU errors off, a perfect table (no geometry, readback or rate errors).
json ideal_json(double lat_deg, double zero_azimuth_deg) {
  return {{"site", {{"lat_deg", lat_deg}}},
          {"imu", {{"noise", false}, {"errors", false}}},
          {"turntable",
           {{"zero_azimuth_deg", zero_azimuth_deg},
            {"position_noise_arcsec", 0},
            {"resolution_arcsec", 0},
            {"rate_stability_ppm", 0},
            {"wobble_arcsec", 0},
            {"axis_nonorthogonality_arcsec", 0},
            {"level_error_arcsec", {0, 0}}}}};
}

sim::VirtualRigOptions free_ports() {
  sim::VirtualRigOptions o;
  o.free_ports = true;
  return o;
}

// One rig with its drivers and a host reading the IMU.
struct Bench {
  explicit Bench(const json& config, sim::Speed speed = sim::Speed::maximum(), bool read_imu = true)
      : rig(sim::parse_sim_config(config), free_ports()),
        control("127.0.0.1", rig.endpoints()["control"]["port"].get<unsigned short>()) {
    rig.start(speed);
    if (read_imu) reader = std::make_unique<sim::testing::ImuReader>(rig.imu().device());
  }
  AcutrolOptions table_options(std::chrono::milliseconds timeout = 1000ms) const {
    AcutrolOptions o;
    o.endpoint.host = "127.0.0.1";
    o.endpoint.port = rig.endpoints()["turntable"]["port"].get<unsigned short>();
    o.request_timeout = timeout;
    return o;
  }
  WatlowOptions chamber_options(double timeout_s = 1.0) const {
    WatlowOptions o;
    o.port = rig.endpoints()["chamber"]["port"].get<int>();
    o.response_timeout_s = timeout_s;
    return o;
  }
  ScpiCoilOptions coil_options() const {
    ScpiCoilOptions o;
    o.endpoint.port = rig.endpoints()["coil"]["port"].get<unsigned short>();
    return o;
  }
  // Waits (polling, sim clock running) until the table's true axis 1 is exactly at rest.
  void wait_truth_at_rest(int axis = 1) {
    const auto end = std::chrono::steady_clock::now() + 20s;
    while (std::chrono::steady_clock::now() < end) {
      const auto t = rig.turntable().truth();
      if (t.rate_dps[static_cast<std::size_t>(axis - 1)] == 0.0) return;
      std::this_thread::sleep_for(1ms);
    }
    FAIL() << "axis " << axis << " never came exactly to rest";
  }
  // The next `count` frames produced from now on.
  std::vector<sim::testing::IndexedFrame> next_frames(std::size_t count) {
    return reader->frames_from(rig.samples_emitted(), count);
  }

  sim::VirtualRig rig;
  sim::ControlClient control;
  std::unique_ptr<sim::testing::ImuReader> reader;
};

WaitSettledOptions fast_wait() {
  WaitSettledOptions w;
  w.poll_interval = 2ms;
  w.wall_timeout = 20s;
  return w;
}

// The contract's setup attitudes (contracts.md, docs/methods/conventions.md) at azimuth ψ, level: the axis at
// ψ reads Ω_N cos ψ, the axis at ψ − 90° reads Ω_N sin ψ, the up axis Ω_U; gyro 4 (skew)
// −(ω_X + ω_Y + ω_Z)/√3.
std::array<double, 4> earth_projection(FixtureSetup setup, double lat_deg, double psi_deg) {
  const double lat = units::deg_to_rad(lat_deg), psi = units::deg_to_rad(psi_deg);
  const double at_psi = core::kEarthRateRadS * std::cos(lat) * std::cos(psi);
  const double at_psi_m90 = core::kEarthRateRadS * std::cos(lat) * std::sin(psi);
  const double up = core::kEarthRateRadS * std::sin(lat);
  double x = 0, y = 0, z = 0;
  switch (setup) {
    case FixtureSetup::z_up:
      x = at_psi, y = at_psi_m90, z = up;
      break;
    case FixtureSetup::x_up:
      x = up, y = at_psi, z = at_psi_m90;
      break;
    case FixtureSetup::y_up:
      x = at_psi_m90, y = up, z = at_psi;
      break;
  }
  return {x, y, z, -(x + y + z) / std::sqrt(3.0)};
}

const char* setup_name(FixtureSetup s) {
  return s == FixtureSetup::z_up ? "Z" : s == FixtureSetup::x_up ? "X" : "Y";
}

// --- physics -----------------------------------------------------------------------------------

TEST(VirtualRigPhysics, GyrosReadTheEarthRateProjectionForTheTablePositionToTheLsb) {
  struct Site {
    double lat_deg, zero_azimuth_deg;
  };
  for (const Site site : {Site{50.0480, 0.0}, Site{0.0, 30.0}, Site{-63.5, -75.0}}) {
    Bench b(ideal_json(site.lat_deg, site.zero_azimuth_deg));
    AcutrolTurntable table(b.table_options());
    for (FixtureSetup setup : {FixtureSetup::z_up, FixtureSetup::x_up, FixtureSetup::y_up}) {
      b.control.call({{"op", "mount"}, {"setup", setup_name(setup)}});
      for (double theta1 : {0.0, 90.0, -135.0, 217.5, 33.3}) {
        table.move_and_settle(1, theta1, fast_wait());
        b.wait_truth_at_rest();
        const double psi = sim::fixture_azimuth_deg(theta1, site.zero_azimuth_deg);
        const auto expected = earth_projection(setup, site.lat_deg, psi);
        const auto frames = b.next_frames(20);
        ASSERT_EQ(frames.size(), 20u);
        for (const auto& f : frames) {
          for (int g = 0; g < 4; ++g) {
            const std::int64_t d = std::int64_t{f.frame.rate[g]} - daq::rate_rads_to_counts(expected[g]);
            g_max_residual_lsb = std::max(g_max_residual_lsb, std::abs(d));
            EXPECT_EQ(d, 0) << "lat " << site.lat_deg << " psi0 " << site.zero_azimuth_deg << " setup "
                            << setup_name(setup) << " theta1 " << theta1 << " gyro " << g + 1;
          }
          ++g_frames_checked;
        }
        // The control endpoint reports the same azimuth.
        EXPECT_NEAR(b.control.call({{"op", "state"}})["azimuth_deg"].get<double>(), psi, 1e-9);
      }
    }
    EXPECT_EQ(b.reader->decoder_stats().crc_errors, 0u);
  }
  std::printf("[ physics ] %zu frames x 4 gyros, max |residual| = %lld LSB\n", g_frames_checked,
              static_cast<long long>(g_max_residual_lsb));
}

TEST(VirtualRigPhysics, RateModeAddsTheTableRateOnTheUpAxis) {
  const double lat_deg = 50.0480, rate_dps = 5.0;
  Bench b(ideal_json(lat_deg, 0.0));
  AcutrolTurntable table(b.table_options());
  const double omega_n = core::kEarthRateRadS * std::cos(units::deg_to_rad(lat_deg));
  const double omega_u = core::kEarthRateRadS * std::sin(units::deg_to_rad(lat_deg));
  const double lsb = units::dps_to_rads(daq::kRateLsbDps);
  for (FixtureSetup setup : {FixtureSetup::z_up, FixtureSetup::x_up, FixtureSetup::y_up}) {
    b.control.call({{"op", "mount"}, {"setup", setup_name(setup)}});
    table.set_mode(1, TableMode::rate);
    table.set_rate(1, rate_dps);
    table.wait_settled(1, fast_wait());
    // Let the follower converge well below an LSB (it approaches the demand exponentially).
    const auto skip = b.next_frames(600);
    ASSERT_EQ(skip.size(), 600u);
    const auto frames = b.next_frames(800);  // 4 s: 20° of table rotation
    ASSERT_EQ(frames.size(), 800u);
    const int up = setup == FixtureSetup::z_up ? 2 : setup == FixtureSetup::x_up ? 0 : 1;
    const int h1 = setup == FixtureSetup::z_up ? 0 : setup == FixtureSetup::x_up ? 1 : 2;  // at ψ
    const int h2 = setup == FixtureSetup::z_up ? 1 : setup == FixtureSetup::x_up ? 2 : 0;  // at ψ − 90°
    const std::int32_t up_counts = daq::rate_rads_to_counts(omega_u + units::deg_to_rad(rate_dps));
    double psi_first = 0, psi_last = 0, psi_prev = 0, unwrap = 0;
    for (std::size_t i = 0; i < frames.size(); ++i) {
      const auto& r = frames[i].frame.rate;
      EXPECT_EQ(r[up], up_counts) << setup_name(setup) << " frame " << i;
      const double a = daq::rate_counts_to_rads(r[h1]), c = daq::rate_counts_to_rads(r[h2]);
      EXPECT_NEAR(std::hypot(a, c), omega_n, 1.0 * lsb) << setup_name(setup);
      const double sum =
          daq::rate_counts_to_rads(r[0]) + daq::rate_counts_to_rads(r[1]) + daq::rate_counts_to_rads(r[2]);
      EXPECT_NEAR(daq::rate_counts_to_rads(r[3]), -sum / std::sqrt(3.0), 1.5 * lsb);
      double psi = std::atan2(c, a);
      if (i > 0) {
        while (psi + unwrap - psi_prev > M_PI) unwrap -= 2 * M_PI;
        while (psi + unwrap - psi_prev < -M_PI) unwrap += 2 * M_PI;
      }
      psi_prev = psi + unwrap;
      if (i == 0) psi_first = psi_prev;
      psi_last = psi_prev;
    }
    // ψ = ψ0 − θ1: a positive table rate turns the horizontal axes backwards in azimuth.
    const double span_s = static_cast<double>(frames.back().index - frames.front().index) / 200.0;
    EXPECT_NEAR(units::rad_to_deg(psi_last - psi_first) / span_s, -rate_dps, 0.01 * rate_dps)
        << setup_name(setup);
    table.set_rate(1, 0.0);
    table.wait_settled(1, fast_wait());
    table.set_mode(1, TableMode::position);
    b.wait_truth_at_rest();
  }
}

// The magnetic term alone (every other IMU error zero): fitting the shield divides it by the
// shield attenuation, in every setup (the field is projected into P through the fixture).
TEST(VirtualRigPhysics, ShieldDividesTheMagneticTerm) {
  json j = ideal_json(50.0480, 0.0);
  j["imu"]["errors"] = true;
  for (int g = 0; g < 4; ++g)
    j["imu"]["gyros"][g] = {
        {"bias_dph", 0}, {"sf_ppm", 0}, {"asym_ppm", 0}, {"thermal", {{"preset", "none"}}}};
  Bench b(j);
  AcutrolTurntable table(b.table_options());
  const sim::SimConfig& cfg = b.rig.config();
  const core::Vec3 field_ut = sim::model_field_L(cfg) * 1e6;
  ASSERT_GT(field_ut.norm(), 30.0);
  const double attenuation = cfg.magnetic.shield_attenuation;
  for (FixtureSetup setup : {FixtureSetup::z_up, FixtureSetup::x_up, FixtureSetup::y_up}) {
    b.control.call({{"op", "mount"}, {"setup", setup_name(setup)}});
    for (double theta1 : {0.0, 120.0}) {
      table.move_and_settle(1, theta1, fast_wait());
      b.wait_truth_at_rest();
      const double psi = sim::fixture_azimuth_deg(theta1, 0.0);
      const auto earth = earth_projection(setup, 50.0480, psi);
      const core::Vec3 b_P = sim::setup_attitude(setup, units::deg_to_rad(psi)).transpose() * field_ut;
      double largest_lsb = 0;  // the magnetic term is large enough for the test to mean something
      const double lsb = units::dps_to_rads(daq::kRateLsbDps);
      for (bool shield : {false, true}) {
        b.control.call({{"op", "shield"}, {"fitted", shield}});
        const auto frames = b.next_frames(10);
        ASSERT_EQ(frames.size(), 10u);
        for (int g = 1; g <= 4; ++g) {
          const core::GyroErrorModel e = cfg.gyro_error_model(g);
          const double mag_dph = (e.mag_dph_per_ut * b.rig.world().coil(g).dot(b_P) +
                                  e.mag_axial_dph_per_ut * b.rig.world().axis(g).dot(b_P)) /
                                 (shield ? attenuation : 1.0);
          if (!shield) largest_lsb = std::max(largest_lsb, std::abs(units::dph_to_rads(mag_dph)) / lsb);
          const std::int32_t want = daq::rate_rads_to_counts(earth[g - 1] + units::dph_to_rads(mag_dph));
          for (const auto& f : frames)
            EXPECT_LE(std::abs(f.frame.rate[g - 1] - want), 1)
                << setup_name(setup) << " theta1 " << theta1 << " shield " << shield << " gyro " << g;
        }
      }
      EXPECT_GT(largest_lsb, 30.0) << setup_name(setup) << " theta1 " << theta1;
    }
  }
}

// The Helmholtz coil's field, set through the SCPI driver, adds to the Earth's along the coil's
// axis in the lab and reaches every gyro through its sensitivity vector (s·u + s_ax·a); it turns
// with the table; the control endpoint's state shows the current.
TEST(VirtualRigPhysics, TheCoilsFieldReachesTheGyros) {
  json j = ideal_json(50.0480, 0.0);
  j["imu"]["errors"] = true;
  for (int g = 0; g < 4; ++g)
    j["imu"]["gyros"][g] = {{"bias_dph", 0},
                            {"sf_ppm", 0},
                            {"asym_ppm", 0},
                            {"mag_dph_per_ut", 0.004 + 0.001 * g},
                            {"mag_dir_deg", 40.0 * g},
                            {"mag_axial_dph_per_ut", 0.0005},
                            {"thermal", {{"preset", "none"}}}};
  j["coil"] = {{"ut_per_a", 250.0}, {"azimuth_deg", 30.0}, {"elevation_deg", 35.0}, {"time_constant_s", 0.0}};
  Bench b(j);
  AcutrolTurntable table(b.table_options());
  ScpiCoilSupply coil(b.coil_options());
  coil.set_current_a(4.0);
  coil.set_output(true);
  const sim::SimConfig& cfg = b.rig.config();
  const core::Vec3 earth_ut = sim::model_field_L(cfg) * 1e6;
  const core::Vec3 coil_ut = 1000.0 * core::lab_direction(units::deg_to_rad(30.0), units::deg_to_rad(35.0));
  double largest_dph = 0;  // the coil's part is large enough for the test to mean something
  for (double theta1 : {0.0, 90.0}) {
    table.move_and_settle(1, theta1, fast_wait());
    b.wait_truth_at_rest();
    std::this_thread::sleep_for(20ms);
    const double psi = sim::fixture_azimuth_deg(theta1, 0.0);
    const auto earth = earth_projection(FixtureSetup::z_up, 50.0480, psi);
    const core::Mat3 R_P_L = sim::setup_attitude(FixtureSetup::z_up, units::deg_to_rad(psi)).transpose();
    const auto frames = b.next_frames(10);
    ASSERT_EQ(frames.size(), 10u);
    for (int g = 1; g <= 4; ++g) {
      const core::GyroErrorModel e = cfg.gyro_error_model(g);
      auto mag = [&](const core::Vec3& b_ut) {
        const core::Vec3 b_P = R_P_L * b_ut;
        return e.mag_dph_per_ut * b.rig.world().coil(g).dot(b_P) +
               e.mag_axial_dph_per_ut * b.rig.world().axis(g).dot(b_P);
      };
      largest_dph = std::max(largest_dph, std::abs(mag(coil_ut)));
      const std::int32_t want =
          daq::rate_rads_to_counts(earth[g - 1] + units::dph_to_rads(mag(earth_ut + coil_ut)));
      for (const auto& f : frames)
        EXPECT_LE(std::abs(f.frame.rate[g - 1] - want), 1) << "theta1 " << theta1 << " gyro " << g;
    }
  }
  EXPECT_GT(largest_dph, 1.0);  // °/h: hundreds of LSBs
  const json st = b.control.call({{"op", "state"}});
  EXPECT_NEAR(st["coil"]["current_a"].get<double>(), 4.0, 1e-9);
  EXPECT_TRUE(st["coil"]["output"].get<bool>());
  EXPECT_TRUE(st["cables"]["coil"].get<bool>());
}

// A set point written through the Watlow driver heats the air; the IMU follows with its own lag;
// the gyros report that temperature and drift by the thermal model with T and dT/dt.
TEST(VirtualRigPhysics, ChamberSetPointMovesTheImuTemperatureWithTheLag) {
  json j = ideal_json(50.0480, 0.0);
  j["imu"]["rate_hz"] = 20.0;  // 1 h of sim time = 72 000 samples
  j["imu"]["errors"] = true;
  for (int g = 0; g < 4; ++g)
    j["imu"]["gyros"][g] = {{"bias_dph", 0},
                            {"sf_ppm", 0},
                            {"asym_ppm", 0},
                            {"mag_dph_per_ut", 0},
                            {"mag_axial_dph_per_ut", 0},
                            {"thermal", {{"preset", "batch1"}}}};
  Bench b(j, sim::Speed::maximum(), /*read_imu=*/false);  // no reader yet: the clock stands at 0
  WatlowChamber chamber(b.chamber_options());
  chamber.set_set_point_c(40.0);
  ASSERT_EQ(b.rig.samples_emitted(), 0);
  const sim::SimConfig& cfg = b.rig.config();
  sim::ChamberModelParams p = sim::ChamberModelParams::from_config(cfg.chamber);
  p.imu_starts_warm = true;
  sim::ChamberModel ref(p, 0.0);
  ref.set_set_point(40.0);

  EXPECT_DOUBLE_EQ(chamber.set_point_c(), 40.0);
  EXPECT_DOUBLE_EQ(chamber.air_temperature_c(), 22.0);
  b.reader = std::make_unique<sim::testing::ImuReader>(b.rig.imu().device());
  const auto earth = earth_projection(FixtureSetup::z_up, 50.0480, 0.0);
  double last_imu_c = -100;
  for (double t_s : {60.0, 600.0, 1800.0, 3600.0}) {
    const auto n = static_cast<std::int64_t>(std::llround(t_s * 20.0));
    const auto frames = b.reader->frames_from(n, 1, 60s);
    ASSERT_EQ(frames.size(), 1u) << "t " << t_s;
    ref.advance_to(static_cast<double>(n) / 20.0);
    const double imu_c = ref.imu_temp_c(), grad_c_per_min = ref.imu_temp_rate_c_per_s() * 60.0;
    for (int g = 0; g < 4; ++g) {
      const double tg = imu_c + cfg.imu.gyros[static_cast<std::size_t>(g)].temp_offset_c;
      EXPECT_NEAR(daq::temp_counts_to_c(frames[0].frame.temp[g]), tg, 0.01)
          << "t " << t_s << " gyro " << g + 1;
      const double drift =
          units::dph_to_rads(cfg.gyro_error_model(g + 1).thermal.drift_dph(tg, grad_c_per_min));
      EXPECT_NEAR(daq::rate_counts_to_rads(frames[0].frame.rate[g]), earth[g] + drift,
                  units::dps_to_rads(daq::kRateLsbDps) + std::abs(drift) * 1e-3)
          << "t " << t_s << " gyro " << g + 1;
    }
    // The lag: the IMU trails the air (+ its self-heating) and keeps rising.
    EXPECT_LT(imu_c, ref.air_c() + p.imu_self_heating_c - 0.05) << "t " << t_s;
    EXPECT_GT(imu_c, last_imu_c);
    last_imu_c = imu_c;
  }
  EXPECT_GT(last_imu_c, 30.0);  // after 1 h well on its way from 25 °C to 43 °C
}

// `mbpoll` (any Modbus client) drives the coupled chamber: its set point moves the IMU temperature.
TEST(VirtualRigPhysics, MbpollWritesTheSetPointOfTheCoupledChamber) {
  const char* mbpoll = "/usr/bin/mbpoll";
  if (::access(mbpoll, X_OK) != 0) GTEST_SKIP() << "mbpoll is not installed (apt-get install mbpoll)";
  json j = ideal_json(50.0480, 0.0);
  j["imu"]["rate_hz"] = 20.0;
  Bench b(j, sim::Speed::maximum(), /*read_imu=*/false);
  const std::string cmd = std::string(mbpoll) + " -m tcp -a 1 -o 2 -p " +
                          std::to_string(b.rig.endpoints()["chamber"]["port"].get<int>()) +
                          " -r 301 127.0.0.1 350 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[256];
  while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
  const int st = ::pclose(p);
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << out;
  EXPECT_DOUBLE_EQ(b.control.call({{"op", "state"}})["chamber"]["set_point_c"].get<double>(), 35.0);
  b.reader = std::make_unique<sim::testing::ImuReader>(b.rig.imu().device());
  const auto frames = b.reader->frames_from(20 * 1800, 1, 60s);  // 30 min
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_GT(daq::temp_counts_to_c(frames[0].frame.temp[0]), 25.0 + 2.0);
}

// --- control faults → typed errors -------------------------------------------------------------

// Paced at 50× real time: the clock runs without an IMU reader.
class VirtualRigFaults : public ::testing::Test {
 protected:
  VirtualRigFaults() : b(ideal_json(50.0480, 0.0), sim::Speed{false, 50.0}, false) {}
  Bench b;
};

TEST_F(VirtualRigFaults, TableFaultMidMoveIsADeviceErrorWithItsCodeUntilReset) {
  AcutrolTurntable table(b.table_options());
  b.control.call({{"op", "fault"},
                  {"device", "turntable"},
                  {"kind", "axis_fault"},
                  {"axis", 1},
                  {"code", 42},
                  {"after_s", 0.3}});
  table.set_mode(1, TableMode::position);
  table.move_to(1, 170.0);
  try {
    table.wait_settled(1, fast_wait());
    FAIL() << "the move settled";
  } catch (const DeviceError& e) {
    EXPECT_EQ(e.code(), 42) << e.what();
  }
  const double stopped_at = b.rig.turntable().truth().position_deg[0];
  EXPECT_GT(stopped_at, 1.0);    // it was moving
  EXPECT_LT(stopped_at, 169.0);  // and did not get there
  EXPECT_EQ(table.status(1).state, TableAxisState::fault);
  EXPECT_EQ(table.interlock(1), TableInterlock::fault);
  try {
    table.move_to(1, 10.0);
    FAIL() << "moved with a fault";
  } catch (const DeviceError& e) {
    EXPECT_EQ(e.code(), 7) << e.what();
  }
  // The operator closes the interlock only after the controller reset.
  EXPECT_THROW(b.control.call({{"op", "interlock"}, {"axis", 1}, {"open", false}}), std::runtime_error);
  table.reset_interlock(1);
  b.control.call({{"op", "interlock"}, {"axis", 1}, {"open", false}});
  table.move_and_settle(1, 10.0, fast_wait());
  EXPECT_NEAR(table.position_deg(1), 10.0, 2e-3);
}

TEST_F(VirtualRigFaults, InterlockOpenedAtTheRigRefusesMotion) {
  AcutrolTurntable table(b.table_options());
  b.control.call({{"op", "interlock"}, {"axis", 2}, {"open", true}});
  try {
    table.set_mode(2, TableMode::position);
    FAIL() << "accepted";
  } catch (const DeviceError& e) {
    EXPECT_EQ(e.code(), 6) << e.what();
  }
  EXPECT_EQ(table.status_byte() & 0x40, 0x40);
  b.control.call({{"op", "interlock"}, {"axis", 2}, {"open", false}});
  table.set_mode(2, TableMode::position);
  EXPECT_EQ(table.status_byte(), 0);
}

TEST_F(VirtualRigFaults, SlowRepliesAreDeviceTimeouts) {
  AcutrolTurntable table(b.table_options(150ms));
  WatlowChamber chamber(b.chamber_options(0.15));
  EXPECT_EQ(table.identify(), "fogrig,ACUTROL-emulator,2-axis,1.0");
  EXPECT_DOUBLE_EQ(chamber.set_point_c(), 22.0);
  b.control.call({{"op", "fault"}, {"device", "turntable"}, {"kind", "slow_replies"}, {"delay_s", 0.4}});
  b.control.call({{"op", "fault"}, {"device", "chamber"}, {"kind", "slow_replies"}, {"delay_s", 0.4}});
  EXPECT_THROW(table.identify(), DeviceTimeout);
  EXPECT_THROW(chamber.set_point_c(), DeviceTimeout);
  b.control.call({{"op", "fault"}, {"device", "turntable"}, {"kind", "clear"}});
  b.control.call({{"op", "fault"}, {"device", "chamber"}, {"kind", "clear"}});
  std::this_thread::sleep_for(500ms);  // the late replies go to connections already closed
  EXPECT_EQ(table.identify(), "fogrig,ACUTROL-emulator,2-axis,1.0");
  EXPECT_DOUBLE_EQ(chamber.set_point_c(), 22.0);
}

TEST_F(VirtualRigFaults, CablePullsAreDeviceLostUntilPluggedIn) {
  AcutrolTurntable table(b.table_options(300ms));
  WatlowChamber chamber(b.chamber_options(0.3));
  ScpiCoilOptions co = b.coil_options();
  co.request_timeout = 300ms;
  ScpiCoilSupply coil(co);
  table.identify();
  chamber.set_point_c();
  coil.identify();
  for (const char* d : {"turntable", "chamber", "coil"})
    b.control.call({{"op", "cable"}, {"device", d}, {"connected", false}});
  EXPECT_THROW(table.identify(), DeviceLost);
  EXPECT_THROW(table.identify(), DeviceLost);  // reconnecting goes nowhere either
  EXPECT_THROW(chamber.set_point_c(), DeviceLost);
  EXPECT_THROW(chamber.set_point_c(), DeviceLost);
  EXPECT_THROW(coil.measured_current_a(), DeviceLost);
  EXPECT_THROW(coil.measured_current_a(), DeviceLost);
  EXPECT_EQ(b.control.call({{"op", "state"}})["cables"],
            (json{{"imu", true}, {"turntable", false}, {"chamber", false}, {"coil", false}}));
  for (const char* d : {"turntable", "chamber", "coil"})
    b.control.call({{"op", "cable"}, {"device", d}, {"connected", true}});
  EXPECT_EQ(table.identify(), "fogrig,ACUTROL-emulator,2-axis,1.0");
  EXPECT_DOUBLE_EQ(chamber.set_point_c(), 22.0);
  EXPECT_DOUBLE_EQ(coil.measured_current_a(), 0.0);
}

TEST_F(VirtualRigFaults, ACoilSourceThatHangsTimesOutAndItsPowerCycleSwitchesItOff) {
  ScpiCoilOptions co = b.coil_options();
  co.request_timeout = 200ms;
  ScpiCoilSupply coil(co);
  coil.set_current_a(2.0);
  coil.set_output(true);
  b.control.call({{"op", "fault"}, {"device", "coil"}, {"kind", "slow_replies"}, {"delay_s", 0.5}});
  EXPECT_THROW(coil.measured_current_a(), DeviceTimeout);
  b.control.call({{"op", "fault"}, {"device", "coil"}, {"kind", "clear"}});
  std::this_thread::sleep_for(600ms);  // the late reply lands on the closed link
  EXPECT_TRUE(coil.output());
  b.control.call({{"op", "power_cycle"}, {"device", "coil"}});
  EXPECT_THROW(coil.output(), DeviceLost);  // the power cycle dropped the connection
  EXPECT_FALSE(coil.output());              // reconnected: the power-on state
  EXPECT_DOUBLE_EQ(coil.set_point_a(), 0.0);
}

TEST_F(VirtualRigFaults, ChamberCommunicationLossAndNoReply) {
  WatlowChamber chamber(b.chamber_options(0.2));
  chamber.set_set_point_c(30.0);
  b.control.call({{"op", "fault"}, {"device", "chamber"}, {"kind", "comm_loss"}});
  EXPECT_THROW(chamber.set_point_c(), DeviceLost);
  b.control.call({{"op", "fault"}, {"device", "chamber"}, {"kind", "no_reply"}});
  EXPECT_THROW(chamber.set_point_c(), DeviceTimeout);
  b.control.call({{"op", "fault"}, {"device", "chamber"}, {"kind", "clear"}});
  EXPECT_DOUBLE_EQ(chamber.set_point_c(), 30.0);  // the chamber kept its state
  EXPECT_EQ(chamber.status()["link"]["timeouts"], 1);
}

TEST_F(VirtualRigFaults, PowerCycleDropsTheLinkAndResetsTheController) {
  AcutrolTurntable table(b.table_options());
  WatlowChamber chamber(b.chamber_options());
  table.set_mode(1, TableMode::position);
  table.set_rate_limit(TableMode::position, 1, 20.0);
  chamber.start_ramp(30.0, 1.0);
  b.control.call({{"op", "power_cycle"}, {"device", "turntable"}});
  b.control.call({{"op", "power_cycle"}, {"device", "chamber"}});
  EXPECT_THROW(table.identify(), DeviceLost);  // the connection it had is gone
  EXPECT_EQ(table.mode(1), TableMode::off);    // reconnected: power-on state
  EXPECT_THROW(chamber.profile_state(), DeviceLost);
  EXPECT_EQ(chamber.profile_state(), ChamberProfileState::idle);
}

}  // namespace
}  // namespace fogrig::rig
