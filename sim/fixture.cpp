#include "sim/fixture.hpp"

#include <cmath>
#include <numbers>

namespace fogrig::sim {

std::optional<FixtureSetup> parse_fixture_setup(std::string_view s) {
  if (s == "Z") return FixtureSetup::z_up;
  if (s == "X") return FixtureSetup::x_up;
  if (s == "Y") return FixtureSetup::y_up;
  return std::nullopt;
}

std::string to_string(FixtureSetup s) {
  switch (s) {
    case FixtureSetup::z_up:
      return "Z";
    case FixtureSetup::x_up:
      return "X";
    case FixtureSetup::y_up:
      return "Y";
  }
  return "?";
}

core::Vec3 horizontal_L(double azimuth_rad) { return {std::cos(azimuth_rad), -std::sin(azimuth_rad), 0.0}; }

core::Mat3 setup_attitude(FixtureSetup s, double azimuth_rad) {
  const core::Vec3 up = core::Vec3::UnitZ();
  const core::Vec3 a = horizontal_L(azimuth_rad);                         // the axis at ψ
  const core::Vec3 b = horizontal_L(azimuth_rad - std::numbers::pi / 2);  // the axis at ψ − 90°
  core::Mat3 r;
  switch (s) {
    case FixtureSetup::z_up:
      r.col(0) = a;
      r.col(1) = b;
      r.col(2) = up;
      break;
    case FixtureSetup::x_up:
      r.col(0) = up;
      r.col(1) = a;
      r.col(2) = b;
      break;
    case FixtureSetup::y_up:
      r.col(0) = b;
      r.col(1) = up;
      r.col(2) = a;
      break;
  }
  return r;
}

// R_z(θ1)·h(α) = h(α − θ1), so R_z(θ1)·setup_attitude(s, ψ0) = setup_attitude(s, ψ0 − θ1):
// the face is the setup attitude at ψ0, seen from the plate at θ = 0 (where T = L).
core::Mat3 R_T_P(FixtureSetup s, double zero_azimuth_rad) { return setup_attitude(s, zero_azimuth_rad); }

double fixture_azimuth_deg(double theta1_deg, double zero_azimuth_deg) {
  const double psi = std::fmod(zero_azimuth_deg - theta1_deg, 360.0);
  return psi < 0 ? psi + 360.0 : psi;
}

core::Vec3 up_axis_P(FixtureSetup s) {
  switch (s) {
    case FixtureSetup::z_up:
      return core::Vec3::UnitZ();
    case FixtureSetup::x_up:
      return core::Vec3::UnitX();
    case FixtureSetup::y_up:
      return core::Vec3::UnitY();
  }
  return core::Vec3::UnitZ();
}

}  // namespace fogrig::sim
