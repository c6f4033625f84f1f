#include "procedures/run_truth.hpp"

#include <cctype>
#include <stdexcept>

#include "core/units.hpp"

namespace fogrig::procedures {

using nlohmann::json;

namespace {

// The value at `key` of object `j` (path for messages), or `fallback` when absent.
double truth_number(const json& j, const char* key, const std::string& path, double fallback) {
  if (!j.is_object() || !j.contains(key) || j.at(key).is_null()) return fallback;
  if (!j.at(key).is_number()) throw std::invalid_argument("sim config: " + path + key + " is not a number");
  return j.at(key).get<double>();
}

const json& child(const json& j, const char* key) {
  static const json empty = json::object();
  if (!j.is_object() || !j.contains(key)) return empty;
  return j.at(key);
}

core::Site site_from(const json& s, const std::string& path) {
  const core::Site k = core::kharkiv_site();
  return core::Site{units::deg_to_rad(truth_number(s, "lat_deg", path, units::rad_to_deg(k.lat_rad))),
                    units::deg_to_rad(truth_number(s, "lon_deg", path, units::rad_to_deg(k.lon_rad))),
                    truth_number(s, "height_m", path, k.height_m)};
}

core::ThermalModel thermal_from(const json& t, const std::string& path, int index) {
  core::ThermalModel m;
  if (!t.is_object()) return m;
  m.reference_temp_c = truth_number(t, "reference_temp_c", path, 25.0);
  std::string preset =
      t.contains("preset") && t["preset"].is_string() ? t["preset"].get<std::string>() : "none";
  const json& c = child(t, "coefficients");
  if (c.is_object() && !c.empty()) {
    for (auto it = c.begin(); it != c.end(); ++it) {
      const std::string& k = it.key();
      if (k.size() != 3 || k[0] != 'c' || !std::isdigit(static_cast<unsigned char>(k[1])) ||
          !std::isdigit(static_cast<unsigned char>(k[2])))
        throw std::invalid_argument("sim config: " + path + "coefficients." + k + " is not a c<p><q> key");
      if (!it->is_number())
        throw std::invalid_argument("sim config: " + path + "coefficients." + k + " is not a number");
      m.terms.push_back({k[1] - '0', k[2] - '0', it->get<double>()});
    }
    m.preset = preset;
  } else if (preset != "none" && preset != "custom") {
    const double ref = m.reference_temp_c;
    m = core::ThermalModel::preset_model(preset, index);
    m.reference_temp_c = ref;
  }
  return m;
}

}  // namespace

core::Vec3 RunTruth::field_L_tesla() const {
  if (!magnetic_field) return core::Vec3::Zero();
  return core::dipole_field_L(dipole, site);
}

double RunTruth::static_error_dph(int g, const core::Vec3& field_P, double temp_c, double grad) const {
  const auto& e = gyros.at(static_cast<std::size_t>(g - 1));
  const core::Vec3 a = core::sensitive_axis(g, misalignment);
  const core::Vec3 u = core::coil_direction(g, a, e.mag_dir_deg);
  return units::rads_to_dph(core::gyro_output_rads(e, a, u, core::Vec3::Zero(), field_P, temp_c, grad));
}

double RunTruth::angle_arcsec(const std::string& n) const {
  const core::Misalignment& m = misalignment;
  double v = 0;
  if (n == "d12")
    v = m.d12;
  else if (n == "d13")
    v = m.d13;
  else if (n == "d21")
    v = m.d21;
  else if (n == "d23")
    v = m.d23;
  else if (n == "d31")
    v = m.d31;
  else if (n == "d32")
    v = m.d32;
  else if (n == "d42")
    v = m.d42;
  else if (n == "d43")
    v = m.d43;
  else
    throw std::invalid_argument("no misalignment angle '" + n + "'");
  return units::rad_to_arcsec(v);
}

RunTruth parse_run_truth(const json& sc) {
  if (!sc.is_object()) throw std::invalid_argument("sim config: not a JSON object");
  RunTruth t;
  t.site = site_from(child(sc, "site"), "site.");
  const json& mag = child(sc, "magnetic");
  t.magnetic_field = !(mag.contains("model") && mag["model"] == "none");
  t.dipole = core::paper_dipole();
  t.dipole.pole_lat_rad = units::deg_to_rad(truth_number(mag, "pole_lat_deg", "magnetic.", 78.5));
  t.dipole.pole_lon_rad = units::deg_to_rad(truth_number(mag, "pole_lon_deg", "magnetic.", -69.1));
  t.dipole.b0_tesla = units::nt_to_tesla(truth_number(mag, "b0_nt", "magnetic.", 31000.0));
  t.shield_attenuation = truth_number(mag, "shield_attenuation", "magnetic.", 30.0);
  const json& imu = child(sc, "imu");
  t.rate_hz = truth_number(imu, "rate_hz", "imu.", 200.0);
  const double range = truth_number(imu, "range_dps", "imu.", 10.0);
  const json& gyros = child(imu, "gyros");
  if (!gyros.is_array() && !gyros.empty())
    throw std::invalid_argument("sim config: imu.gyros is not an array");
  for (std::size_t i = 0; gyros.is_array() && i < gyros.size(); ++i) {
    const json& g = gyros[i];
    const std::string p = "imu.gyros[" + std::to_string(i) + "].";
    core::GyroErrorModel e;
    e.bias_dph = truth_number(g, "bias_dph", p, 0.0);
    e.sf_ppm = truth_number(g, "sf_ppm", p, 0.0);
    e.asym_ppm = truth_number(g, "asym_ppm", p, 0.0);
    e.nonlin_ppm = truth_number(g, "nonlin_ppm", p, 0.0);
    e.full_scale_dps = range;
    e.arw_deg_rth = truth_number(g, "arw_deg_rth", p, 0.0);
    e.bias_instability_dph = truth_number(g, "bias_instability_dph", p, 0.0);
    e.rrw_dph_rth = truth_number(g, "rrw_dph_rth", p, 0.0);
    e.quant_arcsec = truth_number(g, "quant_arcsec", p, 0.0);
    e.mag_dph_per_ut = truth_number(g, "mag_dph_per_ut", p, 0.0);
    e.mag_dir_deg = truth_number(g, "mag_dir_deg", p, 0.0);
    e.mag_axial_dph_per_ut = truth_number(g, "mag_axial_dph_per_ut", p, 0.0);
    e.thermal = thermal_from(child(g, "thermal"), p + "thermal.", static_cast<int>(i));
    t.gyros.push_back(e);
  }
  const json& m = child(imu, "misalignment_arcsec");
  auto a = [&](const char* k) {
    return units::arcsec_to_rad(truth_number(m, k, "imu.misalignment_arcsec.", 0.0));
  };
  t.misalignment =
      core::Misalignment{a("d12"), a("d13"), a("d21"), a("d23"), a("d31"), a("d32"), a("d42"), a("d43")};
  t.zero_azimuth_deg = truth_number(child(sc, "turntable"), "zero_azimuth_deg", "turntable.", 0.0);
  return t;
}

namespace {
// `base` with `over`'s keys: objects key by key, arrays of objects entry by entry.
json overridden(json base, const json& over) {
  if (!base.is_object() || !over.is_object()) return over;
  for (const auto& [k, v] : over.items()) {
    if (base.contains(k) && base[k].is_array() && v.is_array()) {
      json& b = base[k];
      for (std::size_t i = 0; i < v.size(); ++i) {
        if (i < b.size())
          b[i] = overridden(b[i], v[i]);
        else
          b.push_back(v[i]);
      }
    } else if (base.contains(k) && base[k].is_object() && v.is_object()) {
      base[k] = overridden(base[k], v);
    } else {
      base[k] = v;
    }
  }
  return base;
}
}  // namespace

json unit_sim_config(const json& sc, int stream, const std::string& serial) {
  if (!sc.is_object()) throw std::invalid_argument("sim config: not a JSON object");
  const json& imu = child(sc, "imu");
  const json& units = child(sc, "units");
  const std::size_t extra = units.is_array() ? units.size() : 0;
  auto serial_of = [](const json& u) {
    return u.is_object() && u.contains("serial") && u["serial"].is_string() ? u["serial"].get<std::string>()
                                                                            : std::string();
  };
  std::optional<std::size_t> place;  // 0 = imu, k = units[k-1]
  if (!serial.empty()) {
    if (serial_of(imu) == serial) place = 0;
    for (std::size_t i = 0; !place && i < extra; ++i)
      if (serial_of(units[i]) == serial) place = i + 1;
  }
  if (!place) {
    if (stream < 0 || static_cast<std::size_t>(stream) > extra)
      throw std::invalid_argument("sim config: stream " + std::to_string(stream) +
                                  " has no unit (the fixture has " + std::to_string(extra + 1) + ")");
    place = static_cast<std::size_t>(stream);
  }
  if (*place == 0) return sc;
  json out = sc;
  out["imu"] = overridden(imu.is_object() ? imu : json::object(), units[*place - 1]);
  return out;
}

std::optional<RunTruth> run_truth(const storage::RunRecord& run, int stream, const std::string& serial) {
  if (!run.sim_config.is_object() || run.sim_config.empty()) return std::nullopt;
  return parse_run_truth(unit_sim_config(run.sim_config, stream, serial));
}

core::Site run_site(const storage::RunRecord& run) {
  if (run.rig_config.is_object() && run.rig_config.contains("site"))
    return site_from(run.rig_config["site"], "site.");
  return core::kharkiv_site();  // never the sim config's: that is the truth, not the rig's survey
}

}  // namespace fogrig::procedures
