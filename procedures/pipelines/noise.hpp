// IEEE Std 952 noise coefficients from an Allan-deviation curve, and the `noise` pipeline
// (docs/methods/noise.md): per gyro the overlapping ADEV with confidence intervals, the coefficients
// Q (quantization), N (angle random walk), B (bias instability), K (rate random walk),
// R (rate ramp), a Welch PSD and the noise density.
//
// Coefficients are computed two ways:
//  * slope reading (IEEE 952 Annex C): a line of the term's slope fitted (fixed slope, EDF
//    weights) through the longest run of points whose local log-log slope is within ±0.2 of it,
//    read at τ = √3 s (Q, slope −1), 1 s (N, −½), 3 s (K, +½), √2 s (R, +1); B = σ_min/0.6643.
//    NaN when no such run exists.
//  * the fit (what the pipeline reports): noise_fit.hpp — GLS with the full covariance of the
//    AVAR estimates, model chosen by AIC, a standard error and a 95 % upper bound per term.
//
// The curve may be in any rate unit U; coefficients come back in U·s (Q), U·√s (N), U (B),
// U/√s (K), U/s (R) — in SI when the curve is in rad/s. Pure functions, thread-safe, no I/O.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "core/default_init.hpp"
#include "procedures/pipelines/allan.hpp"
#include "procedures/pipelines/noise_fit.hpp"
#include "procedures/pipelines/psd.hpp"
#include "procedures/pipelines/result.hpp"

namespace fogrig::pipelines {

NoiseCoefficients read_slopes(const AllanCurve& curve);

// Coefficients in the reporting units: ″, °/√h, °/h, °/h/√h, °/h/h, from SI (rad/s curve).
NoiseCoefficients to_report_units(const NoiseCoefficients& si);

struct NoiseOptions {
  TauSpec taus;  // octave by default
  EdfMethod edf = EdfMethod::greenhall;
  WelchOptions welch;               // segment 0 = automatic; its executor defaults to `executor`
  int psd_points_per_decade = 20;   // log-spaced decimation of the PSD for output
  double white_band_lo_hz = 1.0;    // band of the white-noise level (mean of the Welch bins);
  double white_band_hi_frac = 0.4;  // upper edge as a fraction of rate_hz
  // Where the ADEV's long loops run (allan.hpp, AllanOptions::executor): the caller's executor,
  // not owned, or the calling thread (nullptr). The result does not depend on it.
  core::Executor* executor = nullptr;
};

// A series as the store holds it: sample i is static_cast<double>(counts[i]) × scale, the very
// double of the store's SI column (storage::SampleColumns::rate_counts), at half its memory.
struct CountSeries {
  core::CountColumn counts;
  double scale = 1.0;  // SI per count
};

struct NoiseInput {
  double rate_hz = 200.0;
  std::vector<std::string> names;               // "g1".."g4": parameter suffixes
  std::vector<std::vector<double>> rates_rads;  // one rate series (rad/s) per name
  // Or, when rates_rads is empty, one series of counts per name (count × scale in rad/s): the
  // results are bit-identical to those of the SI series.
  std::vector<CountSeries> rate_counts;
  // Accelerometers (the launch-vehicle unit's a1..a3), m/s²: not gyros, so no Q/N/B/K/R in
  // gyro units. Each gets, from the same ADEV model fit of its series in m/s², N_<a> — the
  // white-noise density, µg/√Hz (= velocity random walk; ×0.0005884 gives m/s/√h) — and B_<a>,
  // the bias instability in µg; its Allan curve (µg) is in diagnostics.accelerometers.<a>.
  std::vector<std::string> accel_names;
  std::vector<std::vector<double>> accels_mps2;
  std::vector<CountSeries> accel_counts;  // or, when accels_mps2 is empty, as counts (m/s²)
  NoiseOptions options;
};

// The `noise` pipeline. Parameters Q_<g> N_<g> B_<g> K_<g> R_<g> per gyro (units "arcsec",
// "deg/rth", "deg/h", "deg/h/rth", "deg/h/h"; the fit, with std_error where the term is active);
// diagnostics.gyros.<g> hold the ADEV curve (°/h), the slope-read values, the PSD ((°/h)²/Hz)
// and the noise density (°/√h); accelerometers as NoiseInput says. Truth is set by the caller
// (Result::set_truth). Throws std::invalid_argument when names and series disagree (or both
// SI and count series are given for the gyros, or for the accelerometers) or a series is too short. Taken by
// value: each series is released once analysed, so a caller that moves its input in holds at most one series'
// working buffers beyond the series themselves.
Result run_noise(NoiseInput input);

}  // namespace fogrig::pipelines
