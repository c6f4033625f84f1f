#include "procedures/pipelines/magnetic_coil.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "core/units.hpp"
#include "procedures/pipelines/lsq.hpp"

namespace fogrig::pipelines {

using core::Mat3;
using core::Vec3;

namespace {

constexpr double kSameAzimuthDeg = 0.05;
constexpr double kMinCurrentSpanA = 1e-3;
constexpr int kMinAzimuths = 5;

double azimuth_gap_deg(double a, double b) {
  const double d = std::fmod(std::abs(a - b), 360.0);
  return std::min(d, 360.0 - d);
}

double wrap180(double a) {
  a = std::fmod(a, 360.0);
  if (a <= -180.0) a += 360.0;
  if (a > 180.0) a -= 360.0;
  return a;
}

struct Group {
  double azimuth_deg = 0;
  std::vector<double> current_a;
  std::vector<std::vector<double>> mean_dph;  // [segment][gyro]
  std::vector<std::string> labels;
};

}  // namespace

CoilSensitivity decompose_coil_sensitivity(int gyro, const Vec3& m, const Mat3& cov) {
  CoilSensitivity c;
  c.gyro = gyro;
  c.m_dph_per_ut = m;
  c.cov = cov;
  const Vec3 a = core::sensitive_axis(gyro, core::Misalignment{});
  const Vec3 u0 = core::coil_direction(gyro, a, 0.0), v0 = core::coil_direction(gyro, a, 90.0);
  const double p = m.dot(u0), q = m.dot(v0);
  c.sens_dph_per_ut = std::hypot(p, q);
  c.dir_deg = wrap180(units::rad_to_deg(std::atan2(q, p)));
  c.axial_dph_per_ut = m.dot(a);
  const double s = std::max(c.sens_dph_per_ut, 1e-300);
  const Vec3 g_s = (p * u0 + q * v0) / s;
  const Vec3 g_dir = (p * v0 - q * u0) / (s * s);
  c.sens_se = std::sqrt(std::max(0.0, g_s.dot(cov * g_s)));
  c.dir_se_deg = units::rad_to_deg(std::sqrt(std::max(0.0, g_dir.dot(cov * g_dir))));
  c.axial_se = std::sqrt(std::max(0.0, a.dot(cov * a)));
  return c;
}

CoilFit fit_coil_sensitivity(const RunData& data, const CoilGeometry& coil) {
  if (!(coil.ut_per_a > 0)) throw std::invalid_argument("magnetic: the coil constant ut_per_a must be > 0");
  std::vector<Group> groups;
  std::size_t gyros = 0;
  for (const auto& s : data.segments) {
    const auto& c = s.conditions;
    if (!c.coil_current_a || std::abs(*c.coil_current_a) < kMinCurrentSpanA || !c.azimuth_deg ||
        c.setup != Setup::z_up || c.shield.value_or(false) || s.samples() == 0)
      continue;
    gyros = gyros == 0 ? s.rate_rads.size() : std::min(gyros, s.rate_rads.size());
    if (groups.empty() || azimuth_gap_deg(groups.back().azimuth_deg, *c.azimuth_deg) > kSameAzimuthDeg)
      groups.push_back(Group{*c.azimuth_deg, {}, {}, {}});
    Group& g = groups.back();
    g.current_a.push_back(*c.coil_current_a);
    std::vector<double> means;
    for (const auto& ch : s.rate_rads) means.push_back(units::rads_to_dph(mean_of(ch, s.label)));
    g.mean_dph.push_back(std::move(means));
    g.labels.push_back(s.label);
  }
  // Per azimuth: the slope of each gyro's mean against the current (°/h per A).
  std::vector<double> psi_deg;
  std::vector<std::vector<double>> slope;  // [azimuth][gyro]
  nlohmann::json per_azimuth = nlohmann::json::array();
  for (const auto& g : groups) {
    const auto [lo, hi] = std::minmax_element(g.current_a.begin(), g.current_a.end());
    if (*hi - *lo < kMinCurrentSpanA) continue;
    double i_mean = 0;
    for (double i : g.current_a) i_mean += i;
    i_mean /= static_cast<double>(g.current_a.size());
    double sii = 0;
    for (double i : g.current_a) sii += (i - i_mean) * (i - i_mean);
    std::vector<double> b(gyros, 0.0);
    for (std::size_t k = 0; k < gyros; ++k) {
      double y_mean = 0;
      for (const auto& m : g.mean_dph) y_mean += m[k];
      y_mean /= static_cast<double>(g.mean_dph.size());
      double siy = 0;
      for (std::size_t j = 0; j < g.current_a.size(); ++j)
        siy += (g.current_a[j] - i_mean) * (g.mean_dph[j][k] - y_mean);
      b[k] = siy / sii;
    }
    psi_deg.push_back(g.azimuth_deg);
    per_azimuth.push_back({{"azimuth_deg", g.azimuth_deg},
                           {"segments", g.labels},
                           {"currents_a", g.current_a},
                           {"slope_dph_per_a", b}});
    slope.push_back(std::move(b));
  }
  if (static_cast<int>(psi_deg.size()) < kMinAzimuths)
    throw std::invalid_argument("magnetic: the coil fit needs at least " + std::to_string(kMinAzimuths) +
                                " azimuths with segments at two coil currents, found " +
                                std::to_string(psi_deg.size()));
  const auto n = static_cast<Eigen::Index>(psi_deg.size());
  Eigen::MatrixXd A(n, 3);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Vec3 f = coil.ut_per_a *
                   core::R_L_P_level(units::deg_to_rad(psi_deg[static_cast<std::size_t>(i)])).transpose() *
                   coil.axis_L;
    A.row(i) = f.transpose();
  }
  if (matrix_rank(A) < 3)
    throw std::invalid_argument(
        "magnetic: the coil's field at these azimuths does not determine all three components of a gyro's "
        "sensitivity (the coil's axis needs both a horizontal and a vertical part, the azimuths a spread)");
  CoilFit fit;
  fit.azimuths = static_cast<int>(n);
  nlohmann::json rms = nlohmann::json::array();
  for (std::size_t k = 0; k < gyros; ++k) {
    Eigen::VectorXd b(n);
    for (Eigen::Index i = 0; i < n; ++i) b(i) = slope[static_cast<std::size_t>(i)][k];
    const LsqFit f = least_squares(A, b);
    // The covariance rests on the residual scatter of few azimuths (ν = n − 3, 10 for 13): the
    // error over its SE is then Student-t, with tails far heavier than a normal's (beyond 5 SE
    // 20× as often at ν = 10). Scaled by ν/(ν − 2), the t's variance, the SE is the error's
    // true standard deviation, and the 3- and 5-SE rates come close to the normal's.
    const double nu = static_cast<double>(n - 3);
    Mat3 cov = f.cov * (nu > 2.0 ? nu / (nu - 2.0) : 3.0);
    const Vec3 m = f.x;
    CoilSensitivity c = decompose_coil_sensitivity(static_cast<int>(k + 1), m, cov);
    // The coil constant's calibration scales m as a whole: the magnitudes, not the direction.
    const double rel = coil.ut_per_a_rel_uncertainty;
    c.sens_se = std::hypot(c.sens_se, rel * c.sens_dph_per_ut);
    c.axial_se = std::hypot(c.axial_se, rel * c.axial_dph_per_ut);
    rms.push_back(f.rms);
    fit.gyros.push_back(c);
  }
  fit.diagnostics = {{"azimuths", per_azimuth},
                     {"residual_rms_dph_per_a", rms},
                     {"ut_per_a", coil.ut_per_a},
                     {"axis_L", {coil.axis_L.x(), coil.axis_L.y(), coil.axis_L.z()}},
                     {"ut_per_a_rel_uncertainty", coil.ut_per_a_rel_uncertainty}};
  return fit;
}

void add_coil_parameters(Result& r, const CoilFit& fit) {
  for (const auto& c : fit.gyros) {
    const std::string g = "_g" + std::to_string(c.gyro);
    r.parameters.push_back({"mag_sens" + g, "deg/h/uT", c.sens_dph_per_ut, c.sens_se, std::nullopt});
    r.parameters.push_back({"mag_dir" + g, "deg", c.dir_deg, c.dir_se_deg, std::nullopt});
    r.parameters.push_back({"mag_axial" + g, "deg/h/uT", c.axial_dph_per_ut, c.axial_se, std::nullopt});
  }
}

std::vector<CoilSensitivity> coil_sensitivity_truth(const std::vector<core::GyroErrorModel>& gyros,
                                                    const core::Misalignment& misalignment) {
  std::vector<CoilSensitivity> out;
  for (std::size_t k = 0; k < gyros.size(); ++k) {
    const int g = static_cast<int>(k + 1);
    const auto& e = gyros[k];
    const Vec3 a = core::sensitive_axis(g, misalignment);
    const Vec3 m = e.mag_dph_per_ut * core::coil_direction(g, a, e.mag_dir_deg) + e.mag_axial_dph_per_ut * a;
    out.push_back(decompose_coil_sensitivity(g, m, Mat3::Zero()));
  }
  return out;
}

}  // namespace fogrig::pipelines
