#include "sim/orbital/orbital_sensors.hpp"

#include <cmath>
#include <stdexcept>

namespace fogrig::sim::orbital {

namespace {
core::GyroNoise make_noise(const FogErrors& e, double dt_s, std::uint64_t seed, int ch) {
  core::NoiseParams p;
  p.arw_rad_rts = e.arw_rad_rts;
  p.bias_instability_rads = e.bias_instability_rads;
  return core::GyroNoise(p, dt_s, core::channel_seed(seed, static_cast<std::uint64_t>(ch)));
}
}  // namespace

FogUnit::FogUnit(const FogErrors& e, double dt_s, std::uint64_t seed)
    : e_(e),
      axes_(fog_axes()),
      pinv_(fog_pinv(axes_)),
      noise_{make_noise(e, dt_s, seed, 0), make_noise(e, dt_s, seed, 1), make_noise(e, dt_s, seed, 2),
             make_noise(e, dt_s, seed, 3)} {
  if (!(dt_s > 0.0)) throw std::invalid_argument("fog unit: sample interval must be > 0");
}

Vec3 FogUnit::systematic(const Vec3& omega_B) const {
  const Mat3 err = -Mat3(e_.dK.asDiagonal()) + e_.dPsi;
  return omega_B + err * omega_B + e_.drift_rads;
}

Vec4 FogUnit::measure(const Vec3& omega_B) {
  const Vec3 w = systematic(omega_B);
  Vec4 g = axes_ * w;
  for (int j = 0; j < 4; ++j) g(j) += noise_[static_cast<std::size_t>(j)].noise_rads();
  return g;
}

StarTracker::StarTracker(const StarTrackerParams& p, std::uint64_t seed)
    : p_(p), q_B_S_(core::quat_exp(p.misalignment_rad)), rng_(seed) {
  if (!(p_.rate_hz > 0.0)) throw std::invalid_argument("star tracker: rate_hz must be > 0");
  if (p_.boresight_B.norm() < 1e-9) throw std::invalid_argument("star tracker: boresight is zero");
  const Vec3 b = p_.boresight_B.normalized();
  Vec3 e1 = b.unitOrthogonal();
  Vec3 e2 = b.cross(e1);
  R_noise_.col(0) = e1;
  R_noise_.col(1) = e2;
  R_noise_.col(2) = b;
}

std::optional<Quat> StarTracker::measure(double t_s, const Quat& q_I_B, const Vec3& omega_B) {
  const double dt = std::max(0.0, t_s - last_t_s_);
  last_t_s_ = t_s;
  // Draw the noise every sample so that the stream does not depend on the outages.
  const Vec3 n(normal_(rng_), normal_(rng_), normal_(rng_) * p_.roll_noise_factor);
  const double u = uniform_(rng_);
  const double v = uniform_(rng_);
  if (t_s >= outage_until_s_ && p_.outages_per_h > 0.0 && u < p_.outages_per_h * dt / 3600.0)
    outage_until_s_ = t_s - p_.outage_mean_s * std::log(1.0 - v);
  if (t_s < outage_until_s_) return std::nullopt;
  if (omega_B.norm() > p_.max_rate_rads) return std::nullopt;
  const Vec3 xi = R_noise_ * (n * p_.noise_rad);
  return (q_I_B * q_B_S_ * core::quat_exp(xi)).normalized();
}

}  // namespace fogrig::sim::orbital
