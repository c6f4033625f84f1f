// Kinematics of an emulated 1–3 axis rate/position table (ACUTROL-style controller), advanced
// by the sim clock. Pure: no I/O, no wall clock; not thread-safe (the emulator serialises).
//
// Per axis: mode Off / Position / Rate; rate and acceleration limits per mode (°/s, °/s²,
// clamped to the config's max_rate_dps / max_acc_dps2); a motion reference (trapezoidal, or
// S-curve = the trapezoid through a moving average of length t_jerk_s, which bounds the jerk to
// 2·acc/t_jerk_s and keeps the final position exact); the true axis follows the reference through
// a second-order response (natural frequency, damping: settling overshoot; off = exact tracking).
// Settled: Position mode |θ − target| ≤ settle_band_deg and |θ̇| small for settle_dwell_s; Rate
// mode |θ̇ − demand| ≤ settle_rate_band_dps for the dwell; Off mode at rest.
// Interlock Closed / Open / Fault: not Closed → the axis goes to Off and brakes to rest at
// max_acc_dps2; motion commands are refused. A fault (inject_fault, arm_fault) sets the
// interlock to Fault with a code; reset clears it to Open, close makes it Closed again.
// Rate stability: in Rate mode the axis rate is the demand × (1 + ε), ε a Gauss–Markov
// process (σ = rate_stability_ppm·1e-6, correlation time rate_noise_tau_s).
// Readback: read_position_deg = true θ + N(0, position_noise_arcsec), quantised to
// resolution_arcsec, wrapped to (−180, 180]; read_rate_dps = true θ̇ (noise-free difference of
// truth is what an encoder-based controller reports; quantised to resolution per second).
//
// Geometry (the truth the world needs), NWU local frame L, table top-plate frame T:
//   R_L_T = R_L_B · R_z(θ1) · R_x(w) · Rot(a2, θ2) · R_z(θ3)
//   R_L_B = R_x(level[0]) · R_y(level[1])            base levelling error (about N, about W)
//   R_x(w)                                           wobble: the plate normal is tilted by w
//                                                    from the spin axis, fixed in the rotating
//                                                    part (cones once per revolution in L)
//   a2 = (cos δ, 0, sin δ)                           inner axis, nominally X of the outer
//                                                    platform, tilted by the non-orthogonality δ
// With every error zero: R_L_T = R_z(θ1) · R_x(θ2) (· R_z(θ3)). θ1 is positive right-handed
// about Up, so X_T at θ1 points to azimuth −θ1 (architecture.md: ψ = ψ0 − θ1).
// omega_T() is the angular velocity of T relative to L in T axes (rad/s).
#pragma once

#include <array>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/frames.hpp"
#include "sim/sim_config.hpp"

namespace fogrig::sim {

enum class AxisMode { off, position, rate };
enum class InterlockState { closed, open, fault };
enum class AxisState { moving, settled, fault };
enum class MotionProfile { trapezoidal, scurve };

// Error codes of refused commands (the emulator replies `ERR <code> <text>`).
enum class TableErrc : int {
  unknown_command = 1,
  bad_syntax = 2,
  no_such_axis = 3,
  out_of_range = 4,
  wrong_mode = 5,
  interlock_open = 6,
  axis_fault = 7,
};

class TableCommandError : public std::runtime_error {
 public:
  TableCommandError(TableErrc code, const std::string& text) : std::runtime_error(text), code_(code) {}
  TableErrc code() const { return code_; }

 private:
  TableErrc code_;
};

struct TurntableModelOptions {
  int axes = -1;  // -1: from the config (1..3 allowed here)
  MotionProfile profile = MotionProfile::scurve;
  double t_jerk_s = 0.1;         // S-curve moving-average window
  double natural_freq_hz = 4.0;  // second-order follower; ≤ 0: exact tracking (no overshoot)
  double damping = 0.6;
  double settle_band_deg = 1e-3;  // 3.6″
  double settle_rate_band_dps = 1e-3;
  double settle_dwell_s = 0.5;
  double rate_noise_tau_s = 1.0;
  double step_s = 1e-3;  // internal integration step
  bool start_interlock_closed = true;
};

struct AxisStatus {
  AxisState state = AxisState::settled;
  int code = 0;  // fault code, 0 = none
};

class TurntableModel {
 public:
  // seed: the run seed (SimConfig::seed); the model derives its own channel from it.
  TurntableModel(const TurntableConfig& config, std::uint64_t seed, TurntableModelOptions options = {});

  int axes() const { return axes_; }
  double time_s() const { return t_s_; }
  // Advances to sim time t (s); an earlier t is ignored (the clock never goes back).
  void advance_to(double t_s);

  // Commands. Axis is 1-based. Throw TableCommandError (and change nothing) when refused.
  void set_mode(int axis, AxisMode mode);
  void demand_position(int axis, double deg);  // Position mode; |deg| ≤ 360
  void demand_rate(int axis, double dps);      // Rate mode; |dps| ≤ rate limit
  void set_rate_limit(AxisMode mode, int axis, double dps);
  void set_acc_limit(AxisMode mode, int axis, double dps2);
  void interlock_open(int axis);
  void interlock_close(int axis);  // refused while Fault (reset first)
  void interlock_reset(int axis);  // Fault → Open, clears the fault code

  // Fault injection: now, or delay_s of sim time after the axis next starts moving (or now if
  // it is moving). code > 0.
  void inject_fault(int axis, int code);
  void arm_fault(int axis, int code, double delay_s);
  void disarm_faults();  // cancels every armed (not yet fired) fault
  // The controller's power-on state: every axis Off, faults cleared, interlocks as at start,
  // limits back to the config maxima, armed faults cancelled. The axes brake to rest from where
  // they are (the table does not jump).
  void power_cycle();

  AxisMode mode(int axis) const;
  InterlockState interlock(int axis) const;
  AxisStatus status(int axis) const;
  int status_byte() const;  // bit 0 any axis fault, bit 6 any interlock open (or fault)
  double rate_limit_dps(AxisMode mode, int axis) const;
  double acc_limit_dps2(AxisMode mode, int axis) const;

  // Readback with the table's errors (draws noise: not const).
  double read_position_deg(int axis);
  double read_rate_dps(int axis);

  // Truth.
  double true_position_deg(int axis) const;  // unwrapped
  double true_rate_dps(int axis) const;
  double reference_position_deg(int axis) const;  // the motion profile before the follower
  double reference_rate_dps(int axis) const;
  double reference_acc_dps2(int axis) const;
  core::Mat3 R_L_T() const;
  core::Vec3 omega_T() const;  // rad/s, T relative to L, in T axes

 private:
  struct Axis {
    AxisMode mode = AxisMode::off;
    InterlockState interlock = InterlockState::closed;
    int fault_code = 0;
    double lim_rate[2] = {0, 0}, lim_acc[2] = {0, 0};  // [position, rate]
    double target_deg = 0, demand_dps = 0;
    double p = 0, v = 0, a = 0;  // trapezoid state (°, °/s, °/s²)
    std::vector<double> window;  // S-curve moving average of p
    std::size_t wpos = 0;
    double wsum = 0;
    double last_push = 0;          // the newest window entry
    std::size_t same_run = 0;      // how many newest entries equal it (flat: ≥ size)
    double r = 0, rv = 0, ra = 0;  // reference (after the S-curve filter)
    double x = 0, xv = 0;          // true axis
    double eps = 0;                // rate-stability process
    double settled_for = 0;
    bool armed = false;
    int armed_code = 0;
    double armed_delay = 0, armed_left = 0;
  };
  Axis& axis_ref(int axis);
  const Axis& axis_ref(int axis) const;
  void require_motion_allowed(int axis, const Axis& a) const;
  void step(double dt);
  void step_axis(Axis& a, double dt);
  void fault_now(Axis& a, int code);
  void rewrap(Axis& a);

  TurntableConfig cfg_;
  TurntableModelOptions opt_;
  int axes_;
  double t_s_ = 0;
  std::array<Axis, 3> ax_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> gauss_{0.0, 1.0};
};

}  // namespace fogrig::sim
