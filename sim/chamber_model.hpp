// The thermal chamber's physics: chamber air, Watlow-style ramp-rate profile step, and the IMU's
// internal temperature, advanced by the sim clock. Pure value type: no I/O, no clock, no threads
// (the owner serialises calls; ChamberEmulator holds it under its mutex).
//
// Model (docs/protocols/chamber.md "Thermal model"):
//   air:  dT_air/dt = clamp((SP − T_air) / air_time_constant_s, −max_cool, +max_heat)
//         (first order towards the set point, the slope limited by the heating/cooling power)
//   IMU:  dT_imu/dt = (T_air + imu_self_heating_c − T_imu) / imu_time_constant_s
//   ramp: while running, SP moves towards the step's target at the step's rate (°C/min);
//         holding (paused) freezes SP; reaching the target ends the profile (state idle, SP
//         stays at the target); terminate ends it at once (SP stays where it is).
//   power: heat % = 100 · max(0, dT_air/dt) / max_heat, cool % likewise for dT_air/dt < 0
//         (the share of the chamber's heating/cooling capacity in use).
// Units: °C, seconds; ramp rates in °C/min as on the wire (the suffix says so).
// Errors: a set point, range, rate or command that the chamber would refuse throws
// ChamberCommandError naming the problem, and nothing changes.
#pragma once

#include <stdexcept>
#include <string>

#include "sim/sim_config.hpp"

namespace fogrig::sim {

class ChamberCommandError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

// The numbers are the Watlow F4 profile-state register values.
enum class ChamberProfileState { idle = 0, running = 2, holding = 3 };

struct ChamberModelParams {
  double air_time_constant_s = 300.0;
  double imu_time_constant_s = 900.0;
  double ambient_c = 22.0;  // initial air, set point and IMU temperature
  double min_c = -40.0;     // hard set-point limits (the writable range lies inside)
  double max_c = 85.0;
  double max_heat_rate_c_per_min = 3.0;  // air slope at 100 % heating power
  double max_cool_rate_c_per_min = 2.0;  // air slope at 100 % cooling power
  // Steady-state IMU temperature minus chamber air (the unit's own dissipation inside its
  // housing). Not a sim-config key (yet): a fixed +3.0 °C.
  double imu_self_heating_c = 3.0;
  // true: the IMU starts warmed up, in equilibrium at ambient_c + imu_self_heating_c (a unit
  // that has been powered in the closed chamber); false: it starts at ambient_c, just powered.
  bool imu_starts_warm = false;
  double max_step_s = 1.0;  // integration sub-step
  // The ramp rates the profile accepts (°C/min).
  double max_ramp_rate_c_per_min = 50.0;
  double min_ramp_rate_c_per_min = 0.1 / 60.0;  // 0.1 °C/h

  static ChamberModelParams from_config(const ChamberConfig& c);
};

class ChamberModel {
 public:
  // Starts at time t0_s with air and set point at ambient and the IMU at ambient (just powered
  // on: it warms by imu_self_heating_c with imu_time_constant_s) or, with imu_starts_warm, at
  // ambient + imu_self_heating_c. Throws std::invalid_argument on
  // non-positive time constants/rates or min_c ≥ max_c or ambient outside [min_c, max_c].
  explicit ChamberModel(const ChamberModelParams& p, double t0_s = 0.0);

  // Integrates up to t_s; a t_s not after time_s() changes nothing.
  void advance_to(double t_s);
  double time_s() const { return t_s_; }

  double air_c() const { return air_c_; }
  double set_point_c() const { return sp_c_; }
  double imu_temp_c() const { return imu_c_; }
  // dT_imu/dt at time_s() (°C/s) — the Ṫ of the thermal drift (docs/methods/conventions.md).
  double imu_temp_rate_c_per_s() const;
  double air_rate_c_per_s() const;
  double heat_power_pct() const;  // 0…100
  double cool_power_pct() const;  // 0…100

  // Set-point range (registers 602/603): within the hard limits, min < max. The set point is
  // clamped into a narrowed range; so is a pending ramp target.
  double sp_min_c() const { return sp_min_c_; }
  double sp_max_c() const { return sp_max_c_; }
  void set_sp_range(double min_c, double max_c);

  // A static set point; refused while a profile runs or holds (terminate it first).
  void set_set_point(double c);

  // The ramp step (registers 4003/4043/4044); the rate and target take effect at start().
  void set_ramp_rate(double rate_c_per_min);
  void set_ramp_target(double target_c);
  double ramp_rate_c_per_min() const { return ramp_rate_c_per_min_; }
  double ramp_target_c() const { return ramp_target_c_; }
  // The controller's ramp-rate time base (register 4042, a fogrig extension like the F4T's
  // "ramp scale"): the rate register counts °C/min (false) or °C/h (true). The rate itself is
  // kept in °C/min, so switching the base does not change the ramp.
  bool ramp_rate_per_hour() const { return ramp_rate_per_hour_; }
  void set_ramp_rate_per_hour(bool per_hour) { ramp_rate_per_hour_ = per_hour; }

  ChamberProfileState state() const { return state_; }
  void start();      // from any state: ramp from the present SP to the target
  void pause();      // running → holding; holding: no-op; idle: refused
  void resume();     // holding → running; running: no-op; idle: refused
  void terminate();  // → idle, always accepted (the safe command)

  const ChamberModelParams& params() const { return p_; }

 private:
  void step(double dt);
  void check_in_range(double c, const char* what) const;

  ChamberModelParams p_;
  double t_s_;
  double air_c_, sp_c_, imu_c_;
  double sp_min_c_, sp_max_c_;
  double ramp_rate_c_per_min_ = 1.0;
  double ramp_target_c_;
  bool ramp_rate_per_hour_ = false;
  ChamberProfileState state_ = ChamberProfileState::idle;
};

}  // namespace fogrig::sim
