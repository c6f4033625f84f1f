// The gyro error model of docs/methods/conventions.md — what the simulator injects and the pipelines
// estimate. Values here carry the units of the sim config (°/h, ppm, ″); the functions
// convert to SI.
//
//   ω̃_j = (1 + k_j + k2_j·sgn(ω_j) + n2_j·ω_j/ω_fs)·(a_j·ω) + b_j + b_T,j(T, Ṫ) + m_j(B) + n_j(t)
#pragma once

#include <array>
#include <string>
#include <vector>

#include "core/frames.hpp"
#include "core/noise.hpp"

namespace fogrig::core {

inline constexpr int kSpaceUnitGyros = 4;

// One term c·T^p·G^q of the cubic thermal drift b_T(T, G): T in °C, G = dT/dt in °C/min,
// c in °/h per (°C^p · (°C/min)^q).
struct ThermalTerm {
  int p = 0;
  int q = 0;
  double coeff_dph = 0.0;
};

struct ThermalModel {
  std::string preset = "none";     // none | batch1 | batch2 | custom
  double reference_temp_c = 25.0;  // T is taken relative to this in the polynomial
  std::vector<ThermalTerm> terms;  // empty for "none"

  // Thermal drift (°/h) at temperature T (°C) and gradient G (°C/min).
  double drift_dph(double temp_c, double grad_c_per_min) const;

  // The named presets of the sim config. Throws std::invalid_argument for an unknown name.
  static ThermalModel preset_model(const std::string& name, int gyro_index);
};

struct GyroErrorModel {
  double bias_dph = 0.0;              // constant bias b_j
  double sf_ppm = 0.0;                // scale-factor error k_j
  double asym_ppm = 0.0;              // asymmetry k2_j (added for ω>0, subtracted for ω<0)
  double nonlin_ppm = 0.0;            // quadratic non-linearity at full scale
  double full_scale_dps = 10.0;       // range of the unit (±10 °/s for the space unit)
  double arw_deg_rth = 0.0;           // angle random walk N
  double bias_instability_dph = 0.0;  // B (flat part of the Allan deviation / 0.6643)
  double rrw_dph_rth = 0.0;           // rate random walk K
  double quant_arcsec = 0.0;          // angle quantization Q
  double mag_dph_per_ut = 0.0;        // s_j: sensitivity to the field in the coil plane along u_j
  double mag_dir_deg = 0.0;           // direction of u_j in the coil plane (see coil_direction)
  double mag_axial_dph_per_ut = 0.0;  // s_ax,j: sensitivity to the field along a_j
  ThermalModel thermal;
};

// The eight small misalignment angles of docs/methods/ground.md §6 (rad).
struct Misalignment {
  double d12 = 0, d13 = 0, d21 = 0, d23 = 0, d31 = 0, d32 = 0, d42 = 0, d43 = 0;
};

// γ of the skew gyro, 125°15′52″ (exact: π/2 + atan(1/√2)).
double skew_gamma_rad();

// Sensitive axis a_j of gyro j (1..4) in P with the misalignment of docs/methods/ground.md §6
// (the linearised form, normalised to unit length).
Vec3 sensitive_axis(int gyro, const Misalignment& m);

// Unit vector u_j ⟂ a_j in the coil plane, at angle mag_dir_deg from a reference direction
// perpendicular to a_j (for gyros 1-3 the next axis cyclically: X→Y, Y→Z, Z→X).
Vec3 coil_direction(int gyro, const Vec3& axis, double mag_dir_deg);

// The noise terms of an error model (config units) as the generator's SI parameters.
NoiseParams noise_params(const GyroErrorModel& e);

// Deterministic part of the output (rad/s) of gyro j for the body rate ω_P (rad/s), the field
// B_P (tesla), temperature (°C) and its rate of change (°C/min). Noise is added separately.
double gyro_output_rads(const GyroErrorModel& e, const Vec3& axis, const Vec3& coil_dir, const Vec3& omega_P,
                        const Vec3& field_P_tesla, double temp_c, double grad_c_per_min);

}  // namespace fogrig::core
