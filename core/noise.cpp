#include "core/noise.hpp"

#include <cmath>
#include <numbers>

namespace fogrig::core {

namespace {
constexpr int kTermsPerDecade = 2;
}

GyroNoise::GyroNoise(const NoiseParams& params, double dt_s, std::uint64_t seed)
    : params_(params), dt_s_(dt_s), rng_(seed) {
  if (params_.bias_instability_rads > 0.0)
    for (const auto& t :
         flicker_terms(params_.bias_instability_rads, params_.bi_tau_min_s, params_.bi_tau_max_s)) {
      const double phi = std::exp(-dt_s_ / t.tau_s);
      gm_.push_back({phi, t.sigma * std::sqrt(1.0 - phi * phi), t.sigma * normal_(rng_)});
    }
}

std::vector<GaussMarkovTerm> flicker_terms(double bias_instability, double tau_min_s, double tau_max_s) {
  // One-sided flicker PSD S(f) = B²/(π f) gives σ_Allan = 0.6643·B (IEEE 952). A sum of
  // Gauss–Markov terms of equal variance q² with log-spaced τ (spacing Δ in ln τ) has the
  // PSD ≈ q²/(Δ f) in between, hence q² = Δ·B²/π.
  std::vector<GaussMarkovTerm> v;
  if (bias_instability <= 0.0 || tau_min_s <= 0.0) return v;
  const double delta = std::log(10.0) / kTermsPerDecade;
  const double q = bias_instability * std::sqrt(delta / std::numbers::pi);
  for (double tau = tau_min_s; tau <= tau_max_s * 1.0001; tau *= std::exp(delta)) v.push_back({tau, q});
  return v;
}

double gauss_markov_mean_covariance(double tau_s, double t1_s, double t2_s, double gap_s) {
  if (gap_s < 0.0) {
    // (1/T²)∫∫ e^{−|t−s|/τ} = 2 (x − 1 + e^{−x}) / x², x = T/τ; series below 1e-3.
    const double x = t1_s / tau_s;
    if (x < 1e-3) return 1.0 - x / 3.0 + x * x / 12.0;
    return 2.0 * (x + std::expm1(-x)) / (x * x);
  }
  // (1/(T1 T2)) ∫_0^T1 ∫_0^T2 e^{−(T1 − t + g + s)/τ} = τ² e^{−g/τ} (1 − e^{−T1/τ})(1 − e^{−T2/τ}) / (T1 T2).
  return tau_s * tau_s * std::exp(-gap_s / tau_s) * std::expm1(-t1_s / tau_s) * std::expm1(-t2_s / tau_s) /
         (t1_s * t2_s);
}

double GyroNoise::noise_rads() {
  double n = 0.0;
  if (params_.arw_rad_rts > 0.0) n += params_.arw_rad_rts / std::sqrt(dt_s_) * normal_(rng_);
  for (auto& g : gm_) {
    g.x = g.phi * g.x + g.drive * normal_(rng_);
    n += g.x;
  }
  if (params_.rrw_rad_s_rts > 0.0) {
    rrw_state_ += params_.rrw_rad_s_rts * std::sqrt(dt_s_) * normal_(rng_);
    n += rrw_state_;
  }
  return n;
}

double GyroNoise::sample(double true_rate_rads) {
  const double rate = true_rate_rads + noise_rads();
  if (params_.quant_rad <= 0.0) return rate;
  const double step = params_.quant_rad * std::sqrt(12.0);
  angle_ += rate * dt_s_;
  const double q = std::round(angle_ / step) * step;
  const double out = (q - quantized_angle_) / dt_s_;
  quantized_angle_ = q;
  return out;
}

std::uint64_t channel_seed(std::uint64_t seed, std::uint64_t channel) {
  std::uint64_t z = seed + 0x9E3779B97F4A7C15ULL * (channel + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

}  // namespace fogrig::core
