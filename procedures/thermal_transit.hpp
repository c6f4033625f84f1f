// Time-optimal moves of the IMU temperature in a climatic chamber, for the thermal cyclogram
// (docs/methods/ground.md §5; the chamber model of sim/chamber_model.hpp and docs/sim-config.md).
//
// The plant: the chamber air follows its set point with a first-order lag whose slope is
// limited by the heating and cooling power, and the IMU follows the air (plus its self-heating)
// with a second lag. In IMU-equivalent air a = T_air + offset and the lead x = a − T_imu:
//     dT/dt = x / τ_imu,      dx/dt = u − x / τ_imu,      u = da/dt ∈ [−cool, +heat].
// A set point at least heat·τ_air above the air (cool·τ_air below) gives u = +heat (−cool);
// a set point of a + τ_air·g gives u = g exactly. From any state (T, x) every other state is
// reached fastest by bang-bang control with at most one switch (a second-order system with
// real poles); fastest_transit() finds the two phase durations in closed form plus a
// bisection. A settled hold is x = 0; a ramp at gradient G is x = τ_imu·G.
#pragma once

#include <optional>

namespace fogrig::procedures {

struct ThermalPlant {
  double air_time_constant_s = 300.0;
  double imu_time_constant_s = 900.0;
  double heat_c_per_s = 3.0 / 60.0;  // air slope at full heating power
  double cool_c_per_s = 2.0 / 60.0;  // air slope at full cooling power (a positive number)
};

struct ThermalState {
  double imu_c = 0.0;   // T_imu
  double lead_c = 0.0;  // x = T_air + offset − T_imu (0 when settled; τ_imu·G on a ramp at G)
};

// The state after t seconds at constant air slope u (°C/s).
ThermalState advance(const ThermalPlant& p, ThermalState s, double u_c_per_s, double t_s);

struct Transit {
  double u1 = 0.0, t1 = 0.0;  // first phase: air slope (±full power, °C/s) and duration
  double u2 = 0.0, t2 = 0.0;  // second phase
  ThermalState mid;           // the state at the switch
  double duration_s() const { return t1 + t2; }
};

// The fastest bang-bang move from `from` to `to`, or nullopt when none is found within
// max_s (not seen for any pair of reachable states; callers fall back to a closed-loop wait).
std::optional<Transit> fastest_transit(const ThermalPlant& p, ThermalState from, ThermalState to,
                                       double max_s = 6 * 3600.0);

}  // namespace fogrig::procedures
