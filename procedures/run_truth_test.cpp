// The truth of a simulated run read back from the sim config stored with it: the sim's own
// resolved config gives back the sim's models (every gyro key, the thermal terms, the
// misalignment, site, field and ψ0), the truth of a batch's unit is that unit's, a stored config
// with a wrong value names its path, and a real rig's run has none.
#include "procedures/run_truth.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "core/units.hpp"
#include "sim/sim_config.hpp"

namespace fogrig::procedures {
namespace {

using nlohmann::json;

// A config whose every truth key differs from the defaults, resolved by the sim.
sim::SimConfig busy_config() {
  return sim::parse_sim_config(json::parse(R"({
    "site": {"lat_deg": 45.5, "lon_deg": 12.25, "height_m": 310},
    "magnetic": {"pole_lat_deg": 80.1, "pole_lon_deg": -72.0, "b0_nt": 30500, "shield_attenuation": 55},
    "turntable": {"zero_azimuth_deg": 12.5},
    "imu": {"serial": "SN-A", "rate_hz": 400, "range_dps": 20,
            "misalignment_arcsec": {"d12": 11, "d13": -7, "d21": 5, "d23": 3, "d31": -2, "d32": 9, "d42": 30, "d43": -25},
            "gyros": [{"bias_dph": 0.05, "sf_ppm": 120, "asym_ppm": 8, "nonlin_ppm": 3, "arw_deg_rth": 0.004,
                       "bias_instability_dph": 0.002, "rrw_dph_rth": 0.01, "quant_arcsec": 0.2,
                       "mag_dph_per_ut": 0.001, "mag_dir_deg": 40, "mag_axial_dph_per_ut": 0.0004,
                       "thermal": {"preset": "custom", "reference_temp_c": 22, "coefficients": {"c10": 0.002, "c01": 0.05}}},
                      {"bias_dph": -0.03, "thermal": {"preset": "batch2"}}, {"sf_ppm": -40}, {"mag_dir_deg": 90}]},
    "units": [{"serial": "SN-B", "gyros": [{"bias_dph": 0.7}, {}, {}, {}]}]
  })"));
}

void expect_same_gyro(const core::GyroErrorModel& got, const core::GyroErrorModel& want, int g) {
  SCOPED_TRACE("gyro " + std::to_string(g));
  EXPECT_DOUBLE_EQ(got.bias_dph, want.bias_dph);
  EXPECT_DOUBLE_EQ(got.sf_ppm, want.sf_ppm);
  EXPECT_DOUBLE_EQ(got.asym_ppm, want.asym_ppm);
  EXPECT_DOUBLE_EQ(got.nonlin_ppm, want.nonlin_ppm);
  EXPECT_DOUBLE_EQ(got.full_scale_dps, want.full_scale_dps);
  EXPECT_DOUBLE_EQ(got.arw_deg_rth, want.arw_deg_rth);
  EXPECT_DOUBLE_EQ(got.bias_instability_dph, want.bias_instability_dph);
  EXPECT_DOUBLE_EQ(got.rrw_dph_rth, want.rrw_dph_rth);
  EXPECT_DOUBLE_EQ(got.quant_arcsec, want.quant_arcsec);
  EXPECT_DOUBLE_EQ(got.mag_dph_per_ut, want.mag_dph_per_ut);
  EXPECT_DOUBLE_EQ(got.mag_dir_deg, want.mag_dir_deg);
  EXPECT_DOUBLE_EQ(got.mag_axial_dph_per_ut, want.mag_axial_dph_per_ut);
  EXPECT_EQ(got.thermal.preset, want.thermal.preset);
  EXPECT_DOUBLE_EQ(got.thermal.reference_temp_c, want.thermal.reference_temp_c);
  // The same drift everywhere (the terms may sum in another order).
  for (const double t : {-10.0, 25.0, 60.0})
    for (const double gr : {-0.25, 0.0, 0.25})
      EXPECT_NEAR(got.thermal.drift_dph(t, gr), want.thermal.drift_dph(t, gr), 1e-12);
}

TEST(RunTruth, TheSimsResolvedConfigGivesBackTheSimsModels) {
  const auto sc = busy_config();
  const RunTruth t = parse_run_truth(sim::to_json(sc));
  ASSERT_EQ(t.gyros.size(), 4u);
  for (int g = 1; g <= 4; ++g) expect_same_gyro(t.gyros[g - 1], sc.gyro_error_model(g), g);
  EXPECT_EQ(t.gyros[1].thermal.preset, "batch2");
  EXPECT_DOUBLE_EQ(t.rate_hz, 400.0);
  EXPECT_DOUBLE_EQ(t.site.lat_rad, sc.site_si().lat_rad);
  EXPECT_DOUBLE_EQ(t.site.lon_rad, sc.site_si().lon_rad);
  EXPECT_DOUBLE_EQ(t.site.height_m, 310.0);
  EXPECT_DOUBLE_EQ(t.dipole.b0_tesla, units::nt_to_tesla(30500.0));
  EXPECT_DOUBLE_EQ(t.shield_attenuation, 55.0);
  EXPECT_TRUE(t.magnetic_field);
  EXPECT_DOUBLE_EQ(t.zero_azimuth_deg, 12.5);
  EXPECT_DOUBLE_EQ(t.angle_arcsec("d42"), 30.0);
  EXPECT_DOUBLE_EQ(t.angle_arcsec("d13"), -7.0);
  EXPECT_THROW(t.angle_arcsec("d44"), std::invalid_argument);
}

TEST(RunTruth, ABatchsUnitIsReadAsItsOwnAndARealRigHasNone) {
  storage::RunRecord run;
  run.sim_config = sim::to_json(busy_config());
  const auto a = run_truth(run, 0);
  const auto b = run_truth(run, 1);
  const auto by_serial = run_truth(run, 0, "SN-B");  // the serial wins over the place
  ASSERT_TRUE(a && b && by_serial);
  EXPECT_DOUBLE_EQ(a->gyros[0].bias_dph, 0.05);
  EXPECT_DOUBLE_EQ(b->gyros[0].bias_dph, 0.7);
  EXPECT_DOUBLE_EQ(by_serial->gyros[0].bias_dph, 0.7);
  try {
    run_truth(run, 2);
    FAIL() << "stream 2 has no unit";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("stream 2 has no unit"), std::string::npos) << e.what();
  }
  storage::RunRecord real;
  real.sim_config = json();
  EXPECT_FALSE(run_truth(real).has_value());
  // A real rig's site is its config's, never the sim's.
  real.rig_config = {{"site", {{"lat_deg", 10.0}, {"lon_deg", 20.0}, {"height_m", 5.0}}}};
  EXPECT_DOUBLE_EQ(run_site(real).lat_rad, units::deg_to_rad(10.0));
  real.rig_config["site"]["lat_deg"] = "north";
  EXPECT_THROW(run_site(real), std::invalid_argument);
}

TEST(RunTruth, AWrongStoredValueNamesItsPath) {
  const auto message = [](const json& sc) {
    try {
      parse_run_truth(sc);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  json sc = sim::to_json(busy_config());
  sc["imu"]["gyros"][1]["sf_ppm"] = "large";
  EXPECT_EQ(message(sc).rfind("sim config: imu.gyros[1].sf_ppm: ", 0), 0u) << message(sc);
  sc = sim::to_json(busy_config());
  sc["imu"]["gyros"][0]["thermal"]["coefficients"] = {{"x10", 1.0}};
  EXPECT_NE(message(sc).find("imu.gyros[0].thermal.coefficients"), std::string::npos) << message(sc);
  sc = sim::to_json(busy_config());
  sc["site"]["lat_deg"] = 95.0;
  EXPECT_NE(message(sc).find("site.lat_deg"), std::string::npos) << message(sc);
  sc = sim::to_json(busy_config());
  sc["imu"]["gyros"] = {{"bias_dph", 1.0}};
  EXPECT_NE(message(sc).find("imu.gyros: "), std::string::npos) << message(sc);
  EXPECT_EQ(message(json::array()), "sim config: not a JSON object");
}

}  // namespace
}  // namespace fogrig::procedures
