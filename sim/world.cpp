#include "sim/world.hpp"

#include <cmath>
#include <random>

#include "core/earth.hpp"
#include "core/geomagnetic.hpp"
#include "core/gyro_model.hpp"
#include "core/units.hpp"

namespace fogrig::sim {

namespace {

core::GyroNoise make_noise(const SimConfig& c, int gyro) {
  return core::GyroNoise(core::noise_params(c.gyro_error_model(gyro)), 1.0 / c.imu.rate_hz,
                         core::channel_seed(c.seed, static_cast<std::uint64_t>(gyro)));
}

core::GyroNoise make_accel_noise(const SimConfig& c, int accel) {
  // White noise: GyroNoise's N term with the density in (m/s²)/√Hz gives σ = N·√rate per sample.
  core::NoiseParams p;
  p.arw_rad_rts = c.imu.accels[static_cast<std::size_t>(accel - 1)].noise_ug_rthz * 9.80665e-6;
  return core::GyroNoise(p, 1.0 / c.imu.rate_hz,
                         core::channel_seed(c.seed, static_cast<std::uint64_t>(100 + accel)));
}

}  // namespace

double normal_gravity_mps2(const core::Site& site) {
  const double s2 = std::sin(site.lat_rad) * std::sin(site.lat_rad);
  const double g0 = 9.7803253359 * (1.0 + 0.00193185265241 * s2) / std::sqrt(1.0 - 0.00669437999013 * s2);
  return g0 - 3.086e-6 * site.height_m;
}

core::Vec3 WorldState::field_P_tesla(double shield_attenuation) const {
  const core::Vec3 b = R_L_P.transpose() * (field_L_tesla + coil_field_L_tesla);
  return shielded ? core::Vec3(b / shield_attenuation) : b;
}

core::Vec3 model_field_L(const SimConfig& config) {
  if (config.magnetic.model == "none") return core::Vec3::Zero();
  core::DipoleModel m;
  m.pole_lat_rad = units::deg_to_rad(config.magnetic.pole_lat_deg);
  m.pole_lon_rad = units::deg_to_rad(config.magnetic.pole_lon_deg);
  m.b0_tesla = units::nt_to_tesla(config.magnetic.b0_nt);
  return core::dipole_field_L(m, config.site_si());
}

World::World(SimConfig config)
    : config_(std::move(config)),
      dt_s_(1.0 / config_.imu.rate_hz),
      site_(config_.site_si()),
      earth_rate_L_(core::earth_rate_L(site_)),
      noise_{make_noise(config_, 1), make_noise(config_, 2), make_noise(config_, 3), make_noise(config_, 4)},
      accel_noise_{make_accel_noise(config_, 1), make_accel_noise(config_, 2), make_accel_noise(config_, 3)},
      gravity_mps2_(normal_gravity_mps2(site_)) {
  const core::Misalignment m = config_.misalignment_rad();
  for (int j = 1; j <= 4; ++j) {
    errors_[j - 1] = config_.gyro_error_model(j);
    axes_[j - 1] = core::sensitive_axis(j, m);
    coils_[j - 1] = core::coil_direction(j, axes_[j - 1], errors_[j - 1].mag_dir_deg);
  }
  state_.R_L_P = core::R_L_P_level(units::deg_to_rad(config_.turntable.zero_azimuth_deg));
  state_.temp_c = config_.chamber.ambient_c;
  state_.field_L_tesla = model_field_L(config_);
  power_ups_ = -1;
  power_up();
}

void World::power_up() {
  std::lock_guard lock(mutex_);
  ++power_ups_;
  const double sigma = config_.imu.bias_turn_on_sigma_dph;
  std::mt19937_64 rng(core::channel_seed(config_.seed, 200 + static_cast<std::uint64_t>(power_ups_)));
  for (auto& b : turn_on_bias_dph_) {
    // Box–Muller from the raw generator (no std distribution: the same draws on every platform).
    const double u1 = (static_cast<double>(rng() >> 11) + 1.0) * 0x1.0p-53;  // (0, 1]
    const double u2 = static_cast<double>(rng() >> 11) * 0x1.0p-53;
    b = sigma * std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * units::kPi * u2);
  }
}

std::array<double, 4> World::turn_on_bias_dph() const {
  std::lock_guard lock(mutex_);
  return turn_on_bias_dph_;
}

int World::power_ups() const {
  std::lock_guard lock(mutex_);
  return power_ups_;
}

void World::set_state(const WorldState& s) {
  std::lock_guard lock(mutex_);
  state_ = s;
}
void World::set_attitude(const core::Mat3& R_L_P) {
  std::lock_guard lock(mutex_);
  state_.R_L_P = R_L_P;
}
void World::set_level_azimuth(double azimuth_rad) { set_attitude(core::R_L_P_level(azimuth_rad)); }
void World::set_rotation_rate(const core::Vec3& omega_rel_P) {
  std::lock_guard lock(mutex_);
  state_.omega_rel_P = omega_rel_P;
}
void World::set_temperature(double temp_c, double temp_rate_c_per_s) {
  std::lock_guard lock(mutex_);
  state_.temp_c = temp_c;
  state_.temp_rate_c_per_s = temp_rate_c_per_s;
}
void World::set_shielded(bool shielded) {
  std::lock_guard lock(mutex_);
  state_.shielded = shielded;
}
void World::set_field_L(const core::Vec3& field_L_tesla) {
  std::lock_guard lock(mutex_);
  state_.field_L_tesla = field_L_tesla;
}
WorldState World::state() const {
  std::lock_guard lock(mutex_);
  return state_;
}
void World::set_pre_sample_hook(PreSampleHook hook) {
  std::lock_guard lock(mutex_);
  hook_ = std::move(hook);
}

WorldSample World::step() {
  const std::int64_t n = samples_.load(std::memory_order_relaxed);
  WorldSample out;
  out.index = n;
  out.t_s = static_cast<double>(n) * dt_s_;
  {
    std::lock_guard lock(mutex_);
    if (hook_) hook_(n, out.t_s, state_);
    const WorldState& s = state_;
    // The frame carries the mean rate over the sample interval: take the attitude at its middle.
    const bool rotating = !s.omega_rel_P.isZero(0.0);
    const core::Mat3 R_mid =
        rotating ? core::Mat3(s.R_L_P * core::quat_exp(0.5 * dt_s_ * s.omega_rel_P).toRotationMatrix())
                 : s.R_L_P;
    const core::Vec3 omega_P = R_mid.transpose() * earth_rate_L_ + s.omega_rel_P;
    const core::Vec3 b_P = R_mid.transpose() * (s.field_L_tesla + s.coil_field_L_tesla);
    const core::Vec3 field_P = s.shielded ? core::Vec3(b_P / config_.magnetic.shield_attenuation) : b_P;
    const double grad_c_per_min = s.temp_rate_c_per_s * 60.0;
    const double range_rads = units::dps_to_rads(config_.imu.range_dps);
    for (int g = 0; g < 4; ++g) {
      const double temp_c = s.temp_c + config_.imu.gyros[g].temp_offset_c;
      out.true_rads[g] = axes_[g].dot(omega_P);
      out.ideal_rads[g] =
          core::gyro_output_rads(errors_[g], axes_[g], coils_[g], omega_P, field_P, temp_c, grad_c_per_min) +
          units::dph_to_rads(turn_on_bias_dph_[g]);
      out.measured_rads[g] = noise_[g].sample(out.ideal_rads[g]);
      out.temp_c[g] = temp_c;
      out.frame.rate[g] = daq::rate_rads_to_counts(out.measured_rads[g]);
      out.frame.temp[g] = daq::temp_c_to_counts(temp_c);
      std::uint8_t status = daq::kGyroValid;
      if (std::abs(out.true_rads[g]) > range_rads) status |= daq::kGyroOverRange;
      out.frame.gyro_status[g] = status;
    }
    if (config_.imu.launch_vehicle()) {
      const core::Vec3 f_P = R_mid.transpose() * core::Vec3(0.0, 0.0, gravity_mps2_);
      for (int a = 0; a < 3; ++a) {
        out.true_accel_mps2[a] = f_P[a];
        const double bias = config_.imu.accels[static_cast<std::size_t>(a)].bias_ug * 9.80665e-6;
        out.measured_accel_mps2[a] = accel_noise_[a].sample(f_P[a] + bias);
      }
    }
    if (rotating) {
      state_.R_L_P = state_.R_L_P * core::quat_exp(dt_s_ * s.omega_rel_P).toRotationMatrix();
    }
    state_.temp_c += state_.temp_rate_c_per_s * dt_s_;
    // Counted under the lock: a setter that returns has its effect from sample samples() on.
    samples_.store(n + 1, std::memory_order_release);
  }
  out.frame.counter = static_cast<std::uint16_t>(n & 0xFFFF);
  const auto t_us =
      static_cast<std::uint64_t>(std::llround(static_cast<double>(n) * 1e6 / config_.imu.rate_hz));
  out.frame.time_us = static_cast<std::uint32_t>(t_us & 0xFFFFFFFFu);
  out.frame.unit_status = daq::kUnitAllValid;
  if (config_.imu.launch_vehicle()) to_lv_frame(out);
  return out;
}

void World::skip_samples(std::int64_t k) {
  std::lock_guard lock(mutex_);
  samples_.store(samples_.load(std::memory_order_relaxed) + k, std::memory_order_release);
}

void World::to_lv_frame(WorldSample& s) {
  daq::FogFrame& f = s.frame;
  f.unit = daq::UnitType::launch_vehicle;
  std::uint8_t sensors = 0;
  for (int g = 0; g < daq::kLvGyros; ++g)  // an over-range gyro is reported not valid
    if ((f.gyro_status[g] & daq::kGyroOverRange) == 0)
      sensors |= static_cast<std::uint8_t>(daq::kLvGyroValid0 << g);
  for (int a = 0; a < daq::kLvAccels; ++a) {
    f.rate[3 + a] = daq::accel_mps2_to_counts(s.measured_accel_mps2[a]);
    sensors |= static_cast<std::uint8_t>(daq::kLvAccelValid0 << a);
  }
  f.temp = {f.temp[0], 0, 0, 0};
  f.unit_status = static_cast<std::uint16_t>((daq::kLvUnitAllValid << 8) | sensors);
  f.gyro_status = daq::lv_channel_status(sensors);
}

}  // namespace fogrig::sim
