#include "sim/sim_config.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

using fogrig::sim::parse_sim_config;
using fogrig::sim::SimConfig;
using fogrig::sim::SimConfigError;
using fogrig::sim::to_json;
using nlohmann::json;

namespace {

// The message of the SimConfigError that parsing j throws ("" if it does not throw).
std::string error_of(const json& j) {
  try {
    parse_sim_config(j);
  } catch (const SimConfigError& e) {
    return e.what();
  }
  return "";
}

// The example of architecture.md, "Simulation config".
json contract_example() {
  json gyro = json::parse(R"({"bias_dph": 0.8, "sf_ppm": 400, "asym_ppm": 15,
      "arw_deg_rth": 0.005, "bias_instability_dph": 0.02, "rrw_dph_rth": 0.002,
      "mag_dph_per_ut": 0.004, "mag_dir_deg": 30, "mag_axial_dph_per_ut": 0.0002,
      "thermal": {"preset": "batch1"}})");
  json j = json::parse(R"({
    "seed": 42,
    "site":     {"lat_deg": 50.0480, "lon_deg": 36.2833, "height_m": 150},
    "magnetic": {"model": "dipole", "pole_lat_deg": 78.5, "pole_lon_deg": -69.1,
                 "b0_nt": 31000, "shield_attenuation": 30},
    "imu": {"type": "space4", "rate_hz": 200,
      "misalignment_arcsec": {"d12": 0, "d13": 0, "d21": 0, "d23": 0,
                              "d31": 0, "d32": 0, "d42": 0, "d43": 0}},
    "turntable": {"axes": 2, "zero_azimuth_deg": 0,
                  "position_noise_arcsec": 1.0, "resolution_arcsec": 0.36,
                  "rate_stability_ppm": 5, "wobble_arcsec": 1.0,
                  "axis_nonorthogonality_arcsec": 2.0, "level_error_arcsec": [1.5, -1.0],
                  "max_rate_dps": 400, "max_acc_dps2": 100},
    "chamber":   {"air_time_constant_s": 300, "imu_time_constant_s": 900,
                  "ambient_c": 22, "min_c": -40, "max_c": 85}})");
  j["imu"]["gyros"] = json::array({gyro, gyro, gyro, gyro});
  return j;
}

}  // namespace

TEST(SimConfig, EmptyDocumentGivesTheDefaults) {
  const SimConfig c = parse_sim_config(json::object());
  EXPECT_EQ(to_json(c), to_json(SimConfig::defaults()));
  EXPECT_EQ(c.seed, 42u);
  EXPECT_DOUBLE_EQ(c.site.lat_deg, 50.0480);
  EXPECT_DOUBLE_EQ(c.imu.rate_hz, 200.0);
  EXPECT_EQ(c.turntable.port, 9888);
  // The default gyros are realistic and not copies of one another.
  for (int i = 0; i < 4; ++i) {
    const auto& e = c.imu.gyros[i].error;
    EXPECT_LE(std::abs(e.bias_dph), 1.0);
    EXPECT_GT(std::abs(e.sf_ppm), 100.0);
    EXPECT_NEAR(e.arw_deg_rth, 0.005, 0.0005);
    EXPECT_EQ(e.thermal.preset, "batch1");
    EXPECT_FALSE(e.thermal.terms.empty());
    for (int k = 0; k < i; ++k) EXPECT_NE(e.bias_dph, c.imu.gyros[k].error.bias_dph);
  }
}

TEST(SimConfig, ResolvedJsonHasEveryKeyAndRoundTrips) {
  json j = contract_example();
  j["imu"]["gyros"][3]["thermal"] = json::parse(R"({"coefficients": {"c10": 0.01, "c01": 0.3}})");
  j["imu"]["misalignment_arcsec"]["d42"] = 20.5;
  const json resolved = to_json(parse_sim_config(j));
  EXPECT_EQ(to_json(parse_sim_config(resolved)), resolved);
  EXPECT_TRUE(resolved["imu"]["gyros"][0].contains("quant_arcsec"));
  EXPECT_TRUE(resolved["imu"]["gyros"][0].contains("nonlin_ppm"));
  EXPECT_EQ(resolved["imu"]["gyros"][3]["thermal"]["preset"], "custom");
  EXPECT_DOUBLE_EQ(resolved["imu"]["gyros"][3]["thermal"]["coefficients"]["c01"].get<double>(), 0.3);
  EXPECT_FALSE(resolved["imu"]["gyros"][0]["thermal"]["coefficients"].empty());  // preset resolved
  EXPECT_DOUBLE_EQ(resolved["imu"]["misalignment_arcsec"]["d42"].get<double>(), 20.5);
  EXPECT_EQ(resolved["turntable"]["level_error_arcsec"], json::array({1.5, -1.0}));
}

TEST(SimConfig, ContractExampleParses) {
  const SimConfig c = parse_sim_config(contract_example());
  EXPECT_DOUBLE_EQ(c.imu.gyros[2].error.bias_dph, 0.8);
  EXPECT_DOUBLE_EQ(c.imu.gyros[2].error.mag_dir_deg, 30.0);
  EXPECT_DOUBLE_EQ(c.chamber.imu_time_constant_s, 900.0);
}

TEST(SimConfig, UnknownKeysAreNamedWithTheirPath) {
  json j = contract_example();
  j["imu"]["gyros"][2]["bias_dpx"] = 1.0;
  EXPECT_EQ(error_of(j), "imu.gyros[2].bias_dpx: unknown key");
  EXPECT_EQ(error_of(json{{"sead", 1}}), "sead: unknown key");
  EXPECT_EQ(error_of(json::parse(R"({"turntable": {"max_rate": 3}})")), "turntable.max_rate: unknown key");
  EXPECT_EQ(error_of(json::parse(R"({"imu": {"misalignment_arcsec": {"d14": 1}}})")),
            "imu.misalignment_arcsec.d14: unknown key");
  EXPECT_EQ(error_of(json::parse(R"({"imu": {"gyros": [{}, {}, {}, {"thermal": {"prest": "none"}}]}})")),
            "imu.gyros[3].thermal.prest: unknown key");
  EXPECT_EQ(
      error_of(json::parse(R"({"imu": {"gyros": [{}, {}, {}, {"thermal": {"coefficients": {"c40": 1}}}]}})"))
          .rfind("imu.gyros[3].thermal.coefficients.c40: unknown key", 0),
      0u);
}

TEST(SimConfig, WrongTypesAndRangesAreNamed) {
  auto starts = [](const std::string& msg, const std::string& prefix) { return msg.rfind(prefix, 0) == 0; };
  EXPECT_TRUE(
      starts(error_of(json::parse(R"({"imu": {"rate_hz": "200"}})")), "imu.rate_hz: must be a number"));
  EXPECT_TRUE(starts(error_of(json::parse(R"({"imu": {"rate_hz": 0}})")), "imu.rate_hz: 0 is out of range"));
  EXPECT_TRUE(
      starts(error_of(json::parse(R"({"site": {"lat_deg": 95}})")), "site.lat_deg: 95 is out of range"));
  EXPECT_TRUE(starts(error_of(json::parse(R"({"seed": -1})")), "seed: must be a non-negative integer"));
  EXPECT_TRUE(starts(error_of(json::parse(R"({"seed": 1.5})")), "seed: must be a non-negative integer"));
  EXPECT_TRUE(
      starts(error_of(json::parse(R"({"turntable": {"axes": 3}})")), "turntable.axes: 3 is out of range"));
  EXPECT_TRUE(
      starts(error_of(json::parse(R"({"turntable": {"port": 8.5}})")), "turntable.port: must be an integer"));
  EXPECT_TRUE(starts(error_of(json::parse(R"({"imu": {"type": "lv8"}})")),
                     "imu.type: 'lv8' is not one of: space4, lv6"));
  EXPECT_TRUE(starts(error_of(json::parse(R"({"imu": {"unit": "lv"}})")),
                     "imu.unit: 'lv' is not one of: space, launch-vehicle"));
  EXPECT_TRUE(
      starts(error_of(json::parse(R"({"imu": {"gyros": [{}, {}]}})")), "imu.gyros: must have 4 entries"));
  EXPECT_TRUE(starts(error_of(json::parse(R"({"imu": {"gyros": [{}, {}, {"arw_deg_rth": -1}, {}]}})")),
                     "imu.gyros[2].arw_deg_rth: -1 is out of range"));
  EXPECT_TRUE(starts(error_of(json::parse(R"({"imu": {"noise": 0}})")), "imu.noise: must be true or false"));
  EXPECT_TRUE(
      starts(error_of(json::parse(R"({"imu": {"gyros": [{}, {}, {}, {"thermal": {"preset": "hot"}}]}})")),
             "imu.gyros[3].thermal.preset: 'hot' is not one of"));
  EXPECT_TRUE(
      starts(error_of(json::parse(R"({"imu": {"gyros": [{"thermal": {"preset": "custom"}}, {}, {}, {}]}})")),
             "imu.gyros[0].thermal.preset: 'custom' needs"));
  EXPECT_TRUE(starts(error_of(json::parse(R"({"turntable": {"level_error_arcsec": [1, "x"]}})")),
                     "turntable.level_error_arcsec[1]: must be a number"));
  EXPECT_TRUE(starts(error_of(json::parse(R"({"chamber": {"min_c": 50, "max_c": 40}})")), "chamber.max_c:"));
  EXPECT_TRUE(starts(error_of(json::parse(R"({"site": 3})")), "site: must be an object"));
  EXPECT_TRUE(starts(error_of(json::parse("[1]")), "must be an object"));
  try {
    parse_sim_config(json::parse(R"({"magnetic": {"b0_nt": true}})"));
    FAIL();
  } catch (const SimConfigError& e) {
    EXPECT_EQ(e.path(), "magnetic.b0_nt");
  }
}

TEST(SimConfig, ThermalPresetsAndCoefficients) {
  const SimConfig c = parse_sim_config(json::parse(R"({"imu": {"gyros": [
      {"thermal": {"preset": "none"}}, {"thermal": {"preset": "batch2"}},
      {"thermal": {"preset": "batch1", "reference_temp_c": 20}},
      {"thermal": {"coefficients": {"c00": 0.1, "c21": 0.002}}}]}})"));
  EXPECT_TRUE(c.imu.gyros[0].error.thermal.terms.empty());
  EXPECT_DOUBLE_EQ(c.imu.gyros[0].error.thermal.drift_dph(40.0, 0.25), 0.0);
  for (const auto& t : c.imu.gyros[1].error.thermal.terms) EXPECT_GT(t.q, 0) << "batch2 has no pure T term";
  EXPECT_DOUBLE_EQ(c.imu.gyros[2].error.thermal.reference_temp_c, 20.0);
  EXPECT_NEAR(c.imu.gyros[3].error.thermal.drift_dph(27.0, 0.5), 0.1 + 0.002 * 4.0 * 0.5, 1e-12);
}

TEST(SimConfig, NoiseAndErrorsSwitchesZeroTheirTerms) {
  const SimConfig c = parse_sim_config(json::parse(R"({"imu": {"noise": false, "errors": false,
      "gyros": [{"bias_dph": 3, "arw_deg_rth": 0.1}, {}, {}, {}],
      "misalignment_arcsec": {"d12": 30}}})"));
  for (const auto& g : c.imu.gyros) {
    EXPECT_EQ(g.error.bias_dph, 0.0);
    EXPECT_EQ(g.error.sf_ppm, 0.0);
    EXPECT_EQ(g.error.mag_dph_per_ut, 0.0);
    EXPECT_TRUE(g.error.thermal.terms.empty());
    EXPECT_EQ(g.error.arw_deg_rth, 0.0);
    EXPECT_EQ(g.error.bias_instability_dph, 0.0);
    EXPECT_EQ(g.error.rrw_dph_rth, 0.0);
  }
  EXPECT_EQ(c.imu.misalignment_arcsec.d12, 0.0);
  const SimConfig only_noise_off = parse_sim_config(json::parse(R"({"imu": {"noise": false}})"));
  EXPECT_NE(only_noise_off.imu.gyros[0].error.bias_dph, 0.0);
  EXPECT_EQ(only_noise_off.imu.gyros[0].error.arw_deg_rth, 0.0);
}

TEST(SimConfig, FileErrorsNameTheFile) {
  try {
    fogrig::sim::load_sim_config_file("/nonexistent/sim.json");
    FAIL();
  } catch (const SimConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/sim.json"), std::string::npos);
  }
  const std::string path = std::string(FOGRIG_BINARY_DIR) + "/sim_config_test_bad.json";
  std::ofstream(path) << "{\"seed\": 4,";
  EXPECT_THROW(fogrig::sim::load_sim_config_file(path), SimConfigError);
  std::ofstream(path) << "{\"seed\": 4}";
  EXPECT_EQ(fogrig::sim::load_sim_config_file(path).seed, 4u);
}

// fuzz_sim_config: a sensor number beyond int was truncated (4294967297 became sensor 1).
TEST(SimConfig, BitFailSensorsAreCheckedBeforeNarrowing) {
  EXPECT_NE(error_of(json::parse(R"({"imu": {"bit_fail_sensors": [4294967297]}})"))
                .find("imu.bit_fail_sensors[0]: 4294967297 is not a sensor"),
            std::string::npos);
  EXPECT_NE(error_of(json::parse(R"({"imu": {"bit_fail_sensors": [18446744073709551615]}})")), "");
  EXPECT_EQ(parse_sim_config(json::parse(R"({"imu": {"bit_fail_sensors": [4]}})")).imu.bit_fail_sensors,
            std::vector<int>{4});
}

// The virtual rig's survey of ψ0: truth + N(0, survey_error_arcsec), drawn from the seed — the
// same seed gives the same survey, another seed another one, and σ = 0 the truth itself.
TEST(SimConfig, SurveyedZeroAzimuthIsTheTruthPlusASeededError) {
  EXPECT_DOUBLE_EQ(SimConfig::defaults().turntable.survey_error_arcsec, 10.0);
  EXPECT_TRUE(error_of(json::parse(R"({"turntable": {"survey_error_arcsec": -1}})"))
                  .rfind("turntable.survey_error_arcsec: -1 is out of range", 0) == 0);
  double sum2 = 0;
  const int n = 400;
  for (int seed = 1; seed <= n; ++seed) {
    const SimConfig c = parse_sim_config(
        {{"seed", static_cast<unsigned>(seed)}, {"turntable", {{"zero_azimuth_deg", 30.0}}}});
    const double e_arcsec = (c.surveyed_zero_azimuth_deg() - 30.0) * 3600.0;
    EXPECT_EQ(c.surveyed_zero_azimuth_deg(), parse_sim_config(to_json(c)).surveyed_zero_azimuth_deg());
    EXPECT_LT(std::abs(e_arcsec), 60.0);  // 6σ
    sum2 += e_arcsec * e_arcsec;
  }
  const double rms = std::sqrt(sum2 / n);
  EXPECT_NEAR(rms, 10.0, 1.0);  // σ of the draw (±3 SE of an RMS of 400)
  const SimConfig a = parse_sim_config({{"seed", 1u}}), b = parse_sim_config({{"seed", 2u}});
  EXPECT_NE(a.surveyed_zero_azimuth_deg(), b.surveyed_zero_azimuth_deg());
  const SimConfig exact =
      parse_sim_config({{"turntable", {{"zero_azimuth_deg", -12.5}, {"survey_error_arcsec", 0}}}});
  EXPECT_EQ(exact.surveyed_zero_azimuth_deg(), -12.5);
}

TEST(SimConfig, UnitsOverrideImuKeysAndGetTheirOwnSerialAndSeed) {
  const json j = json::parse(R"({"seed": 7,
    "imu": {"serial": "SN-1", "bias_turn_on_sigma_dph": 0.5,
            "gyros": [{"bias_dph": 0.1}, {}, {}, {}]},
    "units": [{"serial": "SN-2", "gyros": [{}, {}, {"sf_ppm": 2500}, {}]},
              {"part_number": "FOG-X", "noise": false, "seed": 99},
              {}]})");
  const SimConfig c = parse_sim_config(j);
  ASSERT_EQ(c.unit_count(), 4u);
  EXPECT_EQ(c.units[0].imu.serial, "SN-2");
  // Entry by entry: gyro 1 keeps imu's override, gyro 3 takes the unit's, the rest the defaults.
  EXPECT_DOUBLE_EQ(c.units[0].imu.gyros[0].error.bias_dph, 0.1);
  EXPECT_DOUBLE_EQ(c.units[0].imu.gyros[2].error.sf_ppm, 2500.0);
  EXPECT_DOUBLE_EQ(c.units[0].imu.gyros[1].error.sf_ppm, c.imu.gyros[1].error.sf_ppm);
  EXPECT_DOUBLE_EQ(c.units[0].imu.bias_turn_on_sigma_dph, 0.5);  // inherited
  EXPECT_DOUBLE_EQ(c.imu.gyros[2].error.sf_ppm, 310.0);          // the first unit untouched
  EXPECT_EQ(c.units[1].imu.part_number, "FOG-X");
  EXPECT_EQ(c.units[1].imu.serial, "SIM-0003");  // not the first unit's
  EXPECT_EQ(c.units[1].imu.gyros[0].error.arw_deg_rth, 0.0);
  EXPECT_EQ(c.units[1].seed, 99u);
  EXPECT_EQ(c.units[2].imu.serial, "SIM-0004");
  // Derived seeds: distinct per unit, from the top-level seed.
  EXPECT_NE(c.units[0].seed, c.seed);
  EXPECT_NE(c.units[0].seed, c.units[2].seed);
  EXPECT_EQ(parse_sim_config(j).units[2].seed, c.units[2].seed);
  // unit_config(k): a one-unit config of that unit, on the same fixture.
  const SimConfig u1 = c.unit_config(1);
  EXPECT_EQ(u1.imu.serial, "SN-2");
  EXPECT_EQ(u1.seed, c.units[0].seed);
  EXPECT_TRUE(u1.units.empty());
  EXPECT_EQ(c.unit_config(0).imu.serial, "SN-1");
  EXPECT_EQ(c.unit_config(0).seed, 7u);
  EXPECT_THROW(c.unit_config(4), std::out_of_range);
}

TEST(SimConfig, UnitsResolveInToJsonAndRoundTrip) {
  const json j = json::parse(R"({"units": [{"serial": "B-2", "gyros": [{}, {"bias_dph": 1.5}, {}, {}]}]})");
  const SimConfig c = parse_sim_config(j);
  const json resolved = to_json(c);
  ASSERT_EQ(resolved["units"].size(), 1u);
  const json& u = resolved["units"][0];
  EXPECT_EQ(u["serial"], "B-2");
  EXPECT_TRUE(u.contains("seed"));
  EXPECT_DOUBLE_EQ(u["gyros"][1]["bias_dph"].get<double>(), 1.5);
  EXPECT_FALSE(u["gyros"][0]["thermal"]["coefficients"].empty());  // every key resolved
  EXPECT_EQ(to_json(parse_sim_config(resolved)), resolved);
  EXPECT_TRUE(to_json(SimConfig::defaults())["units"].empty());
}

TEST(SimConfig, UnitErrorsNameTheirPath) {
  EXPECT_EQ(error_of(json::parse(R"({"units": [{}, {"gyros": [{}, {}, {"bias_dpx": 1}, {}]}]})")),
            "units[1].gyros[2].bias_dpx: unknown key");
  EXPECT_EQ(error_of(json::parse(R"({"units": [{"colour": "red"}]})")), "units[0].colour: unknown key");
  EXPECT_EQ(error_of(json::parse(R"({"units": {"serial": "X"}})")),
            "units: must be an array of unit objects, got an object");
  EXPECT_EQ(error_of(json::parse(R"({"units": [3]})")),
            "units[0]: must be an object (keys of imu to override), got a number");
  EXPECT_EQ(error_of(json::parse(R"({"units": [{"serial": "SIM-0001"}]})")),
            "units[0].serial: duplicate serial 'SIM-0001' (also imu.serial)");
  EXPECT_EQ(error_of(json::parse(R"({"units": [{"serial": "A"}, {"serial": "A"}]})")),
            "units[1].serial: duplicate serial 'A' (also units[0])");
  EXPECT_EQ(error_of(json::parse(R"({"units": [{"rate_hz": 100}]})")),
            "units[0].rate_hz: 100 Hz differs from imu.rate_hz (200 Hz): the units of a fixture share one "
            "clock");
  EXPECT_EQ(error_of(json::parse(R"({"units": [{"seed": -1}]})")).rfind("units[0].seed: ", 0), 0u);
  EXPECT_EQ(error_of(json::parse(R"({"units": [{"gyros": [{}, {}]}]})")),
            "units[0].gyros: must have 4 entries (gyros 1..4), got 2");
}
