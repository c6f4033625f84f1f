#include "procedures/pipelines/magnetic.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <stdexcept>
#include <string>

#include "core/units.hpp"
#include "procedures/pipelines/lsq.hpp"
#include "procedures/pipelines/text_format.hpp"

namespace fogrig::pipelines {

using core::Vec3;
using units::deg_to_rad;
using units::rad_to_deg;

namespace {

double wrap_deg(double a) {  // (−180, 180]
  a = std::fmod(a, 360.0);
  if (a <= -180.0) a += 360.0;
  if (a > 180.0) a -= 360.0;
  return a;
}

// Amplitude and phase of p·sin ψ + q·cos ψ written as S·g(ψ + φ), with φ = atan2(y, x).
Sinusoid polar(const HarmonicFit& f, double x, double y, const Eigen::Vector2d& dx,
               const Eigen::Vector2d& dy) {
  Sinusoid s;
  s.offset_dph = f.coeffs_dph(0);
  s.offset_se_dph = std::sqrt(f.cov_dph2(0, 0));
  const Eigen::Matrix2d c = f.cov_dph2.bottomRightCorner<2, 2>();
  s.amplitude_dph = std::hypot(x, y);
  const double s2 = s.amplitude_dph * s.amplitude_dph;
  // Delta method on (sin coefficient, cos coefficient).
  const Eigen::Vector2d g_amp = (x * dx + y * dy) / std::max(s.amplitude_dph, 1e-300);
  const Eigen::Vector2d g_phi = (x * dy - y * dx) / std::max(s2, 1e-300);
  s.amplitude_se_dph = std::sqrt(std::max(0.0, g_amp.dot(c * g_amp)));
  s.phase_deg = wrap_deg(rad_to_deg(std::atan2(y, x)));
  s.phase_se_deg = rad_to_deg(std::sqrt(std::max(0.0, g_phi.dot(c * g_phi))));
  return s;
}

}  // namespace

HarmonicFit fit_harmonic(const std::vector<double>& psi, const std::vector<double>& v,
                         const std::vector<double>& t, int degree) {
  if (psi.size() != v.size())
    throw std::invalid_argument("fit_harmonic: azimuths and values differ in length");
  if (degree > 0 && t.size() != psi.size())
    throw std::invalid_argument("fit_harmonic: one time per point is needed");
  const auto cols = static_cast<Eigen::Index>(3 + std::max(degree, 0));
  if (static_cast<Eigen::Index>(psi.size()) < cols + 1)
    throw std::invalid_argument("fit_harmonic: needs at least " + std::to_string(cols + 1) +
                                " azimuths, got " + std::to_string(psi.size()));
  double t_lo = 0, t_hi = 1;
  if (degree > 0) {
    t_lo = *std::min_element(t.begin(), t.end());
    t_hi = *std::max_element(t.begin(), t.end());
    if (!(t_hi > t_lo)) throw std::invalid_argument("fit_harmonic: times must differ for a trend");
  }
  Eigen::MatrixXd A(psi.size(), cols);
  Eigen::VectorXd b(psi.size());
  for (std::size_t i = 0; i < psi.size(); ++i) {
    const auto r = static_cast<Eigen::Index>(i);
    A(r, 0) = 1.0;
    A(r, 1) = std::sin(psi[i]);
    A(r, 2) = std::cos(psi[i]);
    const double tau = degree > 0 ? 2.0 * (t[i] - t_lo) / (t_hi - t_lo) - 1.0 : 0.0;
    for (int k = 1; k <= degree; ++k) A(r, 2 + k) = std::pow(tau, k);
    b(r) = v[i];
  }
  if (matrix_rank(A) < cols)
    throw std::invalid_argument("fit_harmonic: the azimuths do not separate sin ψ and cos ψ");
  const LsqFit f = least_squares(A, b);
  HarmonicFit h;
  h.coeffs_dph = f.x.head<3>();
  h.cov_dph2 = f.cov.topLeftCorner<3, 3>();
  h.residual_rms_dph = f.rms;
  h.points = static_cast<int>(psi.size());
  return h;
}

HarmonicFit difference(const HarmonicFit& a, const HarmonicFit& b) {
  HarmonicFit d;
  d.coeffs_dph = a.coeffs_dph - b.coeffs_dph;
  d.cov_dph2 = a.cov_dph2 + b.cov_dph2;
  d.residual_rms_dph = std::hypot(a.residual_rms_dph, b.residual_rms_dph);
  d.points = std::min(a.points, b.points);
  return d;
}

// S sin(ψ + φ) = S cos φ · sin ψ + S sin φ · cos ψ  →  φ = atan2(c_cos, c_sin).
Sinusoid sine_form(const HarmonicFit& f) {
  return polar(f, f.coeffs_dph(1), f.coeffs_dph(2), {1, 0}, {0, 1});
}

// S cos(ψ + φ) = S cos φ · cos ψ − S sin φ · sin ψ  →  φ = atan2(−c_sin, c_cos).
Sinusoid cosine_form(const HarmonicFit& f) {
  return polar(f, f.coeffs_dph(2), -f.coeffs_dph(1), {0, 1}, {-1, 0});
}

namespace {

void add_sinusoid(Result& r, const Sinusoid& s, const std::string& axis, const std::string& suffix) {
  r.parameters.push_back({"dOmega_" + axis + suffix, "deg/h", s.offset_dph, s.offset_se_dph, std::nullopt});
  r.parameters.push_back({"S_" + axis + suffix, "deg/h", s.amplitude_dph, s.amplitude_se_dph, std::nullopt});
  r.parameters.push_back({"dphi_" + axis + suffix, "deg", s.phase_deg, s.phase_se_deg, std::nullopt});
}

nlohmann::json fit_json(const HarmonicFit& f) {
  return {{"c0_dph", f.coeffs_dph(0)},
          {"c_sin_dph", f.coeffs_dph(1)},
          {"c_cos_dph", f.coeffs_dph(2)},
          {"residual_rms_dph", f.residual_rms_dph},
          {"points", f.points}};
}

}  // namespace

Result analyze_magnetic(const RunData& data, const MagneticOptions& opt) {
  validate(data, std::max(opt.gyro_x, opt.gyro_y));
  const Vec3 earth_L = core::earth_rate_L(data.site);
  std::vector<double> psi[2], ex[2], ey[2], tm[2];  // [0] open, [1] shielded
  nlohmann::json segs = nlohmann::json::array();
  const std::vector<double> starts = segment_start_times(data);
  int coil_segments = 0;
  for (std::size_t si = 0; si < data.segments.size(); ++si) {
    const auto& s = data.segments[si];
    const auto& c = s.conditions;
    if (!c.azimuth_deg || !c.shield || c.setup != Setup::z_up) continue;
    if (c.coil_current_a && std::abs(*c.coil_current_a) >= 1e-3) {  // an applied field: the coil fit's
      ++coil_segments;
      continue;
    }
    const double p = deg_to_rad(*c.azimuth_deg);
    const Vec3 w_P = core::R_L_P_level(p).transpose() * earth_L;
    const double e_x = units::rads_to_dph(mean_of(s.rate_rads[opt.gyro_x - 1], s.label) - w_P.x());
    const double e_y = units::rads_to_dph(mean_of(s.rate_rads[opt.gyro_y - 1], s.label) - w_P.y());
    const int k = *c.shield ? 1 : 0;
    psi[k].push_back(p);
    tm[k].push_back(starts[si] + 0.5 * static_cast<double>(s.samples()) / data.rate_hz);
    ex[k].push_back(e_x);
    ey[k].push_back(e_y);
    segs.push_back({{"label", s.label},
                    {"azimuth_deg", *c.azimuth_deg},
                    {"shield", *c.shield},
                    {"error_x_dph", e_x},
                    {"error_y_dph", e_y}});
  }
  for (int k = 0; k < 2; ++k)
    if (psi[k].size() < static_cast<std::size_t>(4 + std::max(opt.trend_degree, 0)))
      throw std::invalid_argument(
          std::string("magnetic: needs at least 4 static Z-up segments ") + (k ? "with" : "without") +
          " the shield (azimuth_deg and shield set), found " + std::to_string(psi[k].size()));
  const int deg = opt.trend_degree;
  const HarmonicFit fx_open = fit_harmonic(psi[0], ex[0], tm[0], deg),
                    fx_sh = fit_harmonic(psi[1], ex[1], tm[1], deg);
  const HarmonicFit fy_open = fit_harmonic(psi[0], ey[0], tm[0], deg),
                    fy_sh = fit_harmonic(psi[1], ey[1], tm[1], deg);
  const HarmonicFit fx_mag = difference(fx_open, fx_sh), fy_mag = difference(fy_open, fy_sh);

  Result r;
  r.pipeline = "magnetic";
  r.version = 1;
  r.run = data.run;
  add_sinusoid(r, sine_form(fx_open), "x", "_open");
  add_sinusoid(r, cosine_form(fy_open), "y", "_open");
  add_sinusoid(r, sine_form(fx_sh), "x", "_shielded");
  add_sinusoid(r, cosine_form(fy_sh), "y", "_shielded");
  const Sinusoid mx = sine_form(fx_mag), my = cosine_form(fy_mag);
  add_sinusoid(r, mx, "x", "_mag");
  add_sinusoid(r, my, "y", "_mag");

  // Field model at the site, extremes and α there, predicted phase.
  const Vec3 b_L = core::dipole_field_L(opt.dipole, data.site);
  const double decl_deg = rad_to_deg(core::declination_rad(b_L));
  const double pred_deg = wrap_deg(-decl_deg);
  auto alpha_at = [&](double psi_deg, int axis) {
    const Vec3 b_P = core::field_P_level(b_L, deg_to_rad(psi_deg));
    return rad_to_deg(std::acos(b_P(axis) / b_P.norm()));
  };
  nlohmann::json extremes = nlohmann::json::array();
  for (double base : {90.0, 270.0}) {
    const double p = wrap_deg(base - mx.phase_deg);
    extremes.push_back({{"gyro", "x"}, {"azimuth_deg", p}, {"alpha_deg", alpha_at(p, 0)}});
  }
  for (double base : {0.0, 180.0}) {
    const double p = wrap_deg(base - my.phase_deg);
    extremes.push_back({{"gyro", "y"}, {"azimuth_deg", p}, {"alpha_deg", alpha_at(p, 1)}});
  }
  // The sign of a gyro's sensitivity is unknown a priori: compare phases modulo 180°.
  auto off180 = [](double d) {
    d = wrap_deg(d);
    return d > 90.0 ? d - 180.0 : (d <= -90.0 ? d + 180.0 : d);
  };
  r.diagnostics = {
      {"segments", segs},
      {"fits",
       {{"x_open", fit_json(fx_open)},
        {"x_shielded", fit_json(fx_sh)},
        {"y_open", fit_json(fy_open)},
        {"y_shielded", fit_json(fy_sh)}}},
      {"field_L_nt", {units::tesla_to_nt(b_L.x()), units::tesla_to_nt(b_L.y()), units::tesla_to_nt(b_L.z())}},
      {"declination_deg", decl_deg},
      {"dphi_pred_deg", pred_deg},
      {"dphi_x_mag_minus_pred_deg", off180(mx.phase_deg - pred_deg)},
      {"dphi_y_mag_minus_pred_deg", off180(my.phase_deg - pred_deg)},
      {"extremes", extremes},
      {"bias_budget_dph", opt.bias_budget_dph},
      {"trend_degree", deg}};
  std::optional<CoilFit> coil;
  if (coil_segments > 0 && opt.coil) {
    coil = fit_coil_sensitivity(data, *opt.coil);
    add_coil_parameters(r, *coil);
    r.diagnostics["coil"] = coil->diagnostics;
  } else if (coil_segments > 0) {
    r.diagnostics["coil"] = {
        {"ignored_segments", coil_segments},
        {"why", "the run's rig configuration has no coil (ut_per_a, axis): no applied-field fit"}};
  }
  const double worst =
      std::max(mx.amplitude_dph + std::abs(mx.offset_dph), my.amplitude_dph + std::abs(my.offset_dph));
  const bool needed = worst > opt.bias_budget_dph;
  r.diagnostics["shielding_needed"] = needed;
  r.verdict = printf_string(
      "magnetic error amplitude X %.4f ± %.4f °/h, Y %.4f ± %.4f °/h (open − shielded); phase X %.1f°, Y "
      "%.1f° vs "
      "%.1f° predicted from the declination %.1f°; worst case %.4f °/h %s the bias budget %.3f °/h: %s",
      mx.amplitude_dph, mx.amplitude_se_dph, my.amplitude_dph, my.amplitude_se_dph, mx.phase_deg,
      my.phase_deg, pred_deg, decl_deg, worst, needed ? "exceeds" : "is within", opt.bias_budget_dph,
      needed ? "shield the unit (or compensate the field) for the ground calibration"
             : "shielding is not needed for the ground calibration");
  if (coil) {
    std::string c = "; with the coil (" + std::to_string(coil->azimuths) + " azimuths):";
    for (const auto& g : coil->gyros)
      c += printf_string(" g%d %.5f ± %.5f °/h/µT at %.1f ± %.1f° (axial %.5f ± %.5f)", g.gyro,
                         g.sens_dph_per_ut, g.sens_se, g.dir_deg, g.dir_se_deg, g.axial_dph_per_ut,
                         g.axial_se);
    r.verdict += c;
  }
  return r;
}

MagneticTruth magnetic_truth(const std::vector<core::GyroErrorModel>& gyros, const core::Misalignment& mis,
                             const Vec3& field_L, double attenuation, int gyro_x, int gyro_y) {
  std::vector<double> psi, dx, dy;
  auto mag_dph = [&](int g, const Vec3& b_P) {
    const auto& e = gyros.at(static_cast<std::size_t>(g - 1));
    const Vec3 a = core::sensitive_axis(g, mis);
    const Vec3 u = core::coil_direction(g, a, e.mag_dir_deg);
    return units::rads_to_dph(core::gyro_output_rads(e, a, u, Vec3::Zero(), b_P, 25.0, 0.0));
  };
  for (int i = 0; i < 24; ++i) {
    const double p = deg_to_rad(15.0 * i);
    const Vec3 b_P = core::field_P_level(field_L, p);
    psi.push_back(p);
    dx.push_back(mag_dph(gyro_x, b_P) - mag_dph(gyro_x, b_P / attenuation));
    dy.push_back(mag_dph(gyro_y, b_P) - mag_dph(gyro_y, b_P / attenuation));
  }
  return {sine_form(fit_harmonic(psi, dx)), cosine_form(fit_harmonic(psi, dy))};
}

}  // namespace fogrig::pipelines
