#include "daq/compensation.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "core/units.hpp"
#include "daq/fog_frame.hpp"

namespace fogrig::daq {
namespace {

using core::Vec3;

struct Unit {
  std::vector<core::GyroErrorModel> gyros = std::vector<core::GyroErrorModel>(4);
  core::Misalignment mis;
  std::vector<Vec3> axes;
};

Unit random_unit(std::uint64_t seed, bool thermal) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ang(-60, 60), bias(-1, 1), sf(-500, 500), asym(-20, 20);
  Unit u;
  for (double* d :
       {&u.mis.d12, &u.mis.d13, &u.mis.d21, &u.mis.d23, &u.mis.d31, &u.mis.d32, &u.mis.d42, &u.mis.d43})
    *d = units::arcsec_to_rad(ang(rng));
  for (int j = 0; j < 4; ++j) {
    auto& g = u.gyros[static_cast<std::size_t>(j)];
    g.bias_dph = bias(rng);
    g.sf_ppm = sf(rng);
    g.asym_ppm = asym(rng);
    if (thermal) g.thermal = core::ThermalModel::preset_model("batch1", j);
    u.axes.push_back(core::sensitive_axis(j + 1, u.mis));
  }
  return u;
}

// The calibration a perfect ground calibration of `u` gives.
Calibration exact_calibration(const Unit& u) {
  Calibration c;
  c.axes.resize(4, 3);
  c.misalignment = u.mis;
  for (int j = 0; j < 4; ++j) {
    const auto& g = u.gyros[static_cast<std::size_t>(j)];
    GyroCalibration gc{"g" + std::to_string(j + 1), g.bias_dph, g.sf_ppm, g.asym_ppm, std::nullopt};
    if (!g.thermal.terms.empty()) gc.thermal = g.thermal;
    c.gyros.push_back(gc);
    c.axes.row(j) = u.axes[static_cast<std::size_t>(j)].transpose();
  }
  return c;
}

std::vector<double> outputs(const Unit& u, const Vec3& w, double temp, double grad) {
  std::vector<double> r;
  for (int j = 0; j < 4; ++j)
    r.push_back(core::gyro_output_rads(u.gyros[static_cast<std::size_t>(j)],
                                       u.axes[static_cast<std::size_t>(j)], Vec3::UnitX(), w, Vec3::Zero(),
                                       temp, grad));
  return r;
}

TEST(Compensation, RemovesBiasScaleFactorAsymmetryAndMisalignment) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const Unit u = random_unit(seed, false);
    Compensator comp(exact_calibration(u));
    std::mt19937_64 rng(seed + 100);
    std::uniform_real_distribution<double> rate(-10.0, 10.0);
    double worst = 0;
    for (int k = 0; k < 1000; ++k) {
      const Vec3 w = units::dps_to_rads(1.0) * Vec3(rate(rng), rate(rng), rate(rng));
      const CompensatedSample s = comp.apply(outputs(u, w, 25.0, 0.0), {});
      worst = std::max(worst, (s.omega_P - w).norm() / std::max(w.norm(), 1e-9));
      for (int j = 0; j < 4; ++j)
        EXPECT_NEAR(s.rate_rads[static_cast<std::size_t>(j)],
                    core::sensitive_axis(j + 1, core::Misalignment{}).dot(w), 1e-7 * w.norm() + 1e-12);
    }
    // Exact inversion, up to the sign choice of the asymmetry near zero rate: < 0.01 ppm.
    EXPECT_LT(worst, 1e-8) << seed;
    // Uncompensated, the same unit is off by hundreds of ppm and tens of arcseconds.
    const Vec3 w = units::dps_to_rads(10.0) * Vec3(1, 1, 1).normalized();
    const auto raw = outputs(u, w, 25.0, 0.0);
    double worst_raw = 0;
    for (int j = 0; j < 4; ++j)
      worst_raw = std::max(
          worst_raw,
          std::abs(raw[static_cast<std::size_t>(j)] - u.axes[static_cast<std::size_t>(j)].dot(w)) / w.norm());
    EXPECT_GT(worst_raw, 5e-5);
  }
}

TEST(Compensation, StaticEarthRateBiasResidualIsBelowAMillidegreePerHour) {
  const Unit u = random_unit(9, false);
  Compensator comp(exact_calibration(u));
  const Vec3 earth(units::dph_to_rads(9.67), 0.0, units::dph_to_rads(11.53));
  const CompensatedSample s = comp.apply(outputs(u, earth, 25.0, 0.0), {});
  for (int j = 0; j < 4; ++j)
    EXPECT_NEAR(units::rads_to_dph(s.rate_rads[static_cast<std::size_t>(j)]),
                units::rads_to_dph(core::sensitive_axis(j + 1, core::Misalignment{}).dot(earth)), 1e-3);
}

TEST(Compensation, ThermalDriftOnARampIsCompensatedOnceTheGradientWindowFills) {
  const Unit u = random_unit(4, true);
  const double rate_hz = 50.0;
  Compensator comp(exact_calibration(u), rate_hz, 30.0);
  const Vec3 earth(units::dph_to_rads(9.67), 0.0, units::dph_to_rads(11.53));
  double worst_after = 0, worst_raw = 0;
  const double grad = 0.25;  // °C/min
  for (int k = 0; k < static_cast<int>(rate_hz * 600); ++k) {
    const double t = k / rate_hz;
    const double temp = 15.0 + grad * t / 60.0;
    const auto raw = outputs(u, earth, temp, grad);
    const CompensatedSample s = comp.apply(raw, std::vector<double>(4, temp));
    if (t < 60.0) continue;
    EXPECT_NEAR(comp.gradient_c_per_min(0), grad, 1e-6);
    for (int j = 0; j < 4; ++j) {
      const double ideal = units::rads_to_dph(core::sensitive_axis(j + 1, core::Misalignment{}).dot(earth));
      worst_after = std::max(worst_after,
                             std::abs(units::rads_to_dph(s.rate_rads[static_cast<std::size_t>(j)]) - ideal));
      worst_raw = std::max(worst_raw, std::abs(units::rads_to_dph(raw[static_cast<std::size_t>(j)]) - ideal));
    }
  }
  EXPECT_GT(worst_raw, 0.5);     // bias ±1 °/h plus ≈ 0.1 °/h of gradient drift
  EXPECT_LT(worst_after, 1e-3);  // residual: °/h
}

TEST(Compensation, RawSamplesAndValidity) {
  const Unit u = random_unit(5, false);
  Calibration cal = exact_calibration(u);
  cal.validity.temp_min_c = 10.0;
  cal.validity.temp_max_c = 40.0;
  Compensator comp(cal);
  const Vec3 w(0.0, 0.0, units::dps_to_rads(5.0));
  const auto out = outputs(u, w, 25.0, 0.0);
  core::RawSample raw;
  raw.index = 77;
  for (int j = 0; j < 4; ++j) {
    raw.rate[static_cast<std::size_t>(j)] = rate_rads_to_counts(out[static_cast<std::size_t>(j)]);
    raw.temp[static_cast<std::size_t>(j)] = temp_c_to_counts(45.0);
  }
  const CompensatedSample s = comp.apply(raw);
  EXPECT_EQ(s.index, 77);
  EXPECT_FALSE(s.valid);  // 45 °C is outside 10…40 °C
  EXPECT_EQ(comp.out_of_validity(), 1u);
  // One LSB is 2⁻²¹ °/s ≈ 0.1 ppm of 5 °/s.
  EXPECT_NEAR(s.omega_P.z(), w.z(), units::dps_to_rads(kRateLsbDps));
}

TEST(Compensation, FileRoundTripAndErrorsNameTheField) {
  const Unit u = random_unit(6, true);
  Calibration cal = exact_calibration(u);
  cal.run = 12;
  const auto path =
      std::filesystem::temp_directory_path() / ("fogrig_cal_" + std::to_string(::getpid()) + ".json");
  cal.save(path.string());
  const Calibration back = Calibration::load(path.string());
  std::filesystem::remove(path);
  EXPECT_EQ(back.to_json(), cal.to_json());
  EXPECT_EQ(back.run, 12);
  ASSERT_TRUE(back.gyros[2].thermal);
  EXPECT_DOUBLE_EQ(back.gyros[2].thermal->drift_dph(30, 0.1), cal.gyros[2].thermal->drift_dph(30, 0.1));

  nlohmann::json j = cal.to_json();
  j["gyros"][1].erase("sf_ppm");
  try {
    Calibration::from_json(j);
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("gyros[1].sf_ppm"), std::string::npos) << e.what();
  }
  j = cal.to_json();
  j["axes"][3] = {0.0, 0.0, 2.0};
  EXPECT_THROW(Calibration::from_json(j), std::invalid_argument);
  j = cal.to_json();
  j["format"] = "other";
  EXPECT_THROW(Calibration::from_json(j), std::invalid_argument);
  EXPECT_THROW(Calibration::load("/nonexistent/cal.json"), std::invalid_argument);
}

}  // namespace
}  // namespace fogrig::daq
