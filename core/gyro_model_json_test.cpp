#include "core/gyro_model_json.hpp"

#include <gtest/gtest.h>

namespace fogrig::core {
namespace {

using nlohmann::json;

GyroErrorModel sample_model() {
  GyroErrorModel e;
  e.bias_dph = 0.8;
  e.sf_ppm = 400.0;
  e.asym_ppm = 15.0;
  e.nonlin_ppm = -3.0;
  e.arw_deg_rth = 0.005;
  e.bias_instability_dph = 0.02;
  e.rrw_dph_rth = 0.002;
  e.quant_arcsec = 0.1;
  e.mag_dph_per_ut = 0.004;
  e.mag_dir_deg = 30.0;
  e.mag_axial_dph_per_ut = 0.0002;
  e.thermal = ThermalModel::preset_model("batch1", 2);
  e.thermal.reference_temp_c = 20.0;
  return e;
}

TEST(GyroModelJson, RoundTrip) {
  const GyroErrorModel e = sample_model();
  const json j = to_json(e);
  EXPECT_EQ(j["thermal"]["preset"], "batch1");
  EXPECT_DOUBLE_EQ(j["thermal"]["coefficients"]["c11"].get<double>(), 0.008 * 1.2);
  GyroErrorModel back;
  ObjectReader r(j, "g");
  read_gyro_error_model(r, back, 0);
  r.finish();
  EXPECT_EQ(to_json(back), j);
  EXPECT_DOUBLE_EQ(back.thermal.drift_dph(31.0, 0.2), e.thermal.drift_dph(31.0, 0.2));
}

TEST(GyroModelJson, AbsentKeysKeepTheModelAndPresetsResolve) {
  GyroErrorModel e = sample_model();
  const json j = json::parse(R"({"bias_dph": -1, "thermal": {"preset": "batch2"}, "temp_offset_c": 0.1})");
  ObjectReader r(j, "imu.gyros[1]");
  read_gyro_error_model(r, e, 1);
  EXPECT_EQ(e.bias_dph, -1.0);
  EXPECT_EQ(e.sf_ppm, 400.0);
  EXPECT_EQ(e.thermal.preset, "batch2");
  EXPECT_EQ(e.thermal.terms.size(), ThermalModel::preset_model("batch2", 1).terms.size());
  EXPECT_EQ(e.thermal.reference_temp_c, 20.0) << "the reference stays unless given";
  EXPECT_THROW(r.finish(), JsonFieldError) << "temp_offset_c is the caller's key";
}

TEST(GyroModelJson, ErrorsNameTheKey) {
  auto error = [](const char* text) {
    GyroErrorModel e;
    const json j = json::parse(text);
    ObjectReader r(j, "imu.gyros[3]");
    try {
      read_gyro_error_model(r, e, 3);
      r.finish();
    } catch (const JsonFieldError& x) {
      return std::string(x.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error(R"({"arw_deg_rth": -1})"), "imu.gyros[3].arw_deg_rth: -1 is out of range [0, 10]");
  EXPECT_EQ(error(R"({"thermal": {"preset": "custom"}})"),
            "imu.gyros[3].thermal.preset: 'custom' needs \"coefficients\"");
  EXPECT_EQ(error(R"({"thermal": {"coefficients": {"c40": 1}}})")
                .rfind("imu.gyros[3].thermal.coefficients.c40: unknown key", 0),
            0u);
  EXPECT_EQ(error(R"({"thermal": {"coefficients": {"c01": "x"}}})"),
            "imu.gyros[3].thermal.coefficients.c01: must be a number, got a string");
  EXPECT_EQ(error(R"({"bias_dpx": 1})"), "imu.gyros[3].bias_dpx: unknown key");
  const auto terms = read_thermal_coefficients(json::parse(R"({"c00": 0.1, "c21": 2e3})"), "c", Range{}, 3);
  ASSERT_EQ(terms.size(), 2u);
  EXPECT_EQ(terms[1].p, 2);
  EXPECT_EQ(terms[1].q, 1);
  EXPECT_EQ(terms[1].coeff_dph, 2e3);
}

}  // namespace
}  // namespace fogrig::core
