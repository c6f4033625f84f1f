#include "procedures/pipelines/testing/synthetic.hpp"

#include <cmath>
#include <random>
#include <stdexcept>

#include "core/gyro_model.hpp"
#include "core/units.hpp"

namespace fogrig::pipelines {

using core::Mat3;
using core::Vec3;

SyntheticRig::SyntheticRig(const SyntheticConfig& config)
    : config_(config), table_rng_(core::channel_seed(config.seed, 0x7a61)) {
  if (!(config_.rate_hz > 0.0)) throw std::invalid_argument("synthetic: rate_hz must be > 0");
  for (std::size_t j = 0; j < config_.gyros.size(); ++j) {
    const int g = static_cast<int>(j) + 1;
    axes_.push_back(core::sensitive_axis(g, config_.misalignment));
    coils_.push_back(core::coil_direction(g, axes_.back(), config_.gyros[j].mag_dir_deg));
    core::NoiseParams p = config_.noise ? core::noise_params(config_.gyros[j]) : core::NoiseParams{};
    noise_.emplace_back(p, 1.0 / config_.rate_hz, core::channel_seed(config_.seed, j));
  }
}

void SyntheticRig::sample(SegmentData& seg, const Vec3& omega_P, const Vec3& field_P, double temp_c,
                          double grad) {
  for (std::size_t j = 0; j < axes_.size(); ++j) {
    const double w =
        core::gyro_output_rads(config_.gyros[j], axes_[j], coils_[j], omega_P, field_P, temp_c, grad);
    seg.rate_rads[j].push_back(noise_[j].sample(w));
    if (!seg.temp_c.empty()) seg.temp_c[j].push_back(static_cast<float>(temp_c));
  }
}

SegmentData SyntheticRig::static_segment(const std::string& label, Setup setup, double azimuth_deg,
                                         double duration_s, bool shield, double temp_c,
                                         double grad_c_per_min) {
  SegmentData seg;
  seg.label = label;
  seg.kind = "static";
  seg.conditions.setup = setup;
  seg.conditions.azimuth_deg = azimuth_deg;
  seg.conditions.shield = shield;
  seg.rate_rads.assign(axes_.size(), {});
  const Mat3 R_P_L = R_L_P_setup(setup, units::deg_to_rad(azimuth_deg)).transpose();
  const Vec3 omega_P = R_P_L * core::earth_rate_L(config_.site);
  const Vec3 field_P = R_P_L * config_.field_L_tesla / (shield ? config_.shield_attenuation : 1.0);
  const auto n = static_cast<std::size_t>(std::llround(duration_s * config_.rate_hz));
  for (auto& ch : seg.rate_rads) ch.reserve(n);
  for (std::size_t k = 0; k < n; ++k) sample(seg, omega_P, field_P, temp_c, grad_c_per_min);
  return seg;
}

SegmentData SyntheticRig::motion_segment(const std::string& label, const std::string& kind, Setup setup,
                                         double psi0_deg, double rate_dps, double angle_deg, double temp_c) {
  if (rate_dps == 0.0) throw std::invalid_argument("synthetic: motion segment needs a non-zero rate");
  SegmentData seg;
  seg.label = label;
  seg.kind = kind;
  seg.conditions.setup = setup;
  seg.conditions.azimuth_deg = psi0_deg;
  seg.conditions.rate_dps = rate_dps;
  seg.conditions.turn_deg = angle_deg;
  seg.rate_rads.assign(axes_.size(), {});
  const double w_t = units::dps_to_rads(rate_dps);
  const double dt = 1.0 / config_.rate_hz;
  const auto n = static_cast<std::size_t>(std::llround(angle_deg / rate_dps * config_.rate_hz));
  const Vec3 up = up_axis_P(setup);
  const Vec3 earth_L = core::earth_rate_L(config_.site);
  const double psi0 = units::deg_to_rad(psi0_deg);
  const bool table_errors = kind == "rate";
  const double sigma = table_errors ? config_.table_rate_stability_ppm * 1e-6 : 0.0;
  const double phi = std::exp(-dt / config_.table_rate_tau_s);
  std::normal_distribution<double> gauss(0.0, 1.0);
  if (table_errors && config_.rate_readback_at_start) seg.conditions.rate_dps = rate_dps * (1.0 + table_eps_);
  for (auto& ch : seg.rate_rads) ch.reserve(n);
  double turned = 0;  // rad, the table's true angle from the first sample
  for (std::size_t k = 0; k < n; ++k) {
    const double w = w_t * (1.0 + (sigma > 0 ? table_eps_ : 0.0));
    // Mid-interval attitude: the Earth-rate part of the increment to O((ω_t T0)²/24).
    const double psi = psi0 - (turned + 0.5 * w * dt);
    const Mat3 R_P_L = R_L_P_setup(setup, psi).transpose();
    const Vec3 omega_P = R_P_L * earth_L + w * up;
    sample(seg, omega_P, R_P_L * config_.field_L_tesla, temp_c, 0.0);
    turned += w * dt;
    if (sigma > 0) table_eps_ = phi * table_eps_ + sigma * std::sqrt(1 - phi * phi) * gauss(table_rng_);
  }
  if (table_errors && config_.table_encoder_noise_arcsec >= 0) {
    std::normal_distribution<double> reading(0.0, config_.table_encoder_noise_arcsec / 3600.0);
    seg.start_s = clock_s_;
    seg.conditions.table_angle_deg = units::rad_to_deg(turned) + reading(table_rng_) - reading(table_rng_);
    seg.conditions.table_angle_start_s = clock_s_;
    seg.conditions.table_angle_end_s = clock_s_ + static_cast<double>(n) * dt;
    clock_s_ += static_cast<double>(n) * dt;
  }
  return seg;
}

SegmentData SyntheticRig::thermal_segment(const std::string& label, double duration_s,
                                          const std::function<double(double)>& temp_c, double temp_level_c,
                                          double grad_level_c_per_min) {
  SegmentData seg;
  seg.label = label;
  seg.kind = "thermal";
  seg.conditions.setup = Setup::z_up;
  seg.conditions.azimuth_deg = 0.0;
  seg.conditions.temp_level_c = temp_level_c;
  seg.conditions.grad_level_c_per_min = grad_level_c_per_min;
  seg.rate_rads.assign(axes_.size(), {});
  seg.temp_c.assign(axes_.size(), {});
  const Vec3 omega_P = R_L_P_setup(Setup::z_up, 0.0).transpose() * core::earth_rate_L(config_.site);
  const Vec3 field_P = config_.field_L_tesla;
  const double dt = 1.0 / config_.rate_hz;
  const auto n = static_cast<std::size_t>(std::llround(duration_s * config_.rate_hz));
  for (std::size_t k = 0; k < n; ++k) {
    const double t = (static_cast<double>(k) + 0.5) * dt;
    const double temp = temp_c(t);
    const double grad_per_min = (temp_c(t + 0.5) - temp_c(t - 0.5)) * 60.0;  // central difference, 1 s
    sample(seg, omega_P, field_P, temp, grad_per_min);
  }
  return seg;
}

}  // namespace fogrig::pipelines
