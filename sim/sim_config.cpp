#include "sim/sim_config.hpp"

#include <fmt/format.h>

#include <cctype>
#include <cmath>
#include <fstream>
#include <random>

#include "core/gyro_model_json.hpp"
#include "core/json_reader.hpp"
#include "core/noise.hpp"
#include "core/units.hpp"

namespace fogrig::sim {

using core::IntRange;
using core::json_fail;
using core::json_type_name;
using core::ObjectReader;
using core::Range;
using nlohmann::json;

namespace {

// Realistic, slightly different gyros around the contract's example (docs/sim-config.md).
GyroConfig default_gyro(int index) {
  struct Row {
    double bias, sf, asym, arw, bi, rrw, mag, dir, axial, toff;
  };
  static constexpr Row rows[4] = {
      {0.80, 400.0, 15.0, 0.0050, 0.020, 0.0020, 0.0040, 30.0, 0.00020, 0.10},
      {-0.60, -250.0, 10.0, 0.0052, 0.021, 0.0019, 0.0050, 120.0, 0.00015, -0.05},
      {0.45, 310.0, -12.0, 0.0048, 0.019, 0.0021, 0.0030, 200.0, -0.00020, 0.20},
      {-0.95, -380.0, 8.0, 0.0051, 0.022, 0.0020, 0.0045, 300.0, 0.00010, -0.15},
  };
  const Row& r = rows[index];
  GyroConfig g;
  g.error.bias_dph = r.bias;
  g.error.sf_ppm = r.sf;
  g.error.asym_ppm = r.asym;
  g.error.arw_deg_rth = r.arw;
  g.error.bias_instability_dph = r.bi;
  g.error.rrw_dph_rth = r.rrw;
  g.error.mag_dph_per_ut = r.mag;
  g.error.mag_dir_deg = r.dir;
  g.error.mag_axial_dph_per_ut = r.axial;
  g.error.thermal = core::ThermalModel::preset_model("batch1", index);
  g.temp_offset_c = r.toff;
  return g;
}

void parse_gyro(const json& j, const std::string& path, int index, GyroConfig& g) {
  ObjectReader r(j, path);
  r.get("temp_offset_c", g.temp_offset_c, Range{-20.0, 20.0});
  core::read_gyro_error_model(r, g.error, index);  // the model's keys (core/gyro_model_json.hpp)
  r.finish();
}

void parse_accel(const json& j, const std::string& path, AccelConfig& a) {
  ObjectReader r(j, path);
  r.get("bias_ug", a.bias_ug, Range{-1e6, 1e6});
  r.get("noise_ug_rthz", a.noise_ug_rthz, Range{0.0, 1e5});
  r.finish();
}

// An identity field of the unit (imu.serial, …): a string of min..max characters from
// [A-Za-z0-9-._] (a serial is a path segment of the API, /api/v1/units/{serial}).
void get_identity_text(ObjectReader& r, const std::string& key, std::string& out, std::size_t min,
                       std::size_t max) {
  const json* v = r.child(key);
  if (v == nullptr) return;
  const auto text = core::read_string(*v, r.path_of(key));
  if (text.size() < min || text.size() > max)
    r.fail(key, fmt::format("'{}' has {} characters, must have {}..{}", text, text.size(), min, max));
  for (const char ch : text) {
    const auto u = static_cast<unsigned char>(ch);
    if (!std::isalnum(u) && ch != '-' && ch != '.' && ch != '_')
      r.fail(key, fmt::format("'{}': only letters, digits and - . _ are allowed", text));
  }
  out = text;
}

void parse_imu(const json& j, const std::string& path, ImuConfig& imu) {
  ObjectReader r(j, path);
  daq::UnitType unit = imu.unit, type = imu.unit;
  const bool has_unit = r.get("unit", unit, kImuUnitNames);
  const bool has_type = r.get("type", type, kImuTypeNames);
  if (has_unit && has_type && unit != type) {
    r.fail("type", fmt::format("\"{}\" does not match imu.unit \"{}\" (space: space4, launch-vehicle: lv6)",
                               core::name_of(type, kImuTypeNames), core::name_of(unit, kImuUnitNames)));
  }
  imu.unit = has_unit ? unit : type;
  if (imu.launch_vehicle()) imu.rate_hz = 800.0;  // the unit's nominal rate unless rate_hz is given
  r.get("rate_hz", imu.rate_hz, Range{0.0, 10000.0, true});
  r.get("baud", imu.baud, IntRange{1, 100000000});
  r.get("range_dps", imu.range_dps, Range{0.0, 1000.0, true});
  r.get("noise", imu.noise);
  r.get("errors", imu.errors);
  r.get("start_streaming", imu.start_streaming);
  if (imu.launch_vehicle()) imu.part_number = "FOG-LV6-800";  // the unit's default part number
  get_identity_text(r, "serial", imu.serial, 0, 12);
  get_identity_text(r, "part_number", imu.part_number, 1, 12);
  get_identity_text(r, "hardware_revision", imu.hardware_revision, 1, 4);
  r.get("bias_turn_on_sigma_dph", imu.bias_turn_on_sigma_dph, Range{0.0, 100.0});
  if (const json* g = r.array("gyros", "an array of 4 gyros")) {
    const std::string gp = r.path_of("gyros");
    if (g->size() != 4) json_fail(gp, fmt::format("must have 4 entries (gyros 1..4), got {}", g->size()));
    for (int i = 0; i < 4; ++i) parse_gyro((*g)[i], core::index_path(gp, i), i, imu.gyros[i]);
  }
  if (const json* a = r.array("accels", "an array of 3 accelerometers")) {
    const std::string ap = r.path_of("accels");
    if (a->size() != 3)
      json_fail(ap, fmt::format("must have 3 entries (accelerometers 1..3), got {}", a->size()));
    for (int i = 0; i < 3; ++i)
      parse_accel((*a)[i], core::index_path(ap, i), imu.accels[static_cast<std::size_t>(i)]);
  }
  r.get("bit_unit_failure", imu.bit_unit_failure);
  if (const json* n = r.child("line_noise")) {
    ObjectReader nr(*n, r.path_of("line_noise"));
    nr.get("ber", imu.line_noise.ber, Range{0.0, 0.5});
    nr.get("drop_byte_rate", imu.line_noise.drop_byte_rate, Range{0.0, 0.5});
    nr.finish();
  }
  if (const json* b = r.array("bit_fail_sensors", "an array of sensor numbers")) {
    const std::string bp = r.path_of("bit_fail_sensors");
    imu.bit_fail_sensors.clear();
    const int sensors = imu.launch_vehicle() ? 6 : 4;
    for (std::size_t i = 0; i < b->size(); ++i) {
      const json& v = (*b)[i];
      const std::string ip = core::index_path(bp, i);
      if (!v.is_number_integer()) json_fail(ip, "must be an integer, got " + json_type_name(v));
      // As int64: get<int>() would truncate 4294967297 to sensor 1.
      const std::int64_t k = v.get<std::int64_t>();
      if (k < 1 || k > sensors)
        json_fail(ip, fmt::format("{} is not a sensor of the {} unit (1..{}{})", k,
                                  core::name_of(imu.unit, kImuUnitNames), sensors,
                                  sensors == 6 ? ": gyros 1..3, accelerometers 4..6" : ""));
      imu.bit_fail_sensors.push_back(static_cast<int>(k));
    }
  }
  if (const json* m = r.child("misalignment_arcsec")) {
    ObjectReader mr(*m, r.path_of("misalignment_arcsec"));
    MisalignmentConfig& d = imu.misalignment_arcsec;
    const Range range{-3600.0, 3600.0};
    mr.get("d12", d.d12, range);
    mr.get("d13", d.d13, range);
    mr.get("d21", d.d21, range);
    mr.get("d23", d.d23, range);
    mr.get("d31", d.d31, range);
    mr.get("d32", d.d32, range);
    mr.get("d42", d.d42, range);
    mr.get("d43", d.d43, range);
    mr.finish();
  }
  r.finish();
  // The convenience switches win over any value given (docs/sim-config.md).
  for (auto& g : imu.gyros) {
    core::GyroErrorModel& e = g.error;
    if (!imu.noise) e.arw_deg_rth = e.bias_instability_dph = e.rrw_dph_rth = e.quant_arcsec = 0.0;
    if (!imu.errors) {
      e.bias_dph = e.sf_ppm = e.asym_ppm = e.nonlin_ppm = 0.0;
      e.mag_dph_per_ut = e.mag_axial_dph_per_ut = 0.0;
      e.thermal = core::ThermalModel{};
    }
  }
  for (auto& a : imu.accels) {
    if (!imu.noise) a.noise_ug_rthz = 0.0;
    if (!imu.errors) a.bias_ug = 0.0;
  }
  if (!imu.errors) imu.misalignment_arcsec = MisalignmentConfig{};
}

void parse_turntable(const json& j, TurntableConfig& t) {
  ObjectReader r(j, "turntable");
  r.get("axes", t.axes, IntRange{1, 2});
  r.get("zero_azimuth_deg", t.zero_azimuth_deg, Range{-360.0, 360.0});
  r.get("survey_error_arcsec", t.survey_error_arcsec, Range{0.0, 3600.0});
  r.get("position_noise_arcsec", t.position_noise_arcsec, Range{0.0, 3600.0});
  r.get("resolution_arcsec", t.resolution_arcsec, Range{0.0, 3600.0});
  r.get("rate_stability_ppm", t.rate_stability_ppm, Range{0.0, 1e5});
  r.get("wobble_arcsec", t.wobble_arcsec, Range{0.0, 3600.0});
  r.get("axis_nonorthogonality_arcsec", t.axis_nonorthogonality_arcsec, Range{-3600.0, 3600.0});
  if (const json* l = r.child("level_error_arcsec")) {
    const std::string lp = r.path_of("level_error_arcsec");
    if (!l->is_array() || l->size() != 2)
      json_fail(lp, "must be an array of 2 numbers (″ about two horizontal axes)");
    for (std::size_t i = 0; i < 2; ++i)
      t.level_error_arcsec[i] = core::read_number((*l)[i], core::index_path(lp, i), Range{-3600.0, 3600.0});
  }
  r.get("max_rate_dps", t.max_rate_dps, Range{0.0, 2000.0, true});
  r.get("max_acc_dps2", t.max_acc_dps2, Range{0.0, 1e5, true});
  r.get("port", t.port, IntRange{0, 65535});
  r.finish();
}

void parse_chamber(const json& j, ChamberConfig& c) {
  ObjectReader r(j, "chamber");
  r.get("air_time_constant_s", c.air_time_constant_s, Range{0.0, 1e6, true});
  r.get("imu_time_constant_s", c.imu_time_constant_s, Range{0.0, 1e6, true});
  r.get("ambient_c", c.ambient_c, Range{-100.0, 200.0});
  r.get("min_c", c.min_c, Range{-100.0, 200.0});
  r.get("max_c", c.max_c, Range{-100.0, 200.0});
  r.get("port", c.port, IntRange{0, 65535});
  r.finish();
  if (!(c.min_c < c.max_c))
    json_fail("chamber.max_c", fmt::format("{} must be above chamber.min_c ({})", c.max_c, c.min_c));
}

void parse_coil(const json& j, CoilConfig& c) {
  ObjectReader r(j, "coil");
  r.get("ut_per_a", c.ut_per_a, Range{0.0, 1e5, true});
  r.get("max_current_a", c.max_current_a, Range{0.0, 100.0, true});
  r.get("azimuth_deg", c.azimuth_deg, Range{-360.0, 360.0});
  r.get("elevation_deg", c.elevation_deg, Range{-90.0, 90.0});
  r.get("time_constant_s", c.time_constant_s, Range{0.0, 60.0});
  r.get("resolution_a", c.resolution_a, Range{0.0, 1.0});
  r.get("port", c.port, IntRange{0, 65535});
  r.finish();
}

// A unit's entry overrides the keys of the `imu` object as given: objects key by key, and the
// arrays `gyros` and `accels` entry by entry when both have the same length.
json merge_unit(const json& base, const json& over) {
  if (!base.is_object() || !over.is_object()) return over;
  json out = base;
  for (const auto& [k, v] : over.items()) {
    const auto it = out.find(k);
    if (it == out.end()) {
      out[k] = v;
    } else if (it->is_object() && v.is_object()) {
      *it = merge_unit(*it, v);
    } else if ((k == "gyros" || k == "accels") && it->is_array() && v.is_array() && it->size() == v.size()) {
      for (std::size_t i = 0; i < v.size(); ++i) (*it)[i] = merge_unit((*it)[i], v[i]);
    } else {
      *it = v;
    }
  }
  return out;
}

constexpr std::size_t kMaxExtraUnits = 31;

void parse_units(const json& j, const json& given_imu, SimConfig& c) {
  if (!j.is_array()) json_fail("units", "must be an array of unit objects, got " + json_type_name(j));
  if (j.size() > kMaxExtraUnits)
    json_fail("units", fmt::format("{} units: at most {} besides imu", j.size(), kMaxExtraUnits));
  c.units.clear();
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string path = fmt::format("units[{}]", i);
    const json& entry = j[i];
    if (!entry.is_object())
      json_fail(path, "must be an object (keys of imu to override), got " + json_type_name(entry));
    UnitConfig u;
    u.imu = SimConfig::defaults().imu;  // the defaults, then imu's keys, then the entry's
    u.seed = core::channel_seed(c.seed, 1000 + i + 1);
    json over = entry;
    if (over.contains("seed")) {
      const json s = {{"seed", over["seed"]}};
      ObjectReader sr(s, path);
      sr.get("seed", u.seed);
      over.erase("seed");
    }
    // A unit of its own: it does not inherit the first unit's serial.
    if (!over.contains("serial")) over["serial"] = fmt::format("SIM-{:04d}", i + 2);
    parse_imu(merge_unit(given_imu, over), path, u.imu);
    if (u.imu.rate_hz != c.imu.rate_hz)
      json_fail(path + ".rate_hz",
                fmt::format("{} Hz differs from imu.rate_hz ({} Hz): the units of a fixture share "
                            "one clock",
                            u.imu.rate_hz, c.imu.rate_hz));
    if (!u.imu.serial.empty()) {
      if (u.imu.serial == c.imu.serial)
        json_fail(path + ".serial", fmt::format("duplicate serial '{}' (also imu.serial)", u.imu.serial));
      for (std::size_t k = 0; k < c.units.size(); ++k)
        if (c.units[k].imu.serial == u.imu.serial)
          json_fail(path + ".serial", fmt::format("duplicate serial '{}' (also units[{}])", u.imu.serial, k));
    }
    c.units.push_back(std::move(u));
  }
}

}  // namespace

SimConfig SimConfig::defaults() {
  SimConfig c;
  for (int i = 0; i < 4; ++i) c.imu.gyros[i] = default_gyro(i);
  c.imu.accels = {AccelConfig{50.0, 25.0}, AccelConfig{-30.0, 25.0}, AccelConfig{20.0, 25.0}};
  return c;
}

core::Site SimConfig::site_si() const {
  return core::Site{units::deg_to_rad(site.lat_deg), units::deg_to_rad(site.lon_deg), site.height_m};
}

core::GyroErrorModel SimConfig::gyro_error_model(int gyro) const {
  core::GyroErrorModel e = imu.gyros.at(gyro - 1).error;
  e.full_scale_dps = imu.range_dps;
  return e;
}

core::Misalignment SimConfig::misalignment_rad() const {
  const MisalignmentConfig& d = imu.misalignment_arcsec;
  auto a = [](double arcsec) { return units::arcsec_to_rad(arcsec); };
  return core::Misalignment{a(d.d12), a(d.d13), a(d.d21), a(d.d23), a(d.d31), a(d.d32), a(d.d42), a(d.d43)};
}

double SimConfig::surveyed_zero_azimuth_deg() const {
  constexpr std::uint64_t kSurveyChannel = 0x5e3f;  // the survey's own draw, not the table's noise
  std::mt19937_64 rng(core::channel_seed(seed, kSurveyChannel));
  std::normal_distribution<double> error_arcsec(0.0, 1.0);
  return turntable.zero_azimuth_deg + turntable.survey_error_arcsec * error_arcsec(rng) / 3600.0;
}

SimConfig SimConfig::unit_config(std::size_t k) const {
  if (k >= unit_count())
    throw std::out_of_range(fmt::format("unit {} of a fixture with {} units", k + 1, unit_count()));
  SimConfig c = *this;
  c.units.clear();
  if (k > 0) {
    c.seed = units[k - 1].seed;
    c.imu = units[k - 1].imu;
  }
  return c;
}

namespace {

SimConfig read_sim_config(const json& j) {
  SimConfig c = SimConfig::defaults();
  ObjectReader r(j, "");
  r.get("seed", c.seed);
  if (const json* s = r.child("site")) {
    ObjectReader sr(*s, "site");
    sr.get("lat_deg", c.site.lat_deg, Range{-90.0, 90.0});
    sr.get("lon_deg", c.site.lon_deg, Range{-180.0, 360.0});
    sr.get("height_m", c.site.height_m, Range{-1000.0, 1e5});
    sr.finish();
  }
  if (const json* m = r.child("magnetic")) {
    ObjectReader mr(*m, "magnetic");
    mr.get("model", c.magnetic.model, {"dipole", "none"});
    mr.get("pole_lat_deg", c.magnetic.pole_lat_deg, Range{-90.0, 90.0});
    mr.get("pole_lon_deg", c.magnetic.pole_lon_deg, Range{-180.0, 360.0});
    mr.get("b0_nt", c.magnetic.b0_nt, Range{0.0, 1e6});
    mr.get("shield_attenuation", c.magnetic.shield_attenuation, Range{1.0, 1e6});
    mr.finish();
  }
  const json* given_imu = r.child("imu");
  parse_imu(given_imu != nullptr ? *given_imu : json::object(), "imu", c.imu);
  if (const json* u = r.child("units"))
    parse_units(*u, given_imu != nullptr ? *given_imu : json::object(), c);
  if (const json* t = r.child("turntable")) parse_turntable(*t, c.turntable);
  if (const json* ch = r.child("chamber")) parse_chamber(*ch, c.chamber);
  if (const json* co = r.child("coil")) parse_coil(*co, c.coil);
  if (const json* ct = r.child("control")) {
    ObjectReader cr(*ct, "control");
    cr.get("port", c.control.port, IntRange{0, 65535});
    cr.finish();
  }
  r.finish();
  return c;
}

}  // namespace

// The one place the reader's errors become the sim config's (same path, same words).
SimConfig parse_sim_config(const json& j) {
  try {
    return read_sim_config(j);
  } catch (const core::JsonFieldError& e) {
    throw SimConfigError(e.path(), e.problem());
  }
}

SimConfig load_sim_config_file(const std::string& file) {
  std::ifstream in(file);
  if (!in) throw SimConfigError("", "cannot open sim config file '" + file + "'");
  json j;
  try {
    j = json::parse(in);
  } catch (const json::parse_error& e) {
    throw SimConfigError("", "sim config file '" + file + "' is not valid JSON: " + e.what());
  }
  return parse_sim_config(j);
}

}  // namespace fogrig::sim
