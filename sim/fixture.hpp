// The IMU fixture on the turntable: which P axis is up (the setup, "Z" | "X" | "Y") and the
// mounting convention of architecture.md ("The virtual rig (contract)"). Pure math, no I/O.
//
// Table axis 1 is the local vertical; its position θ1 (positive right-handed about up) gives the
// IMU azimuth ψ = ψ0 − θ1, ψ0 = turntable.zero_azimuth_deg. At θ = 0 with every table error zero
// the plate frame T coincides with L (NWU). The fixture face for a setup is the constant
// R_T_P(setup, ψ0) such that, on a perfect table at θ1 (θ2 = 0),
//   R_L_P = R_L_T · R_T_P  =  the setup attitude at ψ = ψ0 − θ1:
//   "Z" up: X_P at ψ, Y_P at ψ − 90°;  "X" up: Y_P at ψ, Z_P at ψ − 90°;
//   "Y" up: Z_P at ψ, X_P at ψ − 90°   (docs/methods/ground.md §6, pipelines::R_L_P_setup).
// Azimuths clockwise from North towards East (docs/methods/conventions.md); angles in rad unless suffixed.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "core/frames.hpp"

namespace fogrig::sim {

enum class FixtureSetup { z_up, x_up, y_up };

// "Z" | "X" | "Y" (exactly, the segment-condition vocabulary); anything else is nullopt.
std::optional<FixtureSetup> parse_fixture_setup(std::string_view s);
std::string to_string(FixtureSetup s);

// The horizontal unit vector at azimuth ψ in L (NWU): (cos ψ, −sin ψ, 0).
core::Vec3 horizontal_L(double azimuth_rad);

// The IMU attitude of a setup at azimuth ψ: columns X_P, Y_P, Z_P in L.
core::Mat3 setup_attitude(FixtureSetup s, double azimuth_rad);

// The fixture face: P in the table-plate frame T (constant for a mounting).
core::Mat3 R_T_P(FixtureSetup s, double zero_azimuth_rad);

// ψ = ψ0 − θ1 (degrees), wrapped to [0, 360).
double fixture_azimuth_deg(double theta1_deg, double zero_azimuth_deg);

// The P axis that is up in a setup (unit vector in P).
core::Vec3 up_axis_P(FixtureSetup s);

}  // namespace fogrig::sim
