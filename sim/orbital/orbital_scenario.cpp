#include "sim/orbital/orbital_scenario.hpp"

#include <cmath>

#include "core/noise.hpp"
#include "core/units.hpp"
#include "procedures/pipelines/orbital_internal.hpp"

namespace fogrig::sim::orbital {

using nlohmann::json;

namespace {

Vec3 vee(const Mat3& m) { return Vec3(m(2, 1), m(0, 2), m(1, 0)); }

// q_B_G of the gyro triad from δΨ_ω: (I + δΨ) ≈ R_G_B = I − [φ]×, so φ = −vee(skew part).
Quat gyro_frame(const Mat3& dPsi) { return core::quat_exp(-vee(0.5 * (dPsi - dPsi.transpose()))); }

}  // namespace

Simulation simulate(const ScenarioConfig& cfg) {
  cfg.validate();
  Simulation sim;
  const double dt = 1.0 / cfg.gyro_rate_hz;
  const auto st_every = static_cast<std::size_t>(std::llround(cfg.gyro_rate_hz / cfg.st_rate_hz));
  const auto n = static_cast<std::size_t>(std::floor(cfg.duration_s * cfg.gyro_rate_hz)) + 1;

  // Initial attitude: the boresight on the reference star.
  const double ra = units::deg_to_rad(cfg.star_ra_deg), dec = units::deg_to_rad(cfg.star_dec_deg);
  const Vec3 star_I(std::cos(dec) * std::cos(ra), std::cos(dec) * std::sin(ra), std::sin(dec));
  const Quat q0 = Quat::FromTwoVectors(cfg.st_boresight.normalized(), star_I);

  std::vector<ManoeuvreSegment> segs;
  segs.push_back({ManoeuvreSegment::Kind::hold, "hold", cfg.hold_s, Vec3::UnitX(), 0.0, 0.0, 0.0});
  for (const auto& u : cfg.sf_axes()) {
    for (const double sign : {1.0, -1.0}) {  // +360° then −360°: a residual drift cancels in the pair
      segs.push_back({ManoeuvreSegment::Kind::slew, "sf", 0.0, u, sign * 2.0 * units::kPi,
                      units::deg_to_rad(cfg.manoeuvre_rate_dps), units::deg_to_rad(cfg.manoeuvre_acc_dps2)});
      segs.push_back({ManoeuvreSegment::Kind::hold, "hold", cfg.post_hold_s, Vec3::UnitX(), 0.0, 0.0, 0.0});
    }
  }
  const double rest = cfg.duration_s - cfg.schedule_s();
  if (rest > 0.0) segs.push_back({ManoeuvreSegment::Kind::hold, "hold", rest, Vec3::UnitX(), 0.0, 0.0, 0.0});
  const ManoeuvreProfile profile(q0, segs);
  for (std::size_t i = 0; i < segs.size(); ++i)
    sim.segment_starts_s.push_back(profile.segment_start_s(static_cast<int>(i)));

  const Spacecraft sc(cfg.spacecraft);
  SpacecraftState state = sc.initial_state(q0);
  const AttitudeController ctrl;

  FogErrors fe = cfg.fog;
  fe.arw_rad_rts = units::deg_rth_to_rad_rts(cfg.gyro_arw_deg_rth);
  fe.bias_instability_rads = units::dph_to_rads(cfg.gyro_bias_instability_dph);
  FogUnit fog(fe, dt, core::channel_seed(cfg.seed, 1));

  StarTrackerParams sp;
  sp.rate_hz = cfg.st_rate_hz;
  sp.misalignment_rad = cfg.st_misalignment_arcsec * units::kRadPerArcsec;
  sp.noise_rad = units::arcsec_to_rad(cfg.st_noise_arcsec);
  sp.roll_noise_factor = cfg.st_roll_noise_factor;
  sp.boresight_B = cfg.st_boresight.normalized();
  sp.max_rate_rads = units::deg_to_rad(cfg.st_max_rate_dps);
  sp.outages_per_h = cfg.st_outages_per_h;
  sp.outage_mean_s = cfg.st_outage_mean_s;
  StarTracker st(sp, core::channel_seed(cfg.seed, 2));

  auto& tm = sim.telemetry;
  auto& tr = sim.truth;
  tm.reserve(n);
  tr.q_I_B.reserve(n);
  tr.omega_B.reserve(n);
  tr.q_B_G = gyro_frame(cfg.fog.dPsi);
  tr.q_B_S = core::quat_exp(sp.misalignment_rad);
  tr.psi_rad = core::quat_log(tr.q_B_G.conjugate() * tr.q_B_S);

  auto push = [&](double t, const Vec3& w_mean, std::size_t i) {
    const Vec3 w_meas = fog.body_rate(fog.measure(w_mean));
    std::optional<Quat> qs;
    if (i % st_every == 0) qs = st.measure(t, state.q_I_B, state.omega_B);
    tm.push(t, w_meas, qs.value_or(Quat::Identity()), qs.has_value());
    tr.q_I_B.push_back(state.q_I_B);
    tr.omega_B.push_back(w_mean);
  };
  push(0.0, Vec3::Zero(), 0);
  for (std::size_t i = 1; i < n; ++i) {
    const double t_prev = static_cast<double>(i - 1) * dt;
    const Vec3 m = ctrl.torque(sc.params(), state, profile.at(t_prev));
    const Vec3 w_mean = sc.step(state, m, dt);
    push(static_cast<double>(i) * dt, w_mean, i);
  }
  return sim;
}

namespace {

// The BAIS attitude (observer on gyro + tracker) of the gyro frame against the truth.
struct AttitudeRun {
  double rms_arcsec = 0.0;
  std::vector<double> t_s, err_arcsec;
};

AttitudeRun bais_attitude(const Simulation& sim, const OrbitalCalibration& cal, bool calibrated,
                          const OrbitalOptions& opt) {
  const auto& tm = sim.telemetry;
  const auto& tr = sim.truth;
  const std::vector<char> hold = detail::hold_mask(tm, cal.segments);
  const Quat q_S_G = calibrated ? core::quat_exp(cal.psi_rad).conjugate() : Quat::Identity();
  std::size_t first = 0;
  while (!tm.st_valid[first]) ++first;
  DriftObserver obs(cal.gains, tm.st_q[first] * q_S_G);
  const double t_nom = cal.st_rate_hz > 0 ? 1.0 / cal.st_rate_hz : 0.2;
  double last = tm.t_s[first], ss = 0.0;
  std::size_t cnt = 0;
  AttitudeRun r;
  const auto every = std::max<std::size_t>(1, tm.size() / std::max<std::size_t>(1, opt.series_points));
  for (std::size_t i = first + 1; i < tm.size(); ++i) {
    const Vec3 w = calibrated ? cal.corrected(tm.omega_rads[i]) : tm.omega_rads[i];
    obs.propagate(w, tm.t_s[i] - tm.t_s[i - 1]);
    if (tm.st_valid[i]) {
      obs.correct(tm.st_q[i] * q_S_G, std::min(tm.t_s[i] - last, 1.5 * t_nom), hold[i] != 0);
      last = tm.t_s[i];
    }
    const Quat q_true = tr.q_I_B[i] * tr.q_B_G;
    const double e = units::rad_to_arcsec(core::quat_log(q_true.conjugate() * obs.attitude()).norm());
    if (tm.t_s[i] >= opt.settle_s) {
      ss += e * e;
      ++cnt;
    }
    if (i % every == 0) {
      r.t_s.push_back(tm.t_s[i]);
      r.err_arcsec.push_back(e);
    }
  }
  r.rms_arcsec = cnt ? std::sqrt(ss / static_cast<double>(cnt)) : 0.0;
  return r;
}

// |attitude error| / T of gyro-only propagation over the whole run (°/h).
double attitude_drift_dph(const Simulation& sim, const OrbitalCalibration& cal, bool calibrated) {
  const auto& tm = sim.telemetry;
  Quat q = sim.truth.q_I_B[0] * sim.truth.q_B_G;
  for (std::size_t i = 1; i < tm.size(); ++i) {
    const Vec3 w = calibrated ? cal.corrected(tm.omega_rads[i]) : tm.omega_rads[i];
    q = core::integrate_body_rate(q, w, tm.t_s[i] - tm.t_s[i - 1]);
  }
  const Quat q_true = sim.truth.q_I_B.back() * sim.truth.q_B_G;
  const double T = tm.t_s.back() - tm.t_s.front();
  return units::rads_to_dph(core::quat_log(q_true.conjugate() * q).norm() / T);
}

}  // namespace

Result evaluate(const ScenarioConfig& cfg, const Simulation& sim, const OrbitalCalibration& cal) {
  Result r = to_result(cal, cfg.analysis);
  const char* ax[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k) {
    r.set_truth(std::string("drift_") + ax[k], cfg.fog.drift_rads(k));
    r.set_truth(std::string("dK_") + ax[k], units::to_ppm(cfg.fog.dK(k)));
    r.set_truth(std::string("psi_") + ax[k], units::rad_to_arcsec(sim.truth.psi_rad(k)));
  }
  // Systematic rate error of the unit in its own frame, over the scenario's rate history.
  FogErrors fe = cfg.fog;
  const FogUnit model(fe, 1.0, 0);
  const Mat3 R_G_B = sim.truth.q_B_G.conjugate().toRotationMatrix();
  double sb = 0.0, sa = 0.0;
  for (const auto& w : sim.truth.omega_B) {
    const Vec3 meas = model.systematic(w);
    sb += (meas - R_G_B * w).squaredNorm();
    sa += (cal.corrected(meas) - R_G_B * w).squaredNorm();
  }
  const double nw = 3.0 * static_cast<double>(sim.truth.omega_B.size());
  const double rate_before = units::rads_to_dph(std::sqrt(sb / nw));
  const double rate_after = units::rads_to_dph(std::sqrt(sa / nw));
  const AttitudeRun att_b = bais_attitude(sim, cal, false, cfg.analysis);
  const AttitudeRun att_a = bais_attitude(sim, cal, true, cfg.analysis);
  const double psi_err = cal.psi_done ? units::rad_to_arcsec((cal.psi_rad - sim.truth.psi_rad).norm())
                                      : units::rad_to_arcsec(sim.truth.psi_rad.norm());
  json rows = json::array();
  auto row = [&](const char* name, const char* unit, double before, double after, double pg, double po) {
    rows.push_back({{"name", name},
                    {"unit", unit},
                    {"uncalibrated", before},
                    {"in_orbit_calibrated", after},
                    {"paper_after_ground", pg},
                    {"paper_after_in_orbit", po}});
  };
  row("rate error (systematic, rms per axis)", "deg/h", rate_before, rate_after, 0.12, 0.10);
  row("attitude drift, gyro only (|error|/T)", "deg/h", attitude_drift_dph(sim, cal, false),
      attitude_drift_dph(sim, cal, true), 0.21, 0.17);
  row("star-tracker orientation (|psi error|)", "arcsec", units::rad_to_arcsec(sim.truth.psi_rad.norm()),
      psi_err, 22.0, 22.0);
  row("BAIS attitude (observer, rms after settling)", "arcsec", att_b.rms_arcsec, att_a.rms_arcsec, 67.0,
      30.0);
  r.diagnostics["accuracy"] = rows;
  r.diagnostics["series"]["attitude_error"] = {{"unit", "arcsec"},
                                               {"t_s", att_a.t_s},
                                               {"uncalibrated", att_b.err_arcsec},
                                               {"calibrated", att_a.err_arcsec}};

  // Issue-7 targets.
  double drift_rel = 0.0, dk_ppm = 0.0, psi_as = 0.0;
  for (int k = 0; k < 3; ++k) {
    drift_rel =
        std::max(drift_rel, std::abs(cal.drift_rads(k) - cfg.fog.drift_rads(k)) / cfg.fog.drift_rads.norm());
    dk_ppm = std::max(dk_ppm, units::to_ppm(std::abs(cal.dK(k) - cfg.fog.dK(k))));
    psi_as = std::max(psi_as, units::rad_to_arcsec(std::abs(cal.psi_rad(k) - sim.truth.psi_rad(k))));
  }
  const bool ok_d = drift_rel <= 0.01, ok_k = cal.sf_done && dk_ppm <= 20.0,
             ok_p = cal.psi_done && psi_as <= 5.0;
  r.diagnostics["targets"] = {{"drift_max_error_fraction_of_norm", drift_rel},
                              {"drift_limit", 0.01},
                              {"drift_met", ok_d},
                              {"dK_max_error_ppm", dk_ppm},
                              {"dK_limit_ppm", 20.0},
                              {"dK_met", ok_k},
                              {"psi_max_error_arcsec", psi_as},
                              {"psi_limit_arcsec", 5.0},
                              {"psi_met", ok_p}};
  r.diagnostics["scenario"] = {{"seed", cfg.seed},
                               {"duration_s", cfg.duration_s},
                               {"samples", sim.telemetry.size()},
                               {"segment_starts_s", sim.segment_starts_s},
                               {"gyro_frame_rotation_arcsec",
                                {units::rad_to_arcsec(core::quat_log(sim.truth.q_B_G).x()),
                                 units::rad_to_arcsec(core::quat_log(sim.truth.q_B_G).y()),
                                 units::rad_to_arcsec(core::quat_log(sim.truth.q_B_G).z())}}};
  r.verdict += (ok_d && ok_k && ok_p) ? "; issue-7 targets met" : "; issue-7 targets NOT all met";
  return r;
}

Result run_scenario(const ScenarioConfig& cfg) {
  const Simulation sim = simulate(cfg);
  const OrbitalCalibration cal = calibrate_orbital(sim.telemetry, cfg.analysis);
  return evaluate(cfg, sim, cal);
}

}  // namespace fogrig::sim::orbital
