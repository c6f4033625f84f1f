// In-orbit calibration of the FOG unit against a star tracker (docs/methods/orbital.md), on telemetry
// alone (simulated or recorded): drift by the extended-state Luenberger observer, scale factor
// from 360° manoeuvres, IMU-to-star-tracker misalignment by recursive least squares.
//
// Pipeline: (1) split the telemetry into holds and manoeuvres from the gyro rates; (2) run the
// observer over everything, its drift state updated in holds only, and average Δω̂ over the
// settled part of the holds; (3) for every manoeuvre that turns ≈360° about a fixed axis u,
// compare the drift-corrected FOG rotation with the star tracker's between the holds either
// side (tracker attitudes averaged over a window and carried to the epochs by the gyro):
// k_u = Σ_k δK_k u_k², solved by least squares for δK over ≥ 3 independent axes, iterated on
// the corrected rates; (4) with ω = (I − δK̂)⁻¹(ω* − Δω̂), pair tracker samples a baseline apart:
// the tracker's rotation θ_S and the gyro's θ_G obey θ_S − θ_G = [θ_G]× ψ to first order, ψ the
// rotation of the tracker frame S from the gyro frame G (q_G_S = exp(ψ)); RLS gives ψ.
//
// Pure functions; throws std::invalid_argument naming the problem for unusable telemetry.
#pragma once

#include <string>
#include <vector>

#include "procedures/pipelines/orbital_observer.hpp"
#include "procedures/pipelines/orbital_telemetry.hpp"
#include "procedures/pipelines/result.hpp"

namespace fogrig::pipelines::orbital {

struct OrbitalOptions {
  double settle_s = 60.0;                // observer 2 % settling time → gains
  double zeta = 0.7;                     // observer damping
  double average_after_settles = 3.0;    // average Δω̂ from this many T_s into a hold (e^−12 left)
  double quiet_rate_rads = 1.745e-3;     // 0.1 °/s: below it (1 s average) the craft holds
  double min_hold_s = 10.0;              // shorter quiet gaps do not split a manoeuvre
  double sf_window_s = 20.0;             // tracker averaging window either side of a 360° turn
  double sf_angle_tolerance_rad = 0.26;  // |turn − 2π| below this (15°) marks a 360° manoeuvre
  int sf_iterations = 3;
  double rls_baseline_s = 30.0;       // tracker samples paired this far apart
  double rls_min_angle_rad = 0.0873;  // pairs turning less than 5° carry no information
  std::size_t series_points = 400;    // decimation of the diagnostic time series
};

struct Segment {
  std::size_t begin = 0, end = 0;  // sample indices [begin, end)
  double t_begin_s = 0.0, t_end_s = 0.0;
  bool manoeuvre = false;
  bool sf = false;  // a 360° scale-factor manoeuvre
  core::Vec3 axis = core::Vec3::Zero();
  double angle_rad = 0.0;  // |∫ω* dt| over the segment
};

std::vector<Segment> segment_telemetry(const Telemetry& tm, const OrbitalOptions& opt);

struct SfManoeuvre {
  double t_start_s = 0.0, t_end_s = 0.0;
  core::Vec3 axis = core::Vec3::Zero();
  double angle_rad = 0.0;
  double k_axis = 0.0;                 // first pass: total scale-factor error along the axis
  double sigma = 0.0;                  // its predicted 1σ
  std::vector<double> run_t_s, run_k;  // running estimate during the turn (figure 8)
};

struct OrbitalCalibration {
  ObserverGains gains;
  std::vector<Segment> segments;
  double sample_dt_s = 0.0;
  double st_rate_hz = 0.0;
  double arw_rad_rts = 0.0;   // per-axis white rate noise estimated from the holds
  double st_sigma_rad = 0.0;  // star-tracker noise estimated from the SF windows
  core::Vec3 drift_rads = core::Vec3::Zero(), drift_sigma = core::Vec3::Zero();
  double drift_average_s = 0.0;  // length of the settled part averaged
  bool sf_done = false;
  core::Vec3 dK = core::Vec3::Zero(), dK_sigma = core::Vec3::Zero();
  std::vector<SfManoeuvre> sf_manoeuvres;
  bool psi_done = false;
  core::Vec3 psi_rad = core::Vec3::Zero(), psi_sigma = core::Vec3::Zero();
  std::size_t rls_pairs = 0;
  double rls_residual_rad = 0.0;
  std::vector<std::string> notes;
  nlohmann::json series = nlohmann::json::object();  // decimated time series for plots

  // ω = (I − δK̂)⁻¹(ω* − Δω̂)
  core::Vec3 corrected(const core::Vec3& omega_meas) const;
};

OrbitalCalibration calibrate_orbital(const Telemetry& tm, const OrbitalOptions& opt = {});

// The result contract (pipeline "orbital"): drift_x..z (rad/s), dK_x..z (ppm), psi_x..z (″),
// diagnostics with the series, segments and gains. No truth: the caller adds it.
Result to_result(const OrbitalCalibration& cal, const OrbitalOptions& opt);

// Helpers shared with the scenario (pure).
std::vector<core::Quat> integrate_gyro(const Telemetry& tm, const OrbitalCalibration* cal);
std::vector<std::size_t> decimation_indices(std::size_t n, std::size_t points);

}  // namespace fogrig::pipelines::orbital
