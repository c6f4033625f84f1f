#include "core/gyro_model.hpp"

#include <cmath>
#include <stdexcept>

#include "core/units.hpp"

namespace fogrig::core {

double ThermalModel::drift_dph(double temp_c, double grad_c_per_min) const {
  const double t = temp_c - reference_temp_c;
  double sum = 0.0;
  for (const auto& term : terms)
    sum += term.coeff_dph * std::pow(t, term.p) * std::pow(grad_c_per_min, term.q);
  return sum;
}

ThermalModel ThermalModel::preset_model(const std::string& name, int gyro_index) {
  ThermalModel m;
  m.preset = name;
  // Gyros differ a little so that per-gyro results are not copies of one another.
  const double k = 1.0 + 0.1 * gyro_index;
  if (name == "none") return m;
  if (name == "batch1") {
    // Temperature, gradient and their interaction all matter (paper, Table 2, batch I).
    m.terms = {{1, 0, 0.004 * k}, {2, 0, 0.0001 * k}, {3, 0, -2e-6 * k},
               {0, 1, 0.40 * k},  {1, 1, 0.008 * k},  {0, 2, 0.2 * k}};
    return m;
  }
  if (name == "batch2") {
    // Gradient and interaction only (batch II): no pure temperature dependence.
    m.terms = {{0, 1, 0.35 * k}, {1, 1, 0.008 * k}, {0, 2, 0.15 * k}};
    return m;
  }
  throw std::invalid_argument("thermal preset '" + name + "' is unknown (none, batch1, batch2)");
}

NoiseParams noise_params(const GyroErrorModel& e) {
  NoiseParams p;
  p.arw_rad_rts = units::deg_rth_to_rad_rts(e.arw_deg_rth);
  p.bias_instability_rads = units::dph_to_rads(e.bias_instability_dph);
  p.rrw_rad_s_rts = units::dph_rth_to_rad_s_rts(e.rrw_dph_rth);
  p.quant_rad = units::arcsec_to_rad(e.quant_arcsec);
  return p;
}

double skew_gamma_rad() { return units::kPi / 2.0 + std::atan(1.0 / std::sqrt(2.0)); }

Vec3 sensitive_axis(int gyro, const Misalignment& m) {
  Vec3 a;
  switch (gyro) {
    case 1:
      a = Vec3(1.0, m.d13, -m.d12);
      break;
    case 2:
      a = Vec3(-m.d23, 1.0, m.d21);
      break;
    case 3:
      a = Vec3(m.d32, -m.d31, 1.0);
      break;
    case 4: {
      const double alpha = units::kPi / 4.0 + m.d43;
      const double beta = (skew_gamma_rad() - units::kPi / 2.0) - m.d42;
      a = -Vec3(std::cos(beta) * std::cos(alpha), std::cos(beta) * std::sin(alpha), std::sin(beta));
      break;
    }
    default:
      throw std::out_of_range("gyro index must be 1..4");
  }
  return a.normalized();
}

Vec3 coil_direction(int gyro, const Vec3& axis, double mag_dir_deg) {
  Vec3 ref;
  switch (gyro) {
    case 1:
      ref = Vec3::UnitY();
      break;
    case 2:
      ref = Vec3::UnitZ();
      break;
    case 3:
      ref = Vec3::UnitX();
      break;
    default:
      ref = Vec3(1.0, -1.0, 0.0);
      break;
  }
  const Vec3 u0 = (ref - ref.dot(axis) * axis).normalized();
  const Vec3 v0 = axis.cross(u0);
  const double a = units::deg_to_rad(mag_dir_deg);
  return std::cos(a) * u0 + std::sin(a) * v0;
}

double gyro_output_rads(const GyroErrorModel& e, const Vec3& axis, const Vec3& coil_dir, const Vec3& omega_P,
                        const Vec3& field_P_tesla, double temp_c, double grad_c_per_min) {
  const double w = axis.dot(omega_P);
  const double sgn = (w > 0.0) - (w < 0.0);
  const double fs = units::dps_to_rads(e.full_scale_dps);
  const double k = units::ppm(e.sf_ppm) + units::ppm(e.asym_ppm) * sgn +
                   units::ppm(e.nonlin_ppm) * (fs > 0.0 ? std::abs(w) / fs : 0.0);
  const double field_ut_coil = units::tesla_to_ut(coil_dir.dot(field_P_tesla));
  const double field_ut_axial = units::tesla_to_ut(axis.dot(field_P_tesla));
  const double errors_dph = e.bias_dph + e.thermal.drift_dph(temp_c, grad_c_per_min) +
                            e.mag_dph_per_ut * field_ut_coil + e.mag_axial_dph_per_ut * field_ut_axial;
  return (1.0 + k) * w + units::dph_to_rads(errors_dph);
}

}  // namespace fogrig::core
