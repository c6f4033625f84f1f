// The gyro error model (core/gyro_model.hpp) as JSON: the keys of one gyro of the sim config
// (docs/sim-config.md, imu.gyros[i]) — written with each simulated run as its truth, and read
// back by the sim config and by whoever needs the model of a stored run.
//
//   {"bias_dph", "sf_ppm", "asym_ppm", "nonlin_ppm", "arw_deg_rth", "bias_instability_dph",
//    "rrw_dph_rth", "quant_arcsec", "mag_dph_per_ut", "mag_dir_deg", "mag_axial_dph_per_ut",
//    "thermal": {"preset", "reference_temp_c", "coefficients": {"c<p><q>": °/h per °C^p (°C/min)^q}}}
//
// Units are the model's (°/h, ppm, ″, …). full_scale_dps is not a key (the unit's range is).
// Reading is strict (core/json_reader.hpp): types and ranges checked, errors JsonFieldError
// naming the key's path.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/gyro_model.hpp"
#include "core/json_reader.hpp"

namespace fogrig::core {

// Every key of the model (thermal included).
nlohmann::json to_json(const GyroErrorModel& e);
// {"preset", "reference_temp_c", "coefficients"}.
nlohmann::json to_json(const ThermalModel& m);
// {"c<p><q>": coeff_dph, ...} of the terms.
nlohmann::json thermal_coefficients_json(const std::vector<ThermalTerm>& terms);

// Reads the model's keys from r into e; absent keys keep e's values. "thermal" is read with
// read_thermal_model(…, gyro_index, e.thermal). The caller reads its own keys and calls finish().
void read_gyro_error_model(ObjectReader& r, GyroErrorModel& e, int gyro_index);

// A "thermal" object: "preset" (none | batch1 | batch2 | custom; presets for gyro_index 0..3),
// "coefficients" (then the preset is "custom" unless named), "reference_temp_c". Keys absent
// keep `current`'s values; a preset named without coefficients replaces the terms.
ThermalModel read_thermal_model(const nlohmann::json& j, const std::string& path, int gyro_index,
                                ThermalModel current);

// The terms of a "coefficients" object: keys c<p><q> (digits, p + q <= max_degree; 18 = any
// two digits), values in r.
std::vector<ThermalTerm> read_thermal_coefficients(const nlohmann::json& j, const std::string& path, Range r,
                                                   int max_degree);

}  // namespace fogrig::core
