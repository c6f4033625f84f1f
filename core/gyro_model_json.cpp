#include "core/gyro_model_json.hpp"

#include <fmt/format.h>

#include <cctype>

namespace fogrig::core {

using nlohmann::json;

json thermal_coefficients_json(const std::vector<ThermalTerm>& terms) {
  json c = json::object();
  for (const auto& t : terms) c[fmt::format("c{}{}", t.p, t.q)] = t.coeff_dph;
  return c;
}

json to_json(const ThermalModel& m) {
  return {{"preset", m.preset},
          {"reference_temp_c", m.reference_temp_c},
          {"coefficients", thermal_coefficients_json(m.terms)}};
}

json to_json(const GyroErrorModel& e) {
  return {{"bias_dph", e.bias_dph},
          {"sf_ppm", e.sf_ppm},
          {"asym_ppm", e.asym_ppm},
          {"nonlin_ppm", e.nonlin_ppm},
          {"arw_deg_rth", e.arw_deg_rth},
          {"bias_instability_dph", e.bias_instability_dph},
          {"rrw_dph_rth", e.rrw_dph_rth},
          {"quant_arcsec", e.quant_arcsec},
          {"mag_dph_per_ut", e.mag_dph_per_ut},
          {"mag_dir_deg", e.mag_dir_deg},
          {"mag_axial_dph_per_ut", e.mag_axial_dph_per_ut},
          {"thermal", to_json(e.thermal)}};
}

std::vector<ThermalTerm> read_thermal_coefficients(const json& j, const std::string& path, Range r,
                                                   int max_degree) {
  ObjectReader cr(j, path);
  std::vector<ThermalTerm> terms;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    const bool shape = k.size() == 3 && k[0] == 'c' && std::isdigit(static_cast<unsigned char>(k[1])) &&
                       std::isdigit(static_cast<unsigned char>(k[2]));
    if (!shape || (k[1] - '0') + (k[2] - '0') > max_degree) {
      const std::string bound = max_degree < 18 ? fmt::format(" with p + q <= {}", max_degree) : "";
      throw JsonFieldError(JsonFieldError::Kind::unknown_key, cr.path_of(k),
                           "unknown key (coefficients are c<p><q>" + bound + ", e.g. c10, c01, c11)");
    }
    double v = 0.0;
    cr.get(k, v, r);
    terms.push_back({k[1] - '0', k[2] - '0', v});
  }
  return terms;
}

ThermalModel read_thermal_model(const json& j, const std::string& path, int gyro_index,
                                ThermalModel current) {
  ObjectReader r(j, path);
  std::string preset = r.has("coefficients") ? "custom" : current.preset;
  r.get("preset", preset, {"none", "batch1", "batch2", "custom"});
  ThermalModel m;
  if (const json* c = r.child("coefficients")) {
    m.terms = read_thermal_coefficients(*c, r.path_of("coefficients"), Range{-1e3, 1e3}, 3);
    m.preset = preset;
  } else if (preset == "custom") {
    r.fail("preset", "'custom' needs \"coefficients\"");
  } else if (r.has("preset")) {
    m = ThermalModel::preset_model(preset, gyro_index);
  } else {
    m = current;
  }
  m.reference_temp_c = current.reference_temp_c;
  r.get("reference_temp_c", m.reference_temp_c, Range{-100.0, 200.0});
  r.finish();
  return m;
}

void read_gyro_error_model(ObjectReader& r, GyroErrorModel& e, int gyro_index) {
  r.get("bias_dph", e.bias_dph, Range{-3600.0, 3600.0});
  r.get("sf_ppm", e.sf_ppm, Range{-1e5, 1e5});
  r.get("asym_ppm", e.asym_ppm, Range{-1e5, 1e5});
  r.get("nonlin_ppm", e.nonlin_ppm, Range{-1e5, 1e5});
  r.get("arw_deg_rth", e.arw_deg_rth, Range{0.0, 10.0});
  r.get("bias_instability_dph", e.bias_instability_dph, Range{0.0, 100.0});
  r.get("rrw_dph_rth", e.rrw_dph_rth, Range{0.0, 100.0});
  r.get("quant_arcsec", e.quant_arcsec, Range{0.0, 100.0});
  r.get("mag_dph_per_ut", e.mag_dph_per_ut, Range{-10.0, 10.0});
  r.get("mag_dir_deg", e.mag_dir_deg, Range{-360.0, 360.0});
  r.get("mag_axial_dph_per_ut", e.mag_axial_dph_per_ut, Range{-10.0, 10.0});
  if (const json* t = r.child("thermal"))
    e.thermal = read_thermal_model(*t, r.path_of("thermal"), gyro_index, e.thermal);
}

}  // namespace fogrig::core
