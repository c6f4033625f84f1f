#include "procedures/pipelines/axes_m1.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "core/gyro_model.hpp"
#include "core/units.hpp"
#include "procedures/pipelines/lsq.hpp"
#include "procedures/pipelines/text_format.hpp"

namespace fogrig::pipelines {

using core::Vec3;

namespace {

const char* const kAngleNames[8] = {"d12", "d13", "d21", "d23", "d31", "d32", "d42", "d43"};

// Exact constants of the skew gyro: cos/sin(γ − π/2) and their products with cos(π/4).
const double kCg = std::sqrt(2.0 / 3.0), kSg = 1.0 / std::sqrt(3.0);
const double kCg2 = kCg / std::sqrt(2.0), kSg2 = kSg / std::sqrt(2.0);

// Coefficients of gyro g's two angles (in kAngleNames order, pair g) for reference angles Θ.
Eigen::Vector2d angle_coeffs(int g, const Vec3& th) {
  switch (g) {
    case 1:
      return {-th.z(), th.y()};  // d12, d13
    case 2:
      return {th.z(), -th.x()};  // d21, d23
    case 3:
      return {-th.y(), th.x()};  // d31, d32
    default:
      return {kCg * th.z() - kSg2 * (th.x() + th.y()), kCg2 * (th.x() - th.y())};  // d42, d43
  }
}

Vec3 nominal_axis(int g) { return core::sensitive_axis(g, core::Misalignment{}); }

struct StaticInfo {
  Setup setup;
  double drift_rads[4];      // mean − nominal Earth projection
  double sample_sd_rads[4];  // sample standard deviation
  double duration_s;
  std::size_t n;
};

struct Prepared {
  std::vector<StaticInfo> statics;
  struct Turn {
    const SegmentData* seg;
    Vec3 theta_ref;  // reference angles about P, rad
    double T_s;
    double theta[4];  // Σ ω̃ T0
    double turn_rad;
  };
  std::vector<Turn> turns;
};

// Reference angles over a turn whose table-angle profile is not uniform (a real turn: the
// segment holds the acceleration, the deceleration and the settling): the profile ϑ(t) is taken
// from the gyro along the turn axis, Earth rate removed and normalised to the measured turn
// angle (so its scale factor and bias do not matter to first order), and the Earth rate is
// integrated along it. For a uniform turn this equals turn_reference_angles().
Vec3 profile_reference_angles(const RunData& d, const SegmentData& s, double psi0, double turn) {
  const Setup setup = s.conditions.setup;
  const Vec3 up = up_axis_P(setup);
  const Vec3 earth_L = core::earth_rate_L(d.site);
  const double T0 = 1.0 / d.rate_hz;
  const std::size_t n = s.samples();
  // Gyro j whose nominal axis is the up axis.
  int g_up = 3;
  for (int g = 1; g <= 3; ++g)
    if (nominal_axis(g).dot(up) > 0.5) g_up = g;
  std::vector<double> cum(n + 1, 0.0);
  const double w_up_earth = earth_L.z();
  for (std::size_t k = 0; k < n; ++k)
    cum[k + 1] = cum[k] + (s.rate_rads[static_cast<std::size_t>(g_up - 1)][k] - w_up_earth) * T0;
  const double total = cum[n];
  // A segment that does not span the whole motion cannot give the reference angles: the gyro
  // along the turn axis sees it (its scale factor is far below 1 %).
  if (!(std::abs(total - turn) <= 0.01 * std::abs(turn)))
    throw std::invalid_argument(printf_string(
        "axes: turn segment '%s' does not hold the whole turn: the gyro along the turn axis integrates %.2f° "
        "against turn_deg %.2f° (the segment must span the motion, from before it starts to after the table "
        "settled)",
        s.label.c_str(), units::rad_to_deg(total), units::rad_to_deg(turn)));
  Vec3 sum = Vec3::Zero();
  for (std::size_t k = 0; k < n; ++k) {
    const double theta_mid = 0.5 * (cum[k] + cum[k + 1]) / total * turn;
    sum += R_L_P_setup(setup, psi0 - theta_mid).transpose() * earth_L * T0;
  }
  return sum + turn * up;
}

Prepared prepare(const RunData& d) {
  validate(d, 4);
  Prepared p;
  const Vec3 earth_L = core::earth_rate_L(d.site);
  const double T0 = 1.0 / d.rate_hz;
  for (const auto& s : d.segments) {
    if (s.kind == "static") {
      if (!s.conditions.azimuth_deg)
        throw std::invalid_argument("axes: static segment '" + s.label + "' has no azimuth_deg");
      StaticInfo si{s.conditions.setup, {}, {}, static_cast<double>(s.samples()) * T0, s.samples()};
      const Vec3 w_P =
          R_L_P_setup(s.conditions.setup, units::deg_to_rad(*s.conditions.azimuth_deg)).transpose() * earth_L;
      for (int g = 1; g <= 4; ++g) {
        const auto& ch = s.rate_rads[g - 1];
        const double m = mean_of(ch, s.label);
        long double q = 0;
        for (double v : ch) q += (v - m) * (v - m);
        si.drift_rads[g - 1] = m - nominal_axis(g).dot(w_P);
        si.sample_sd_rads[g - 1] = ch.size() > 1 ? std::sqrt(static_cast<double>(q / (ch.size() - 1))) : 0.0;
      }
      p.statics.push_back(si);
    } else if (s.kind == "turn") {
      const auto& c = s.conditions;
      if (!c.azimuth_deg || !c.turn_deg)
        throw std::invalid_argument("axes: turn segment '" + s.label + "' needs azimuth_deg and turn_deg");
      Prepared::Turn t{&s, {}, static_cast<double>(s.samples()) * T0, {}, units::deg_to_rad(*c.turn_deg)};
      if (t.turn_rad == 0.0)
        throw std::invalid_argument("axes: turn segment '" + s.label + "' has turn_deg 0");
      t.theta_ref = profile_reference_angles(d, s, units::deg_to_rad(*c.azimuth_deg), t.turn_rad);
      for (int g = 1; g <= 4; ++g) {
        long double sum = 0;
        for (double v : s.rate_rads[g - 1]) sum += v;
        t.theta[g - 1] = static_cast<double>(sum) * T0;
      }
      p.turns.push_back(t);
    }
  }
  if (p.turns.empty()) throw std::invalid_argument("axes: no turn segments (kind \"turn\")");
  if (p.statics.empty())
    throw std::invalid_argument("axes: no static segments (kind \"static\") for the drift estimates");
  return p;
}

// Drift (rad/s) of gyro g for a turn in `setup`, its standard error, and the ARW (rad/√s).
struct DriftEstimate {
  double drift = 0, se = 0, arw = 0;
};
DriftEstimate drift_for(const Prepared& p, Setup setup, int g, bool pooled = false) {
  std::vector<const StaticInfo*> use;
  for (const auto& s : p.statics)
    if (s.setup == setup && !pooled) use.push_back(&s);
  if (use.empty())
    for (const auto& s : p.statics) use.push_back(&s);
  DriftEstimate e;
  double total = 0, arw2 = 0;
  for (const auto* s : use) {
    e.drift += s->drift_rads[g - 1] * s->duration_s;
    total += s->duration_s;
    arw2 +=
        std::pow(s->sample_sd_rads[g - 1], 2) * (s->duration_s / static_cast<double>(s->n)) * s->duration_s;
  }
  e.drift /= total;
  e.arw = std::sqrt(arw2 / total);     // white-noise density from the sample scatter
  double se2 = e.arw * e.arw / total;  // white-noise error of the mean
  if (use.size() >= 2) {               // scatter between segments catches the slow drift
    double q = 0;
    for (const auto* s : use) q += std::pow(s->drift_rads[g - 1] - e.drift, 2);
    se2 = std::max(se2, q / static_cast<double>(use.size() - 1) / static_cast<double>(use.size()));
  }
  e.se = std::sqrt(se2);
  return e;
}

}  // namespace

Vec3 turn_reference_angles(const core::Site& site, Setup setup, double psi0, double turn, double T) {
  if (!(T > 0.0)) throw std::invalid_argument("turn_reference_angles: duration must be > 0");
  const Vec3 w = core::earth_rate_L(site);
  const double omega = turn / T;
  const double A = w.x() / omega * (std::sin(psi0) - std::sin(psi0 - turn));
  const double B = w.x() / omega * (std::cos(psi0 - turn) - std::cos(psi0));
  const double V = w.z() * T + turn;
  switch (setup) {
    case Setup::z_up:
      return {A, B, V};
    case Setup::x_up:
      return {V, A, B};
    case Setup::y_up:
      return {B, V, A};
  }
  return {A, B, V};
}

Result analyze_axes_m1(const RunData& data) {
  const Prepared p = prepare(data);
  const auto rows = static_cast<Eigen::Index>(4 * p.turns.size());
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(rows, 8);
  Eigen::VectorXd b(rows), w(rows);
  nlohmann::json eq = nlohmann::json::array();
  Eigen::Index r = 0;
  for (const auto& t : p.turns) {
    const Vec3& th = t.theta_ref;
    for (int g = 1; g <= 4; ++g, ++r) {
      const DriftEstimate de_setup = drift_for(p, t.seg->conditions.setup, g);
      // The weights use the noise pooled over all static segments, so that all rows of a gyro
      // weigh alike: the skew gyro's scale-factor residual is then orthogonal to its two angle
      // columns (their coefficients sum to zero over the three setups) and cannot leak in.
      const DriftEstimate de = drift_for(p, t.seg->conditions.setup, g, /*pooled=*/true);
      A.block<1, 2>(r, 2 * (g - 1)) = angle_coeffs(g, th).transpose();
      b(r) = t.theta[g - 1] - de_setup.drift * t.T_s - nominal_axis(g).dot(th);
      // Floor 1e-9 rad (0.0002″): noise-free data must not give weights from rounding noise.
      const double var = de.arw * de.arw * t.T_s + std::pow(de.se * t.T_s, 2) + 1e-18;
      w(r) = 1.0 / var;
    }
  }
  // Rows whose coefficients are tiny (axis along the turn axis) only carry the scale-factor error.
  if (matrix_rank(A) < 8)
    throw std::invalid_argument(
        "axes-m1: the turns do not determine the 8 angles (need turns with Z, X and Y up)");
  const LsqFit f = least_squares(A, b, w, /*known_weights=*/true);
  Result res;
  res.pipeline = "axes-m1";
  res.version = 1;
  res.run = data.run;
  for (int k = 0; k < 8; ++k)
    res.parameters.push_back({kAngleNames[k], "arcsec", units::rad_to_arcsec(f.x(k)),
                              units::rad_to_arcsec(std::sqrt(f.cov(k, k))), std::nullopt});
  r = 0;
  double worst_info_resid = 0;
  for (const auto& t : p.turns) {
    for (int g = 1; g <= 4; ++g, ++r) {
      const double coeff = A.row(r).norm();
      const bool informative = coeff > 0.1 * std::abs(t.turn_rad);
      const double resid = f.residuals(r);
      nlohmann::json e{{"turn", t.seg->label},
                       {"setup", std::string(to_string(t.seg->conditions.setup))},
                       {"gyro", g},
                       {"residual_arcsec", units::rad_to_arcsec(resid)},
                       {"informative", informative}};
      // Gyros 1–3 along the turn axis, and the skew gyro in every turn (its scale-factor
      // residual is orthogonal to its angle columns), show k_j·(a_j·Θ) here.
      if (!informative || g == 4)
        e["implied_sf_error_ppm"] = units::to_ppm(resid / (nominal_axis(g).dot(t.theta_ref)));
      else
        worst_info_resid = std::max(worst_info_resid, std::abs(units::rad_to_arcsec(resid)));
      eq.push_back(e);
    }
  }
  double worst_se = 0;
  for (const auto& prm : res.parameters) worst_se = std::max(worst_se, *prm.std_error);
  res.diagnostics = {
      {"equations", eq},
      {"turns", p.turns.size()},
      {"static_segments", p.statics.size()},
      {"a_posteriori_sigma_arcsec", units::rad_to_arcsec(std::sqrt(f.rss / std::max(f.dof, 1)))},
      {"dof", f.dof}};
  res.verdict = printf_string(
      "8 axis angles from %zu turns by method 1; largest standard error %.2f″, largest residual of the "
      "equations "
      "that carry misalignment %.2f″ (the others show the scale-factor error)",
      p.turns.size(), worst_se, worst_info_resid);
  return res;
}

Result analyze_axes_joint(const RunData& data) {
  const Prepared p = prepare(data);
  const Vec3 earth_L = core::earth_rate_L(data.site);
  const double T0 = 1.0 / data.rate_hz;
  Result res;
  res.pipeline = "axes-joint";
  res.version = 1;
  res.run = data.run;
  nlohmann::json per_gyro = nlohmann::json::object();
  for (int g = 1; g <= 4; ++g) {
    std::vector<Eigen::Matrix<double, 1, 5>> rows;
    std::vector<double> rhs, wts;
    const DriftEstimate noise = drift_for(p, Setup::z_up, g);
    const double arw2 = noise.arw * noise.arw + 1e-20;  // floor: noise-free data
    for (const auto& t : p.turns) {
      const Vec3 up = up_axis_P(t.seg->conditions.setup);
      const double x = nominal_axis(g).dot(up) * t.turn_rad;
      Eigen::Matrix<double, 1, 5> row;
      row << angle_coeffs(g, t.theta_ref).transpose(), x, std::abs(x), t.T_s;
      rows.push_back(row);
      rhs.push_back(t.theta[g - 1] - nominal_axis(g).dot(t.theta_ref));
      wts.push_back(1.0 / (arw2 * t.T_s));
    }
    for (const auto& seg : data.segments) {
      if (seg.kind != "static") continue;
      const double T = static_cast<double>(seg.samples()) * T0;
      const Vec3 th =
          R_L_P_setup(seg.conditions.setup, units::deg_to_rad(*seg.conditions.azimuth_deg)).transpose() *
          earth_L * T;
      long double sum = 0;
      for (double v : seg.rate_rads[g - 1]) sum += v;
      Eigen::Matrix<double, 1, 5> row;
      row << angle_coeffs(g, th).transpose(), 0.0, 0.0, T;
      rows.push_back(row);
      rhs.push_back(static_cast<double>(sum) * T0 - nominal_axis(g).dot(th));
      wts.push_back(1.0 / (arw2 * T));
    }
    Eigen::MatrixXd A(rows.size(), 5);
    Eigen::VectorXd b(rows.size()), w(rows.size());
    for (std::size_t i = 0; i < rows.size(); ++i) {
      A.row(static_cast<Eigen::Index>(i)) = rows[i];
      b(static_cast<Eigen::Index>(i)) = rhs[i];
      w(static_cast<Eigen::Index>(i)) = wts[i];
    }
    // Drop the columns the data cannot separate: asymmetry first, then the scale factor.
    std::vector<int> cols{0, 1, 2, 3, 4};
    std::vector<std::string> dropped;
    auto sub = [&] {
      Eigen::MatrixXd s(A.rows(), static_cast<Eigen::Index>(cols.size()));
      for (std::size_t k = 0; k < cols.size(); ++k) s.col(static_cast<Eigen::Index>(k)) = A.col(cols[k]);
      return s;
    };
    const Eigen::VectorXd sw = w.cwiseSqrt();
    for (int drop : {3, 2}) {
      if (matrix_rank(sw.asDiagonal() * sub()) == static_cast<int>(cols.size())) break;
      cols.erase(std::find(cols.begin(), cols.end(), drop));
      dropped.push_back(drop == 3 ? "sf_asym" : "sf");
    }
    if (rows.size() <= cols.size() || matrix_rank(sw.asDiagonal() * sub()) < static_cast<int>(cols.size()))
      throw std::invalid_argument("axes-joint: gyro " + std::to_string(g) +
                                  ": the segments do not determine the unknowns");
    const LsqFit f = least_squares(sub(), b, w, /*known_weights=*/true);
    const std::string gs = "_g" + std::to_string(g);
    for (std::size_t k = 0; k < cols.size(); ++k) {
      const double est = f.x(static_cast<Eigen::Index>(k));
      const double se = std::sqrt(f.cov(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(k)));
      switch (cols[k]) {
        case 0:
        case 1:
          res.parameters.push_back({kAngleNames[2 * (g - 1) + cols[k]], "arcsec", units::rad_to_arcsec(est),
                                    units::rad_to_arcsec(se), std::nullopt});
          break;
        case 2:
          res.parameters.push_back({"sf" + gs, "ppm", units::to_ppm(est), units::to_ppm(se), std::nullopt});
          break;
        case 3:
          res.parameters.push_back(
              {"sf_asym" + gs, "ppm", units::to_ppm(est), units::to_ppm(se), std::nullopt});
          break;
        default:
          res.parameters.push_back(
              {"bias" + gs, "deg/h", units::rads_to_dph(est), units::rads_to_dph(se), std::nullopt});
      }
    }
    per_gyro["g" + std::to_string(g)] = {
        {"dropped", dropped}, {"equations", rows.size()}, {"chi2_per_dof", f.dof > 0 ? f.rss / f.dof : 0.0}};
  }
  res.diagnostics = {{"gyros", per_gyro}, {"turns", p.turns.size()}, {"static_segments", p.statics.size()}};
  res.verdict = printf_string(
      "joint drift, scale-factor and misalignment estimate from %zu turns and %zu static segments",
      p.turns.size(), p.statics.size());
  return res;
}

}  // namespace fogrig::pipelines
