// ScenarioConfig: defaults, JSON parsing with named errors, validation.
#include <cmath>
#include <set>
#include <stdexcept>

#include "core/units.hpp"
#include "sim/orbital/orbital_scenario.hpp"

namespace fogrig::sim::orbital {

using nlohmann::json;

namespace {

[[noreturn]] void bad(const std::string& key, const std::string& what) {
  throw std::invalid_argument("orbit-sim config: '" + key + "' " + what);
}

void check_keys(const json& j, const std::string& where, const std::set<std::string>& allowed) {
  if (!j.is_object()) bad(where.empty() ? "(top level)" : where, "must be an object");
  for (const auto& [k, v] : j.items())
    if (!allowed.count(k)) bad(where.empty() ? k : where + "." + k, "is not a known key");
}

double num(const json& j, const std::string& key) {
  if (!j.is_number()) bad(key, "must be a number");
  return j.get<double>();
}

Vec3 vec3(const json& j, const std::string& key) {
  if (!j.is_array() || j.size() != 3) bad(key, "must be an array of 3 numbers");
  Vec3 v;
  for (int k = 0; k < 3; ++k) v(k) = num(j[static_cast<std::size_t>(k)], key);
  return v;
}

void get(const json& j, const char* k, double& out, const std::string& prefix = "") {
  if (j.contains(k)) out = num(j[k], prefix + k);
}

}  // namespace

ScenarioConfig ScenarioConfig::paper_defaults() {
  ScenarioConfig c;
  c.fog.drift_rads = Vec3(1e-4, 2e-4, -1.5e-4);
  c.fog.dK = Vec3(-0.005, -0.002, -0.004);
  c.fog.dPsi << 0.0, 2.5e-5, -3e-5,  //
      -2.5e-5, 0.0, -2e-5,           //
      3e-5, 2e-5, 0.0;
  return c;
}

ScenarioConfig ScenarioConfig::from_json(const json& j) {
  ScenarioConfig c = paper_defaults();
  check_keys(j, "",
             {"seed",
              "duration_s",
              "drift_rad_s",
              "dK",
              "gyro_misalignment",
              "gyro_arw_deg_rth",
              "gyro_bias_instability_dph",
              "gyro_rate_hz",
              "st_misalignment_arcsec",
              "st_noise_arcsec",
              "st_roll_noise_factor",
              "st_rate_hz",
              "st_max_rate_dps",
              "st_outages_per_h",
              "st_outage_mean_s",
              "st_boresight",
              "reference_star",
              "hold_s",
              "post_hold_s",
              "manoeuvre_rate_dps",
              "manoeuvre_acc_dps2",
              "spacecraft",
              "observer",
              "analysis"});
  if (j.contains("seed")) {
    if (!j["seed"].is_number_integer() || j["seed"].get<long long>() < 0)
      bad("seed", "must be a non-negative integer");
    c.seed = j["seed"].get<std::uint64_t>();
  }
  get(j, "duration_s", c.duration_s);
  if (j.contains("drift_rad_s")) c.fog.drift_rads = vec3(j["drift_rad_s"], "drift_rad_s");
  if (j.contains("dK")) c.fog.dK = vec3(j["dK"], "dK");
  if (j.contains("gyro_misalignment")) {
    const auto& m = j["gyro_misalignment"];
    if (!m.is_array() || m.size() != 3) bad("gyro_misalignment", "must be a 3x3 array");
    for (int r = 0; r < 3; ++r)
      c.fog.dPsi.row(r) = vec3(m[static_cast<std::size_t>(r)], "gyro_misalignment").transpose();
  }
  get(j, "gyro_arw_deg_rth", c.gyro_arw_deg_rth);
  get(j, "gyro_bias_instability_dph", c.gyro_bias_instability_dph);
  get(j, "gyro_rate_hz", c.gyro_rate_hz);
  if (j.contains("st_misalignment_arcsec"))
    c.st_misalignment_arcsec = vec3(j["st_misalignment_arcsec"], "st_misalignment_arcsec");
  get(j, "st_noise_arcsec", c.st_noise_arcsec);
  get(j, "st_roll_noise_factor", c.st_roll_noise_factor);
  get(j, "st_rate_hz", c.st_rate_hz);
  get(j, "st_max_rate_dps", c.st_max_rate_dps);
  get(j, "st_outages_per_h", c.st_outages_per_h);
  get(j, "st_outage_mean_s", c.st_outage_mean_s);
  if (j.contains("st_boresight")) c.st_boresight = vec3(j["st_boresight"], "st_boresight");
  if (j.contains("reference_star")) {
    const auto& s = j["reference_star"];
    check_keys(s, "reference_star", {"ra_deg", "dec_deg"});
    get(s, "ra_deg", c.star_ra_deg, "reference_star.");
    get(s, "dec_deg", c.star_dec_deg, "reference_star.");
  }
  get(j, "hold_s", c.hold_s);
  get(j, "post_hold_s", c.post_hold_s);
  get(j, "manoeuvre_rate_dps", c.manoeuvre_rate_dps);
  get(j, "manoeuvre_acc_dps2", c.manoeuvre_acc_dps2);
  if (j.contains("spacecraft")) {
    const auto& s = j["spacecraft"];
    check_keys(s, "spacecraft", {"inertia_kgm2", "torque_limit_nm", "flex"});
    if (s.contains("inertia_kgm2"))
      c.spacecraft.inertia_kgm2 = vec3(s["inertia_kgm2"], "spacecraft.inertia_kgm2").asDiagonal();
    get(s, "torque_limit_nm", c.spacecraft.torque_limit_nm, "spacecraft.");
    if (s.contains("flex")) {
      if (!s["flex"].is_boolean()) bad("spacecraft.flex", "must be true or false");
      if (!s["flex"].get<bool>()) c.spacecraft.modes.clear();
    }
  }
  if (j.contains("observer")) {
    const auto& s = j["observer"];
    check_keys(s, "observer", {"settle_s", "zeta"});
    get(s, "settle_s", c.analysis.settle_s, "observer.");
    get(s, "zeta", c.analysis.zeta, "observer.");
  }
  if (j.contains("analysis")) {
    const auto& s = j["analysis"];
    check_keys(s, "analysis", {"rls_baseline_s", "sf_window_s", "series_points"});
    get(s, "rls_baseline_s", c.analysis.rls_baseline_s, "analysis.");
    get(s, "sf_window_s", c.analysis.sf_window_s, "analysis.");
    if (s.contains("series_points")) {
      if (!s["series_points"].is_number_integer() || s["series_points"].get<long long>() < 2)
        bad("analysis.series_points", "must be an integer >= 2");
      c.analysis.series_points = s["series_points"].get<std::size_t>();
    }
  }
  c.validate();
  return c;
}

std::vector<Vec3> ScenarioConfig::sf_axes() const {
  const Vec3 b = st_boresight.normalized();
  // p: the body axis least aligned with the boresight, projected onto the plane ⟂ b.
  int k = 0;
  b.cwiseAbs().minCoeff(&k);
  const Vec3 p = (Vec3::Unit(k) - b * b(k)).normalized();
  const Vec3 r = b.cross(p);
  std::vector<Vec3> u;
  for (int i = 0; i < 3; ++i) {
    const double a = units::deg_to_rad(60.0 * i);
    u.push_back(std::cos(a) * p + std::sin(a) * r);
  }
  return u;
}

double ScenarioConfig::schedule_s() const {
  const double t = ManoeuvreProfile::slew_duration_s(2.0 * units::kPi, units::deg_to_rad(manoeuvre_rate_dps),
                                                     units::deg_to_rad(manoeuvre_acc_dps2));
  return hold_s + 6.0 * (t + post_hold_s);
}

void ScenarioConfig::validate() const {
  auto positive = [](double v, const char* key) {
    if (!(v > 0.0) || !std::isfinite(v)) bad(key, "must be > 0");
  };
  positive(gyro_rate_hz, "gyro_rate_hz");
  positive(st_rate_hz, "st_rate_hz");
  positive(manoeuvre_rate_dps, "manoeuvre_rate_dps");
  positive(manoeuvre_acc_dps2, "manoeuvre_acc_dps2");
  positive(st_max_rate_dps, "st_max_rate_dps");
  positive(st_outage_mean_s, "st_outage_mean_s");
  if (gyro_arw_deg_rth < 0.0) bad("gyro_arw_deg_rth", "must be >= 0");
  if (gyro_bias_instability_dph < 0.0) bad("gyro_bias_instability_dph", "must be >= 0");
  if (st_noise_arcsec < 0.0) bad("st_noise_arcsec", "must be >= 0");
  if (st_outages_per_h < 0.0) bad("st_outages_per_h", "must be >= 0");
  if (st_roll_noise_factor < 0.0) bad("st_roll_noise_factor", "must be >= 0");
  if (std::abs(std::round(gyro_rate_hz / st_rate_hz) * st_rate_hz - gyro_rate_hz) > 1e-6 * gyro_rate_hz)
    bad("st_rate_hz", "must divide gyro_rate_hz (tracker samples fall on gyro samples)");
  if (manoeuvre_rate_dps > 10.0) bad("manoeuvre_rate_dps", "exceeds the FOG range of 10 deg/s");
  if (st_boresight.norm() < 1e-9) bad("st_boresight", "must not be zero");
  Eigen::Matrix3d A;
  const auto u = sf_axes();
  for (int i = 0; i < 3; ++i) A.row(i) = u[static_cast<std::size_t>(i)].cwiseAbs2().transpose();
  if (std::abs(A.determinant()) < 1e-3)
    bad("st_boresight",
        "is (nearly) along a body axis: turns orthogonal to it cannot reach that axis' scale factor");
  if (hold_s < analysis.average_after_settles * analysis.settle_s + 60.0)
    bad("hold_s", "must exceed 3 x observer.settle_s by at least 60 s (drift averaging)");
  if (post_hold_s < analysis.sf_window_s + 5.0)
    bad("post_hold_s", "must exceed analysis.sf_window_s by at least 5 s");
  if (duration_s < schedule_s())
    bad("duration_s", "= " + std::to_string(duration_s) + " s is shorter than the schedule needs (" +
                          std::to_string(schedule_s()) + " s); raise it or shorten hold_s");
  if (duration_s > 200000.0) bad("duration_s", "is larger than 200000 s");
  positive(analysis.settle_s, "observer.settle_s");
  positive(analysis.zeta, "observer.zeta");
  positive(analysis.rls_baseline_s, "analysis.rls_baseline_s");
  positive(analysis.sf_window_s, "analysis.sf_window_s");
  spacecraft.validate();
}

}  // namespace fogrig::sim::orbital
