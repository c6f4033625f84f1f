#include "sim/chamber_model.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace fogrig::sim {

ChamberModelParams ChamberModelParams::from_config(const ChamberConfig& c) {
  ChamberModelParams p;
  p.air_time_constant_s = c.air_time_constant_s;
  p.imu_time_constant_s = c.imu_time_constant_s;
  p.ambient_c = c.ambient_c;
  p.min_c = c.min_c;
  p.max_c = c.max_c;
  return p;
}

ChamberModel::ChamberModel(const ChamberModelParams& p, double t0_s)
    : p_(p),
      t_s_(t0_s),
      air_c_(p.ambient_c),
      sp_c_(p.ambient_c),
      imu_c_(p.ambient_c + (p.imu_starts_warm ? p.imu_self_heating_c : 0.0)),
      sp_min_c_(p.min_c),
      sp_max_c_(p.max_c),
      ramp_target_c_(p.ambient_c) {
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v))
      throw std::invalid_argument(fmt::format("chamber model: {} must be > 0, got {}", name, v));
  };
  positive(p.air_time_constant_s, "air_time_constant_s");
  positive(p.imu_time_constant_s, "imu_time_constant_s");
  positive(p.max_heat_rate_c_per_min, "max_heat_rate_c_per_min");
  positive(p.max_cool_rate_c_per_min, "max_cool_rate_c_per_min");
  positive(p.max_step_s, "max_step_s");
  if (!(p.min_c < p.max_c))
    throw std::invalid_argument(
        fmt::format("chamber model: min_c {} must be below max_c {}", p.min_c, p.max_c));
  if (p.ambient_c < p.min_c || p.ambient_c > p.max_c)
    throw std::invalid_argument(
        fmt::format("chamber model: ambient_c {} outside [{}, {}]", p.ambient_c, p.min_c, p.max_c));
}

void ChamberModel::advance_to(double t_s) {
  while (t_s > t_s_) {
    const double dt = std::min(p_.max_step_s, t_s - t_s_);
    step(dt);
    // Land exactly on t_s (no drift from repeated additions).
    t_s_ = (t_s - t_s_ <= p_.max_step_s) ? t_s : t_s_ + dt;
  }
}

void ChamberModel::step(double dt) {
  // Set point over the step: moves along the ramp while running.
  const double sp0 = sp_c_;
  if (state_ == ChamberProfileState::running) {
    const double d = ramp_target_c_ - sp_c_;
    const double max_move = ramp_rate_c_per_min_ / 60.0 * dt;
    if (std::abs(d) <= max_move + 1e-9) {  // (rounding must not cost a sub-step)
      sp_c_ = ramp_target_c_;
      state_ = ChamberProfileState::idle;  // the one-step profile has ended
    } else {
      sp_c_ += std::copysign(max_move, d);
    }
  }
  const double sp_mid = 0.5 * (sp0 + sp_c_);

  // Air: exact first-order step towards the mid-step set point, slope-limited by the power.
  const double air0 = air_c_;
  double delta = (sp_mid - air_c_) * -std::expm1(-dt / p_.air_time_constant_s);
  delta = std::clamp(delta, -p_.max_cool_rate_c_per_min / 60.0 * dt, p_.max_heat_rate_c_per_min / 60.0 * dt);
  air_c_ += delta;

  // IMU: first order towards the (mid-step) air plus its self-heating.
  const double drive = 0.5 * (air0 + air_c_) + p_.imu_self_heating_c;
  imu_c_ += (drive - imu_c_) * -std::expm1(-dt / p_.imu_time_constant_s);
}

double ChamberModel::air_rate_c_per_s() const {
  return std::clamp((sp_c_ - air_c_) / p_.air_time_constant_s, -p_.max_cool_rate_c_per_min / 60.0,
                    p_.max_heat_rate_c_per_min / 60.0);
}

double ChamberModel::imu_temp_rate_c_per_s() const {
  return (air_c_ + p_.imu_self_heating_c - imu_c_) / p_.imu_time_constant_s;
}

double ChamberModel::heat_power_pct() const {
  return 100.0 * std::max(0.0, air_rate_c_per_s()) / (p_.max_heat_rate_c_per_min / 60.0);
}

double ChamberModel::cool_power_pct() const {
  return 100.0 * std::max(0.0, -air_rate_c_per_s()) / (p_.max_cool_rate_c_per_min / 60.0);
}

void ChamberModel::check_in_range(double c, const char* what) const {
  if (!std::isfinite(c) || c < sp_min_c_ || c > sp_max_c_)
    throw ChamberCommandError(
        fmt::format("{} {} °C outside the set-point range [{}, {}] °C", what, c, sp_min_c_, sp_max_c_));
}

void ChamberModel::set_sp_range(double min_c, double max_c) {
  if (!std::isfinite(min_c) || !std::isfinite(max_c) || min_c < p_.min_c || max_c > p_.max_c)
    throw ChamberCommandError(
        fmt::format("set-point range [{}, {}] °C outside the chamber's "
                    "limits [{}, {}] °C",
                    min_c, max_c, p_.min_c, p_.max_c));
  if (!(min_c < max_c))
    throw ChamberCommandError(fmt::format("set-point range min {} °C must be below max {} °C", min_c, max_c));
  sp_min_c_ = min_c;
  sp_max_c_ = max_c;
  sp_c_ = std::clamp(sp_c_, min_c, max_c);
  ramp_target_c_ = std::clamp(ramp_target_c_, min_c, max_c);
}

void ChamberModel::set_set_point(double c) {
  if (state_ != ChamberProfileState::idle)
    throw ChamberCommandError("set point refused: a profile is running or holding (terminate it)");
  check_in_range(c, "set point");
  sp_c_ = c;
}

void ChamberModel::set_ramp_rate(double rate_c_per_min) {
  if (!std::isfinite(rate_c_per_min) || rate_c_per_min < p_.min_ramp_rate_c_per_min ||
      rate_c_per_min > p_.max_ramp_rate_c_per_min)
    throw ChamberCommandError(fmt::format("ramp rate {} °C/min outside [{}, {}] °C/min", rate_c_per_min,
                                          p_.min_ramp_rate_c_per_min, p_.max_ramp_rate_c_per_min));
  ramp_rate_c_per_min_ = rate_c_per_min;
}

void ChamberModel::set_ramp_target(double target_c) {
  check_in_range(target_c, "ramp target");
  ramp_target_c_ = target_c;
}

void ChamberModel::start() { state_ = ChamberProfileState::running; }

void ChamberModel::pause() {
  if (state_ == ChamberProfileState::idle) throw ChamberCommandError("pause refused: no profile is running");
  state_ = ChamberProfileState::holding;
}

void ChamberModel::resume() {
  if (state_ == ChamberProfileState::idle) throw ChamberCommandError("resume refused: no profile is holding");
  state_ = ChamberProfileState::running;
}

void ChamberModel::terminate() { state_ = ChamberProfileState::idle; }

}  // namespace fogrig::sim
