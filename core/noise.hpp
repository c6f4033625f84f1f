// Seeded gyro noise generator (docs/methods/conventions.md): white rate noise (ARW), bias instability as a
// sum of first-order Gauss–Markov terms (flicker approximation, two terms per decade of
// correlation time), rate random walk and angle quantization. Reproducible from its seed.
// Not thread-safe: one generator per gyro channel, used by one thread.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

namespace fogrig::core {

struct NoiseParams {
  double arw_rad_rts = 0.0;            // N, rad/√s
  double bias_instability_rads = 0.0;  // B, rad/s (ADEV floor ≈ 0.6643·B)
  double rrw_rad_s_rts = 0.0;          // K, rad/s/√s
  double quant_rad = 0.0;              // Q, rad (angle quantization step is Q·√12)
  double bi_tau_min_s = 0.2;           // range of the Gauss–Markov correlation times
  double bi_tau_max_s = 3.0e4;
};

// The Gauss–Markov terms by which GyroNoise approximates flicker noise of bias instability B
// (rad/s or any rate unit; the variances come out in its square): correlation times τ_k from
// tau_min_s, two per decade, up to tau_max_s, each of standard deviation q = B·√(Δ/π)
// (Δ = ln 10 / 2, the spacing in ln τ), so the sum has the one-sided PSD ≈ B²/(π f) between
// the corners and the Allan floor ≈ 0.6643·B. Pipelines use it to model what the bias
// instability does to a mean.
struct GaussMarkovTerm {
  double tau_s;
  double sigma;  // in the unit of bias_instability
};
std::vector<GaussMarkovTerm> flicker_terms(double bias_instability, double tau_min_s, double tau_max_s);

// Covariance of the means of a unit-variance first-order Gauss–Markov process (correlation
// time tau_s) over two intervals of lengths t1_s and t2_s, the second starting gap_s ≥ 0 after
// the first ends (gap_s < 0: the same interval, t1_s = t2_s). Continuous-time formula.
double gauss_markov_mean_covariance(double tau_s, double t1_s, double t2_s, double gap_s);

class GyroNoise {
 public:
  GyroNoise(const NoiseParams& params, double dt_s, std::uint64_t seed);

  // The measured rate (rad/s) for the true rate over the next sample interval: the true rate
  // plus noise, with the integrated angle quantized when Q > 0.
  double sample(double true_rate_rads);

  // Noise alone (no quantization), rad/s.
  double noise_rads();

 private:
  struct GaussMarkov {
    double phi;    // exp(−dt/τ)
    double drive;  // σ·√(1 − φ²)
    double x;
  };
  NoiseParams params_;
  double dt_s_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  std::vector<GaussMarkov> gm_;
  double rrw_state_ = 0.0;
  double angle_ = 0.0;            // integrated rate, rad
  double quantized_angle_ = 0.0;  // last output angle, rad
};

// Derives a per-channel seed from a run seed and a channel number (splitmix64).
std::uint64_t channel_seed(std::uint64_t seed, std::uint64_t channel);

}  // namespace fogrig::core
