// ScenarioConfig: defaults, JSON parsing with named errors, validation.
#include <cmath>
#include <stdexcept>
#include <vector>

#include "core/json_reader.hpp"
#include "core/units.hpp"
#include "sim/orbital/orbital_scenario.hpp"

namespace fogrig::sim::orbital {

using nlohmann::json;

namespace {

[[noreturn]] void bad(const std::string& key, const std::string& what) {
  throw std::invalid_argument("orbit-sim config: " + key + ": " + what);
}

// An array of 3 numbers at key (out unchanged when absent).
void get_vec3(core::ObjectReader& r, const std::string& key, Vec3& out) {
  std::vector<double> v;
  if (!r.get(key, v)) return;
  if (v.size() != 3) r.fail(key, "must be an array of 3 numbers");
  out = Vec3(v[0], v[1], v[2]);
}

// The keys of the document (core/json_reader.hpp: types checked, unknown keys named).
void read_config(const json& j, ScenarioConfig& c) {
  core::ObjectReader r(j, "");
  r.get("seed", c.seed);
  r.get("duration_s", c.duration_s);
  get_vec3(r, "drift_rad_s", c.fog.drift_rads);
  get_vec3(r, "dK", c.fog.dK);
  if (const json* m = r.array("gyro_misalignment", "a 3x3 array")) {
    const std::string path = r.path_of("gyro_misalignment");
    if (m->size() != 3) r.fail("gyro_misalignment", "must be a 3x3 array");
    for (std::size_t row = 0; row < 3; ++row) {
      const json& v = (*m)[row];
      if (!v.is_array() || v.size() != 3)
        core::json_fail(core::index_path(path, row), "must be an array of 3 numbers");
      for (std::size_t col = 0; col < 3; ++col)
        c.fog.dPsi(static_cast<Eigen::Index>(row), static_cast<Eigen::Index>(col)) =
            core::read_number(v[col], core::index_path(core::index_path(path, row), col));
    }
  }
  r.get("gyro_arw_deg_rth", c.gyro_arw_deg_rth);
  r.get("gyro_bias_instability_dph", c.gyro_bias_instability_dph);
  r.get("gyro_rate_hz", c.gyro_rate_hz);
  get_vec3(r, "st_misalignment_arcsec", c.st_misalignment_arcsec);
  r.get("st_noise_arcsec", c.st_noise_arcsec);
  r.get("st_roll_noise_factor", c.st_roll_noise_factor);
  r.get("st_rate_hz", c.st_rate_hz);
  r.get("st_max_rate_dps", c.st_max_rate_dps);
  r.get("st_outages_per_h", c.st_outages_per_h);
  r.get("st_outage_mean_s", c.st_outage_mean_s);
  get_vec3(r, "st_boresight", c.st_boresight);
  if (const json* s = r.child("reference_star")) {
    core::ObjectReader star(*s, r.path_of("reference_star"));
    star.get("ra_deg", c.star_ra_deg);
    star.get("dec_deg", c.star_dec_deg);
    star.finish();
  }
  r.get("hold_s", c.hold_s);
  r.get("post_hold_s", c.post_hold_s);
  r.get("manoeuvre_rate_dps", c.manoeuvre_rate_dps);
  r.get("manoeuvre_acc_dps2", c.manoeuvre_acc_dps2);
  if (const json* s = r.child("spacecraft")) {
    core::ObjectReader sc(*s, r.path_of("spacecraft"));
    Vec3 inertia = c.spacecraft.inertia_kgm2.diagonal();
    if (sc.has("inertia_kgm2")) {
      get_vec3(sc, "inertia_kgm2", inertia);
      c.spacecraft.inertia_kgm2 = inertia.asDiagonal();
    }
    sc.get("torque_limit_nm", c.spacecraft.torque_limit_nm);
    bool flex = true;
    if (sc.get("flex", flex) && !flex) c.spacecraft.modes.clear();
    sc.finish();
  }
  if (const json* s = r.child("observer")) {
    core::ObjectReader o(*s, r.path_of("observer"));
    o.get("settle_s", c.analysis.settle_s);
    o.get("zeta", c.analysis.zeta);
    o.finish();
  }
  if (const json* s = r.child("analysis")) {
    core::ObjectReader a(*s, r.path_of("analysis"));
    a.get("rls_baseline_s", c.analysis.rls_baseline_s);
    a.get("sf_window_s", c.analysis.sf_window_s);
    std::int64_t points = 0;
    if (a.get("series_points", points, core::IntRange{2, 1'000'000'000}))
      c.analysis.series_points = static_cast<std::size_t>(points);
    a.finish();
  }
  r.finish();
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
  try {
    read_config(j, c);
  } catch (const core::JsonFieldError& e) {
    throw std::invalid_argument(std::string("orbit-sim config: ") + e.what());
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
