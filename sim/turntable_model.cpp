#include "sim/turntable_model.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "core/noise.hpp"

namespace fogrig::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;
constexpr double kArcsec = kDeg / 3600.0;
constexpr std::uint64_t kTurntableChannel = 0x7a61;  // the model's noise channel

int mode_index(AxisMode m) {
  if (m == AxisMode::off) throw TableCommandError(TableErrc::bad_syntax, "limits are per mode: pos or rate");
  return m == AxisMode::position ? 0 : 1;
}

double wrap180(double deg) {
  double w = std::fmod(deg, 360.0);
  if (w > 180.0) w -= 360.0;
  if (w <= -180.0) w += 360.0;
  return w;
}

}  // namespace

TurntableModel::TurntableModel(const TurntableConfig& config, std::uint64_t seed,
                               TurntableModelOptions options)
    : cfg_(config),
      opt_(options),
      axes_(options.axes > 0 ? options.axes : config.axes),
      rng_(core::channel_seed(seed, kTurntableChannel)) {
  if (axes_ < 1 || axes_ > 3)
    throw std::invalid_argument(fmt::format("turntable axes: {} is not 1..3", axes_));
  if (!(opt_.step_s > 0)) throw std::invalid_argument("turntable model step_s must be > 0");
  const std::size_t n =
      opt_.profile == MotionProfile::scurve
          ? std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(opt_.t_jerk_s / opt_.step_s)))
          : 1;
  for (Axis& a : ax_) {
    a.lim_rate[0] = a.lim_rate[1] = cfg_.max_rate_dps;
    a.lim_acc[0] = a.lim_acc[1] = cfg_.max_acc_dps2;
    a.interlock = opt_.start_interlock_closed ? InterlockState::closed : InterlockState::open;
    a.window.assign(n, 0.0);
    a.same_run = n;
    a.settled_for = opt_.settle_dwell_s;
  }
}

TurntableModel::Axis& TurntableModel::axis_ref(int axis) {
  return const_cast<Axis&>(static_cast<const TurntableModel*>(this)->axis_ref(axis));
}

const TurntableModel::Axis& TurntableModel::axis_ref(int axis) const {
  if (axis < 1 || axis > axes_)
    throw TableCommandError(TableErrc::no_such_axis,
                            fmt::format("no axis {} (the table has {})", axis, axes_));
  return ax_[static_cast<std::size_t>(axis - 1)];
}

void TurntableModel::require_motion_allowed(int axis, const Axis& a) const {
  if (a.interlock == InterlockState::fault)
    throw TableCommandError(TableErrc::axis_fault,
                            fmt::format("axis {} has fault {} (reset the interlock)", axis, a.fault_code));
  if (a.interlock == InterlockState::open)
    throw TableCommandError(TableErrc::interlock_open, fmt::format("interlock open on axis {}", axis));
}

void TurntableModel::advance_to(double t_s) {
  while (t_s - t_s_ >= opt_.step_s) {
    step(opt_.step_s);
    t_s_ += opt_.step_s;
  }
  // The sub-step remainder stays for the next call: the state is the one at the last step.
}

void TurntableModel::step(double dt) {
  for (int i = 0; i < axes_; ++i) step_axis(ax_[static_cast<std::size_t>(i)], dt);
}

void TurntableModel::step_axis(Axis& a, double dt) {
  // 1. Trapezoid (sqrt braking controller, exact landing).
  const bool closed = a.interlock == InterlockState::closed;
  const AxisMode m = closed ? a.mode : AxisMode::off;
  // At rest with nothing to do (off, or on its position target): a full step would change
  // nothing but the settle timer — skip it (the world steps the table every IMU sample).
  if ((m == AxisMode::off || (m == AxisMode::position && a.target_deg == a.p)) && a.v == 0 && a.a == 0 &&
      a.eps == 0 && a.rv == 0 && a.ra == 0 && a.xv == 0 && a.x == a.r && a.r == a.p && a.last_push == a.p &&
      a.same_run >= a.window.size()) {
    a.settled_for += dt;
    return;
  }
  double v_des = 0, acc = cfg_.max_acc_dps2;
  if (m == AxisMode::position) {
    const double err = a.target_deg - a.p;
    acc = a.lim_acc[0];
    const double mag = std::min({a.lim_rate[0], std::sqrt(2.0 * acc * std::abs(err)), std::abs(err) / dt});
    v_des = std::copysign(mag, err);
  } else if (m == AxisMode::rate) {
    v_des = a.demand_dps;
    acc = a.lim_acc[1];
  }
  const double dv = std::clamp(v_des - a.v, -acc * dt, acc * dt);
  a.v += dv;
  a.a = dv / dt;
  if (m == AxisMode::rate && cfg_.rate_stability_ppm > 0) {
    const double phi = std::exp(-dt / opt_.rate_noise_tau_s);
    a.eps = phi * a.eps + cfg_.rate_stability_ppm * 1e-6 * std::sqrt(1 - phi * phi) * gauss_(rng_);
  } else {
    a.eps = 0;
  }
  a.p += a.v * (1.0 + a.eps) * dt;
  if (m == AxisMode::position && std::abs(a.target_deg - a.p) < 1e-12 && std::abs(a.v) <= acc * dt) {
    a.p = a.target_deg;
    a.v = 0;
  }
  // 2. S-curve: moving average of the trapezoid position.
  const double r_prev = a.r, rv_prev = a.rv;
  const std::size_t n = a.window.size();
  a.wsum += a.p - a.window[a.wpos];
  a.window[a.wpos] = a.p;
  a.wpos = (a.wpos + 1) % n;
  if (a.wpos == 0) {
    a.wsum = 0;
    for (double w : a.window) a.wsum += w;
  }
  a.same_run = a.p == a.last_push ? std::min(a.same_run + 1, n) : 1;
  a.last_push = a.p;
  const bool flat = a.same_run >= n;
  a.r = flat ? a.p : a.wsum / static_cast<double>(n);
  a.rv = (a.r - r_prev) / dt;
  a.ra = (a.rv - rv_prev) / dt;
  // 3. The true axis: second-order follower (overshoot after accelerations).
  if (opt_.natural_freq_hz <= 0) {
    a.x = a.r;
    a.xv = a.rv;
  } else {
    const double wn = 2 * kPi * opt_.natural_freq_hz;
    const double xa = wn * wn * (a.r - a.x) + 2 * opt_.damping * wn * (a.rv - a.xv);
    a.xv += xa * dt;
    a.x += a.xv * dt;
    if (a.rv == 0 && std::abs(a.r - a.x) < 1e-11 && std::abs(a.xv) < 1e-9) {
      a.x = a.r;
      a.xv = 0;
    }
  }
  // 4. Settle detection and armed faults.
  bool in_band = false;
  if (m == AxisMode::position) {
    in_band =
        std::abs(a.x - a.target_deg) <= opt_.settle_band_deg && std::abs(a.xv) <= opt_.settle_rate_band_dps;
  } else if (m == AxisMode::rate) {
    const double band = opt_.settle_rate_band_dps + 5e-6 * cfg_.rate_stability_ppm * std::abs(a.demand_dps);
    in_band = std::abs(a.xv - a.demand_dps) <= band;
  } else {
    in_band = std::abs(a.xv) <= opt_.settle_rate_band_dps;
  }
  a.settled_for = in_band ? a.settled_for + dt : 0.0;
  if (a.armed && (a.v != 0 || a.rv != 0)) {
    a.armed_left -= dt;
    if (a.armed_left <= 0) fault_now(a, a.armed_code);
  }
}

void TurntableModel::fault_now(Axis& a, int code) {
  a.armed = false;
  a.interlock = InterlockState::fault;
  a.fault_code = code;
  a.mode = AxisMode::off;
  a.settled_for = 0;
}

void TurntableModel::rewrap(Axis& a) {
  const double shift = a.p - wrap180(a.p);
  if (shift == 0) return;
  a.p -= shift;
  a.r -= shift;
  a.x -= shift;
  a.last_push -= shift;
  for (double& w : a.window) w -= shift;
  a.wsum -= shift * static_cast<double>(a.window.size());
}

void TurntableModel::set_mode(int axis, AxisMode mode) {
  Axis& a = axis_ref(axis);
  if (mode != AxisMode::off) require_motion_allowed(axis, a);
  if (mode == a.mode) return;
  a.mode = mode;
  a.settled_for = 0;
  if (mode == AxisMode::position) {
    rewrap(a);
    a.target_deg = a.p;
  } else if (mode == AxisMode::rate) {
    a.demand_dps = 0;
  }
}

void TurntableModel::demand_position(int axis, double deg) {
  Axis& a = axis_ref(axis);
  require_motion_allowed(axis, a);
  if (a.mode != AxisMode::position)
    throw TableCommandError(TableErrc::wrong_mode, fmt::format("axis {} is not in position mode", axis));
  if (!std::isfinite(deg) || std::abs(deg) > 360.0)
    throw TableCommandError(TableErrc::out_of_range,
                            fmt::format("position {} deg is out of range [-360, 360]", deg));
  if (deg != a.target_deg) a.settled_for = 0;
  a.target_deg = deg;
}

void TurntableModel::demand_rate(int axis, double dps) {
  Axis& a = axis_ref(axis);
  require_motion_allowed(axis, a);
  if (a.mode != AxisMode::rate)
    throw TableCommandError(TableErrc::wrong_mode, fmt::format("axis {} is not in rate mode", axis));
  if (!std::isfinite(dps) || std::abs(dps) > a.lim_rate[1])
    throw TableCommandError(
        TableErrc::out_of_range,
        fmt::format("rate {} deg/s is beyond the rate limit {} deg/s", dps, a.lim_rate[1]));
  if (dps != a.demand_dps) a.settled_for = 0;
  a.demand_dps = dps;
}

void TurntableModel::set_rate_limit(AxisMode mode, int axis, double dps) {
  const int k = mode_index(mode);
  Axis& a = axis_ref(axis);
  if (!std::isfinite(dps) || dps <= 0 || dps > cfg_.max_rate_dps)
    throw TableCommandError(
        TableErrc::out_of_range,
        fmt::format("rate limit {} deg/s is out of range (0, {}]", dps, cfg_.max_rate_dps));
  a.lim_rate[k] = dps;
  if (k == 1) a.demand_dps = std::clamp(a.demand_dps, -dps, dps);
}

void TurntableModel::set_acc_limit(AxisMode mode, int axis, double dps2) {
  const int k = mode_index(mode);
  Axis& a = axis_ref(axis);
  if (!std::isfinite(dps2) || dps2 <= 0 || dps2 > cfg_.max_acc_dps2)
    throw TableCommandError(
        TableErrc::out_of_range,
        fmt::format("acceleration limit {} deg/s^2 is out of range (0, {}]", dps2, cfg_.max_acc_dps2));
  a.lim_acc[k] = dps2;
}

void TurntableModel::interlock_open(int axis) {
  Axis& a = axis_ref(axis);
  if (a.interlock == InterlockState::fault) return;  // stays Fault until reset
  a.interlock = InterlockState::open;
  a.mode = AxisMode::off;
  a.settled_for = 0;
}

void TurntableModel::interlock_close(int axis) {
  Axis& a = axis_ref(axis);
  if (a.interlock == InterlockState::fault)
    throw TableCommandError(
        TableErrc::axis_fault,
        fmt::format("axis {} has fault {} (reset the interlock first)", axis, a.fault_code));
  a.interlock = InterlockState::closed;
}

void TurntableModel::interlock_reset(int axis) {
  Axis& a = axis_ref(axis);
  if (a.interlock != InterlockState::fault) return;
  a.interlock = InterlockState::open;
  a.fault_code = 0;
}

void TurntableModel::inject_fault(int axis, int code) {
  Axis& a = axis_ref(axis);
  if (code <= 0) throw std::invalid_argument("turntable fault code must be > 0");
  fault_now(a, code);
}

void TurntableModel::arm_fault(int axis, int code, double delay_s) {
  Axis& a = axis_ref(axis);
  if (code <= 0) throw std::invalid_argument("turntable fault code must be > 0");
  a.armed = true;
  a.armed_code = code;
  a.armed_delay = a.armed_left = std::max(0.0, delay_s);
}

void TurntableModel::disarm_faults() {
  for (Axis& a : ax_) a.armed = false;
}

void TurntableModel::power_cycle() {
  for (Axis& a : ax_) {
    a.mode = AxisMode::off;
    a.interlock = opt_.start_interlock_closed ? InterlockState::closed : InterlockState::open;
    a.fault_code = 0;
    a.armed = false;
    a.lim_rate[0] = a.lim_rate[1] = cfg_.max_rate_dps;
    a.lim_acc[0] = a.lim_acc[1] = cfg_.max_acc_dps2;
    a.demand_dps = 0;
    a.target_deg = a.p;
    a.settled_for = 0;
  }
}

AxisMode TurntableModel::mode(int axis) const { return axis_ref(axis).mode; }
InterlockState TurntableModel::interlock(int axis) const { return axis_ref(axis).interlock; }

AxisStatus TurntableModel::status(int axis) const {
  const Axis& a = axis_ref(axis);
  if (a.interlock == InterlockState::fault) return {AxisState::fault, a.fault_code};
  return {a.settled_for >= opt_.settle_dwell_s - 1e-12 ? AxisState::settled : AxisState::moving, 0};
}

int TurntableModel::status_byte() const {
  int b = 0;
  for (int i = 0; i < axes_; ++i) {
    const Axis& a = ax_[static_cast<std::size_t>(i)];
    if (a.interlock == InterlockState::fault) b |= 1;
    if (a.interlock != InterlockState::closed) b |= 1 << 6;
  }
  return b;
}

double TurntableModel::rate_limit_dps(AxisMode mode, int axis) const {
  return axis_ref(axis).lim_rate[mode_index(mode)];
}
double TurntableModel::acc_limit_dps2(AxisMode mode, int axis) const {
  return axis_ref(axis).lim_acc[mode_index(mode)];
}

double TurntableModel::read_position_deg(int axis) {
  const Axis& a = axis_ref(axis);
  double deg = a.x + cfg_.position_noise_arcsec / 3600.0 * gauss_(rng_);
  if (cfg_.resolution_arcsec > 0) {
    const double q = cfg_.resolution_arcsec / 3600.0;
    deg = std::round(deg / q) * q;
  }
  return wrap180(deg);
}

double TurntableModel::read_rate_dps(int axis) { return axis_ref(axis).xv; }

double TurntableModel::true_position_deg(int axis) const { return axis_ref(axis).x; }
double TurntableModel::true_rate_dps(int axis) const { return axis_ref(axis).xv; }
double TurntableModel::reference_position_deg(int axis) const { return axis_ref(axis).r; }
double TurntableModel::reference_rate_dps(int axis) const { return axis_ref(axis).rv; }
double TurntableModel::reference_acc_dps2(int axis) const { return axis_ref(axis).ra; }

core::Mat3 TurntableModel::R_L_T() const {
  const double d = cfg_.axis_nonorthogonality_arcsec * kArcsec;
  core::Mat3 R = core::rot_x(cfg_.level_error_arcsec[0] * kArcsec) *
                 core::rot_y(cfg_.level_error_arcsec[1] * kArcsec) * core::rot_z(ax_[0].x * kDeg) *
                 core::rot_x(cfg_.wobble_arcsec * kArcsec);
  if (axes_ >= 2)
    R = R * Eigen::AngleAxisd(ax_[1].x * kDeg, core::Vec3(std::cos(d), 0, std::sin(d))).toRotationMatrix();
  if (axes_ >= 3) R = R * core::rot_z(ax_[2].x * kDeg);
  return R;
}

core::Vec3 TurntableModel::omega_T() const {
  const double d = cfg_.axis_nonorthogonality_arcsec * kArcsec;
  // Outer platform O: ω_O = R_x(w)ᵀ e_z θ̇1.
  core::Vec3 w =
      core::rot_x(cfg_.wobble_arcsec * kArcsec).transpose() * core::Vec3::UnitZ() * (ax_[0].xv * kDeg);
  if (axes_ >= 2) {
    const core::Vec3 a2(std::cos(d), 0, std::sin(d));
    const core::Mat3 R_O_I = Eigen::AngleAxisd(ax_[1].x * kDeg, a2).toRotationMatrix();
    w = R_O_I.transpose() * w + a2 * (ax_[1].xv * kDeg);
  }
  if (axes_ >= 3) w = core::rot_z(ax_[2].x * kDeg).transpose() * w + core::Vec3::UnitZ() * (ax_[2].xv * kDeg);
  return w;
}

}  // namespace fogrig::sim
