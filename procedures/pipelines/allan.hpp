// Overlapping Allan deviation (docs/methods/noise.md) — the allantools `oadev` / Stable32 "Overlapping
// Allan" estimator on the integrated angle (phase), with equivalent degrees of freedom and
// χ² confidence intervals.
//
// Input is a rate series y_i (any unit: rad/s, °/h, fractional frequency) sampled at rate_hz;
// the deviation comes back in the same unit. The phase is x_0 = 0, x_{k+1} = x_k + (y_k − ȳ)·τ0
// (the mean rate is removed first: it does not change the ADEV and keeps x small), and for
// τ = m·τ0
//     σ²(τ) = Σ_{i=0}^{n−1} (x_{i+2m} − 2x_{i+m} + x_i)² / (2 m² τ0² n),   n = N_x − 2m,
// with N_x = N_y + 1 phase points (n is allantools' and Stable32's "#" column).
//
// Pure functions, no I/O, no shared state: safe to call from any thread. They start no threads:
// the long loops run as fixed tasks on the caller's `core::Executor` when one is given
// (AllanOptions::executor), else on the calling thread; the result is bit-identical either way.
// Bad arguments
// (rate_hz ≤ 0, too few samples, an unknown τ-set name) throw std::invalid_argument naming
// the problem.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/parallel.hpp"

namespace fogrig::pipelines {

// Which averaging times: allantools' names. octave: m = 1, 2, 4, …; decade: m = 1, 2, 4 × 10^k;
// all: every m; list: the given τ in seconds, rounded to m = round(τ·rate_hz). In every case m is
// kept only while n = N_x − 2m ≥ 2 (allantools drops n ≤ 1), duplicates removed, sorted.
struct TauSpec {
  enum class Kind { octave, decade, all, list };
  Kind kind = Kind::octave;
  std::vector<double> taus_s;  // only for Kind::list

  // "octave" | "decade" | "all" | "0.1,1,10" (seconds). Throws std::invalid_argument.
  static TauSpec parse(std::string_view text);
};

// Averaging factors m for a rate series of n_rate samples (N_x = n_rate + 1 phase points).
std::vector<std::int64_t> averaging_factors(const TauSpec& spec, std::size_t n_rate, double rate_hz);

// Power-law noise exponent α of the frequency (rate) PSD S_y(f) ∝ f^α: +2 white PM
// (quantization), +1 flicker PM, 0 white FM (angle random walk), −1 flicker FM (bias
// instability), −2 random-walk FM (rate random walk).
enum class EdfMethod {
  greenhall,  // Greenhall & Riley (2004) exact EDF for the overlapping ADEV (as Stable32/allantools)
  simple      // Howe, Allan & Barnes (1981) / NIST SP 1065 Table 5 approximations (`edf_simple`)
};

struct AllanOptions {
  TauSpec taus;
  double confidence = 0.682689492137086;  // two-sided, erf(1/√2) = "1σ" (68.3 %)
  bool confidence_intervals = true;       // false: only τ, σ, n (the fastest path)
  EdfMethod edf = EdfMethod::greenhall;
  // Noise type for the EDF: identified per τ by the lag-1 autocorrelation of the phase
  // (Riley & Greenhall 2004) while ≥ 30 decimated points remain, else by the B1 ratio; where
  // fewer than 100 decimated points remain, α is capped at max(previous τ's α, 0) (a short
  // series cannot prove PM noise at long τ, and a wrong PM guess would claim EDF ~n);
  // when identify_noise is false, `assume_alpha` (one of +2…−2) is used at every τ.
  bool identify_noise = true;
  int assume_alpha = 0;
  // Where the second-difference sums, the phase and the per-τ noise identification run: the
  // caller's executor (not owned; series of ≥ 2^20 samples split into tasks on it), or the
  // calling thread only (nullptr, the default). The result does not depend on it.
  core::Executor* executor = nullptr;
};

struct AllanPoint {
  double tau_s = 0.0;
  std::int64_t m = 0;  // averaging factor, τ = m/rate_hz
  std::int64_t n = 0;  // number of second differences summed (N_x − 2m)
  double adev = 0.0;   // σ(τ), unit of the input
  int alpha = 0;       // noise exponent used for the EDF
  double edf = 0.0;    // equivalent degrees of freedom (0 when CIs are off)
  double ci_lo = 0.0;  // σ·√(edf/χ²_{1−p/2}); equals adev when CIs are off
  double ci_hi = 0.0;  // σ·√(edf/χ²_{p/2})
};

struct AllanCurve {
  double rate_hz = 0.0;
  std::size_t n_samples = 0;  // rate samples N_y
  std::vector<AllanPoint> points;
};

// The overlapping ADEV of a rate series. Needs at least 3 samples.
AllanCurve overlapping_adev(std::span<const double> rate, double rate_hz, const AllanOptions& options = {});
// The same of a series held as raw counts: sample i is static_cast<double>(counts[i]) × scale (the
// double a column of the store in SI holds), so the curve is bit-identical to that of the SI
// series, at half its memory.
AllanCurve overlapping_adev(std::span<const std::int32_t> counts, double scale, double rate_hz,
                            const AllanOptions& options = {});

// --- building blocks (exposed for tests and the benchmark) ----------------------------------

// Phase (integrated, mean removed) of a rate series: N_y + 1 values, x_0 = 0, unit·s.
std::vector<double> phase_from_rate(std::span<const double> rate, double rate_hz);

// Σ (x_{i+2m} − 2x_{i+m} + x_i)² over i < N_x − 2m, with compensated (blocked, long double)
// accumulation. Requires N_x ≥ 2m + 1.
long double second_difference_sum(std::span<const double> phase, std::int64_t m);
// The same for several m at once, in cache-friendly block-major passes shared by up to 24 m,
// as fixed chunks on `executor` (nullptr: the calling thread); same order as ms. The result does
// not depend on the executor (fixed chunks, added in order).
std::vector<long double> second_difference_sums(std::span<const double> phase,
                                                std::span<const std::int64_t> ms,
                                                core::Executor* executor = nullptr);

// Noise exponent α ∈ [−2, 2] at averaging factor m by the lag-1 autocorrelation of the phase
// decimated by m (quadratic detrend, up to two differences), as Stable32 / allantools
// `autocorr_noise_id`, on at most the first 2^17 decimated points. Returns false when fewer than
// 30 decimated points are available.
bool identify_alpha_lag1(std::span<const double> phase, std::int64_t m, int& alpha);

// Fallback for long τ (Stable32 does the same): Barnes' B1 ratio, the sample variance of the
// N = ⌊(N_x − 1)/m⌋ non-overlapping τ-averages over the Allan variance at τ, compared with its
// expectation B1(N, μ) for μ ∈ {−2, −1, 0, 1} (boundaries at the geometric means). μ = −2 (white
// or flicker PM) is reported as α = +2. `avar_phase` is σ²(τ)·τ² (phase units²). False when
// N < 2.
bool identify_alpha_b1(std::span<const double> phase, std::int64_t m, double avar_phase, int& alpha);

// EDF of the overlapping ADEV for noise α, averaging factor m, N phase points.
double edf_oadev_greenhall(int alpha, std::int64_t m, std::int64_t n_phase);
double edf_simple(int alpha, std::int64_t m, std::int64_t n_phase);

// χ² confidence interval of a deviation with `edf` degrees of freedom (NIST SP 1065 eq. 45).
struct Interval {
  double lo, hi;
};
Interval chi2_interval(double deviation, double edf, double confidence);

}  // namespace fogrig::pipelines
