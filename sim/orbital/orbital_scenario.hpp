// The in-orbit calibration scenario of `fogrig orbit-sim` (docs/methods/orbital.md): simulate the
// spacecraft with its FOG unit and star tracker through the calibration manoeuvres, run the
// calibration on the telemetry alone, and compare with the injected truth.
//
// Schedule: inertial hold (hold_s) pointing the star tracker at the reference star, then for
// each of three axes orthogonal to the boresight, 60° apart (so that u_k² has rank 3 and every
// axis gets its scale factor — one boresight cannot be orthogonal to all three body axes), a
// +360° and a −360° turn (a residual drift cancels in the pair), each followed by a hold
// (post_hold_s), then hold until duration_s.
//
// Config (JSON; omitted keys take the defaults below = the paper's §9 values; an unknown key is
// an error naming it): seed, duration_s, drift_rad_s[3], dK[3], gyro_misalignment[3][3] (δΨ_ω),
// gyro_arw_deg_rth, gyro_bias_instability_dph, gyro_rate_hz, st_misalignment_arcsec[3],
// st_noise_arcsec, st_roll_noise_factor, st_rate_hz, st_max_rate_dps, st_outages_per_h,
// st_outage_mean_s, st_boresight[3], reference_star {ra_deg, dec_deg}, hold_s, post_hold_s,
// manoeuvre_rate_dps, manoeuvre_acc_dps2, spacecraft {inertia_kgm2[3], torque_limit_nm, flex},
// observer {settle_s, zeta}, analysis {rls_baseline_s, sf_window_s, series_points}.
// Pure: no I/O, no clocks.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>

#include "procedures/pipelines/orbital_calibration.hpp"
#include "sim/orbital/orbital_sensors.hpp"
#include "sim/orbital/orbital_spacecraft.hpp"

namespace fogrig::sim::orbital {

using pipelines::Result;

struct ScenarioConfig {
  std::uint64_t seed = 42;
  double duration_s = 2400.0;
  FogErrors fog;  // defaults set by paper_defaults()
  double gyro_arw_deg_rth = 0.005;
  double gyro_bias_instability_dph = 0.0;
  double gyro_rate_hz = 200.0;
  Vec3 st_misalignment_arcsec = Vec3(30.0, -20.0, 45.0);
  double st_noise_arcsec = 5.0;
  double st_roll_noise_factor = 1.0;
  double st_rate_hz = 5.0;
  double st_max_rate_dps = 3.0;
  double st_outages_per_h = 2.0;
  double st_outage_mean_s = 20.0;
  Vec3 st_boresight = Vec3(1.0, 1.0, 1.0).normalized();
  double star_ra_deg = 279.2347;  // Vega
  double star_dec_deg = 38.7837;
  double hold_s = 600.0;
  double post_hold_s = 60.0;
  double manoeuvre_rate_dps = 2.0;
  double manoeuvre_acc_dps2 = 0.05;
  SpacecraftParams spacecraft = SpacecraftParams::typical();
  OrbitalOptions analysis;

  static ScenarioConfig paper_defaults();
  // Throws std::invalid_argument naming the key (unknown key, wrong type or size, bad value).
  static ScenarioConfig from_json(const nlohmann::json& j);
  // The three turn axes (body, unit) orthogonal to the boresight.
  std::vector<Vec3> sf_axes() const;
  // Time the schedule needs before the final hold (s).
  double schedule_s() const;
  // Throws std::invalid_argument naming the key when the values cannot work together.
  void validate() const;
};

struct Truth {
  std::vector<Quat> q_I_B;    // per telemetry sample
  std::vector<Vec3> omega_B;  // mean true body rate over the interval ending at the sample
  Quat q_B_G, q_B_S;          // gyro-triad and star-tracker frames in the body
  Vec3 psi_rad;               // log(q_B_G⁻¹ ∘ q_B_S): what the RLS estimates
};

struct Simulation {
  Telemetry telemetry;
  Truth truth;
  std::vector<double> segment_starts_s;
};

Simulation simulate(const ScenarioConfig& cfg);

// Truth added to the contract parameters, the BAIS accuracy table (before/after in-orbit
// calibration beside docs/methods/orbital.md, accuracy figures), attitude-error series and the issue-7 target
// check.
Result evaluate(const ScenarioConfig& cfg, const Simulation& sim, const OrbitalCalibration& cal);

// simulate → calibrate_orbital → evaluate.
Result run_scenario(const ScenarioConfig& cfg);

}  // namespace fogrig::sim::orbital
