// Power spectral density by Welch's method (docs/methods/noise.md): Hann window (periodic), 50 %
// overlap by default, each segment's mean removed, one-sided (bins 1…L/2−1 doubled), in
// unit²/Hz of the input — (°/h)²/Hz when the input is in °/h. Plus log-spaced decimation for
// output and the white-noise (angle random walk) level read from a band.
//
// White rate noise of one-sided PSD S (°/h)²/Hz has ADEV σ(τ) = √(S/(2τ)), so the noise density
// N = √(S/2)/60 in °/√h. Pure functions, no I/O; bad arguments throw std::invalid_argument.
// The segments' transforms run as fixed tasks (16 segments each) on the caller's executor when
// one is given, their power sums added in task order: the result does not depend on it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "core/parallel.hpp"

namespace fogrig::pipelines {

struct WelchOptions {
  std::size_t segment = 0;             // samples per segment; 0 = largest power of 2 ≤ N/8, in [16, 65536]
  double overlap = 0.5;                // fraction of a segment shared with the next, in [0, 1)
  core::Executor* executor = nullptr;  // not owned; nullptr: the calling thread
};

struct Spectrum {
  std::vector<double> f_hz;
  std::vector<double> psd;   // unit²/Hz, one-sided
  std::size_t segments = 0;  // segments averaged (0 after log_decimate)
};

Spectrum welch_psd(std::span<const double> x, double rate_hz, const WelchOptions& options = {});
// The same of a series held as raw counts: sample i is static_cast<double>(counts[i]) × scale,
// the very double a column of the store in SI holds, so the spectrum is that of the SI series.
Spectrum welch_psd(std::span<const std::int32_t> counts, double scale, double rate_hz,
                   const WelchOptions& options = {});

// Mean PSD in log-spaced frequency bands (per_decade bands per decade, empty bands dropped);
// f is the band's mean bin frequency. DC is dropped.
Spectrum log_decimate(const Spectrum& s, int per_decade);

// Median of the PSD bins with f_lo ≤ f ≤ f_hi (robust to spurs, but biased low by ~2/(3ν) for
// ν-DOF bins) and the mean (unbiased; what the noise pipeline uses). Throw when the band is empty.
double band_median(const Spectrum& s, double f_lo_hz, double f_hi_hz);
double band_mean(const Spectrum& s, double f_lo_hz, double f_hi_hz);

// Noise density (°/√h) from a one-sided white level in (°/h)²/Hz.
double noise_density_deg_rth(double white_psd_dph2_per_hz);

}  // namespace fogrig::pipelines
