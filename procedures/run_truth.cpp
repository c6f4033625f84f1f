#include "procedures/run_truth.hpp"

#include <stdexcept>

#include "core/gyro_model_json.hpp"
#include "core/json_reader.hpp"
#include "core/units.hpp"

namespace fogrig::procedures {

using nlohmann::json;

namespace {

// The object at `key` (marked as read), or an empty one when absent: its keys take their defaults.
const json& object_at(core::ObjectReader& r, const char* key) {
  static const json empty = json::object();
  const json* v = r.child(key);
  return v ? *v : empty;
}

core::Site site_from(const json& s, const std::string& path) {
  const core::Site k = core::kharkiv_site();
  core::ObjectReader r(s, path);
  double lat = units::rad_to_deg(k.lat_rad), lon = units::rad_to_deg(k.lon_rad), height = k.height_m;
  r.get("lat_deg", lat, core::Range{-90.0, 90.0});
  r.get("lon_deg", lon, core::Range{-180.0, 360.0});
  r.get("height_m", height, core::Range{-1000.0, 1e5});
  return core::Site{units::deg_to_rad(lat), units::deg_to_rad(lon), height};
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

// The stored sim config is the resolved one its run was made with (already checked by the sim's
// reader): only the keys of the truth are read, each checked for its type as the sim reads it
// (core/json_reader.hpp, the gyro model's keys by core/gyro_model_json.hpp), the rest ignored.
RunTruth parse_run_truth(const json& sc) {
  if (!sc.is_object()) throw std::invalid_argument("sim config: not a JSON object");
  RunTruth t;
  try {
    core::ObjectReader root(sc, "");
    t.site = site_from(object_at(root, "site"), "site");
    core::ObjectReader mag(object_at(root, "magnetic"), "magnetic");
    std::string model = "dipole";
    mag.get("model", model);
    t.magnetic_field = model != "none";
    t.dipole = core::paper_dipole();
    double pole_lat = 78.5, pole_lon = -69.1, b0_nt = 31000.0;
    mag.get("pole_lat_deg", pole_lat, core::Range{-90.0, 90.0});
    mag.get("pole_lon_deg", pole_lon, core::Range{-180.0, 360.0});
    mag.get("b0_nt", b0_nt, core::Range{0.0, 1e6});
    t.dipole.pole_lat_rad = units::deg_to_rad(pole_lat);
    t.dipole.pole_lon_rad = units::deg_to_rad(pole_lon);
    t.dipole.b0_tesla = units::nt_to_tesla(b0_nt);
    mag.get("shield_attenuation", t.shield_attenuation, core::Range{1.0, 1e6});
    core::ObjectReader imu(object_at(root, "imu"), "imu");
    imu.get("rate_hz", t.rate_hz, core::Range{0.0, 1e4, true});
    double range = 10.0;
    imu.get("range_dps", range, core::Range{0.0, 1000.0, true});
    if (const json* gyros = imu.array("gyros"))
      for (std::size_t i = 0; i < gyros->size(); ++i) {
        core::ObjectReader g((*gyros)[i], core::index_path(imu.path_of("gyros"), i));
        core::GyroErrorModel e;
        e.full_scale_dps = range;
        core::read_gyro_error_model(g, e, static_cast<int>(i));
        t.gyros.push_back(e);
      }
    core::ObjectReader m(object_at(imu, "misalignment_arcsec"), imu.path_of("misalignment_arcsec"));
    auto a = [&](const char* k) {
      double v = 0.0;
      m.get(k, v);
      return units::arcsec_to_rad(v);
    };
    t.misalignment =
        core::Misalignment{a("d12"), a("d13"), a("d21"), a("d23"), a("d31"), a("d32"), a("d42"), a("d43")};
    core::ObjectReader table(object_at(root, "turntable"), "turntable");
    table.get("zero_azimuth_deg", t.zero_azimuth_deg, core::Range{-360.0, 360.0});
  } catch (const core::JsonFieldError& e) {
    throw std::invalid_argument(std::string("sim config: ") + e.what());
  }
  return t;
}

namespace {
// j's member `key`, or an empty object (j not an object, or no such key).
const json& member(const json& j, const char* key) {
  static const json empty = json::object();
  if (!j.is_object() || !j.contains(key)) return empty;
  return j.at(key);
}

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
  const json& imu = member(sc, "imu");
  const json& units = member(sc, "units");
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
  if (run.rig_config.is_object() && run.rig_config.contains("site")) try {
      return site_from(run.rig_config["site"], "site");
    } catch (const core::JsonFieldError& e) {
      throw std::invalid_argument(std::string("rig config: ") + e.what());
    }
  return core::kharkiv_site();  // never the sim config's: that is the truth, not the rig's survey
}

}  // namespace fogrig::procedures
