#include "procedures/pipelines/axes_m2.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include "core/units.hpp"
#include "procedures/pipelines/lsq.hpp"
#include "procedures/pipelines/text_format.hpp"

namespace fogrig::pipelines {

using core::Mat3;
using core::Quat;
using core::Vec3;

namespace {

// The six angles of gyros 1–3, in result order.
constexpr int kParams = 6;
const char* const kNames[kParams] = {"d12", "d13", "d21", "d23", "d31", "d32"};

std::array<double, kParams> get6(const core::Misalignment& m) {
  return {m.d12, m.d13, m.d21, m.d23, m.d31, m.d32};
}
core::Misalignment with6(core::Misalignment m, const std::array<double, kParams>& v) {
  m.d12 = v[0], m.d13 = v[1], m.d21 = v[2], m.d23 = v[3], m.d31 = v[4], m.d32 = v[5];
  return m;
}

// Rows a_1..a_3 of the triad.
Mat3 triad(const core::Misalignment& m) {
  Mat3 A;
  for (int j = 0; j < 3; ++j) A.row(j) = core::sensitive_axis(j + 1, m).transpose();
  return A;
}

// ∂(A·u)/∂δ_i at nominal axes: the extra body rate per unit table rate about u for each angle.
Eigen::Matrix<double, 3, kParams> lean_sensitivity(const Vec3& u) {
  Eigen::Matrix<double, 3, kParams> V;
  const double eps = 1e-6;
  const Mat3 A0 = triad(core::Misalignment{});
  for (int i = 0; i < kParams; ++i) {
    std::array<double, kParams> v{};
    v[static_cast<std::size_t>(i)] = eps;
    V.col(i) = (triad(with6(core::Misalignment{}, v)) - A0) * u / eps;
  }
  return V;
}

// ∫₀^θ R_z(ϑ) dϑ (R_z right-handed about Up of L).
Mat3 integrated_rotation(double theta) {
  Mat3 M;
  M << std::sin(theta), -(1.0 - std::cos(theta)), 0.0, 1.0 - std::cos(theta), std::sin(theta), 0.0, 0.0, 0.0,
      theta;
  return M;
}

struct Static {
  Setup setup;
  Vec3 omega_P_earth;  // Earth rate in P at this position
  Vec3 mean;           // gyros 1–3
  Vec3 sd;
  double duration_s;
  std::size_t n;
};

struct Turn {
  const SegmentData* seg;
  double psi0, theta, T_s;
};

struct BiasEstimate {
  Vec3 bias = Vec3::Zero();
  Vec3 se = Vec3::Zero();
  Vec3 arw = Vec3::Zero();  // rad/√s
};

BiasEstimate bias_for(const std::vector<Static>& statics, Setup setup, const Mat3& A) {
  std::vector<const Static*> use;
  for (const auto& s : statics)
    if (s.setup == setup) use.push_back(&s);
  if (use.empty())
    for (const auto& s : statics) use.push_back(&s);
  BiasEstimate e;
  double total = 0;
  Vec3 arw2 = Vec3::Zero();
  std::vector<Vec3> per;
  for (const auto* s : use) {
    const Vec3 b = s->mean - A * s->omega_P_earth;
    per.push_back(b);
    e.bias += b * s->duration_s;
    total += s->duration_s;
    arw2 += (s->sd.array().square() * (s->duration_s / static_cast<double>(s->n)) * s->duration_s).matrix();
  }
  e.bias /= total;
  e.arw = (arw2 / total).cwiseSqrt();
  Vec3 se2 = (e.arw.array().square() / total).matrix();
  if (per.size() >= 2) {
    Vec3 q = Vec3::Zero();
    for (const auto& b : per) q += (b - e.bias).cwiseAbs2();
    se2 = se2.cwiseMax(q / static_cast<double>(per.size() - 1) / static_cast<double>(per.size()));
  }
  e.se = se2.cwiseSqrt();
  return e;
}

// Horizontal (North, West) components of the computed attitude's error after a turn, rad.
Eigen::Vector2d tilt_error(const RunData& d, const Turn& t, const Mat3& A, const Vec3& bias,
                           const Vec3& earth_L) {
  const Mat3 Ainv = A.inverse();
  std::vector<Vec3> w;
  w.reserve(t.seg->samples());
  for (std::size_t k = 0; k < t.seg->samples(); ++k) {
    const Vec3 raw(t.seg->rate_rads[0][k], t.seg->rate_rads[1][k], t.seg->rate_rads[2][k]);
    w.push_back(Ainv * (raw - bias));
  }
  const Setup s = t.seg->conditions.setup;
  const Quat q0(R_L_P_setup(s, t.psi0));
  const Quat q_end = strapdown_attitude(q0, w, d.rate_hz, earth_L);
  const Quat q_ref(R_L_P_setup(s, t.psi0 - t.theta));
  const Vec3 phi = core::quat_log((q_end * q_ref.conjugate()).normalized());
  return phi.head<2>();
}

}  // namespace

Quat strapdown_attitude(const Quat& q0, const std::vector<Vec3>& omega_P, double rate_hz,
                        const Vec3& earth_rate_L) {
  if (!(rate_hz > 0.0)) throw std::invalid_argument("strapdown: rate_hz must be > 0");
  const double T0 = 1.0 / rate_hz;
  const Quat q_earth = core::quat_exp(-earth_rate_L * T0);  // L turns with the Earth: remove it
  Quat q = q0.normalized();
  Vec3 prev = Vec3::Zero();
  for (const Vec3& w : omega_P) {
    const Vec3 dth = w * T0;
    const Vec3 phi = dth + prev.cross(dth) / 12.0;  // coning correction (one sample + previous)
    q = (q_earth * q * core::quat_exp(phi)).normalized();
    prev = dth;
  }
  return q;
}

Result analyze_axes_m2(const RunData& data, const AxesM2Options& opt) {
  validate(data, 3);
  if (opt.iterations < 1) throw std::invalid_argument("axes-m2: iterations must be ≥ 1");
  const Vec3 earth_L = core::earth_rate_L(data.site);
  const double T0 = 1.0 / data.rate_hz;
  std::vector<Static> statics;
  std::vector<Turn> turns;
  for (const auto& s : data.segments) {
    const auto& c = s.conditions;
    if (s.kind == "static") {
      if (!c.azimuth_deg)
        throw std::invalid_argument("axes-m2: static segment '" + s.label + "' has no azimuth_deg");
      Static st{c.setup,
                R_L_P_setup(c.setup, units::deg_to_rad(*c.azimuth_deg)).transpose() * earth_L,
                {},
                {},
                static_cast<double>(s.samples()) * T0,
                s.samples()};
      for (int j = 0; j < 3; ++j) {
        const auto& ch = s.rate_rads[static_cast<std::size_t>(j)];
        const double m = mean_of(ch, s.label);
        long double q = 0;
        for (double v : ch) q += (v - m) * (v - m);
        st.mean(j) = m;
        st.sd(j) =
            ch.size() > 1 ? std::sqrt(static_cast<double>(q / static_cast<long double>(ch.size() - 1))) : 0.0;
      }
      statics.push_back(st);
    } else if (s.kind == "turn") {
      if (!c.azimuth_deg || !c.turn_deg)
        throw std::invalid_argument("axes-m2: turn segment '" + s.label + "' needs azimuth_deg and turn_deg");
      if (*c.turn_deg == 0.0)
        throw std::invalid_argument("axes-m2: turn segment '" + s.label + "' has turn_deg 0");
      turns.push_back({&s, units::deg_to_rad(*c.azimuth_deg), units::deg_to_rad(*c.turn_deg),
                       static_cast<double>(s.samples()) * T0});
    }
  }
  if (turns.empty())
    throw std::invalid_argument("axes-m2: no turn segments (kind \"turn\"; 180° flat turns)");
  if (statics.empty())
    throw std::invalid_argument("axes-m2: no static segments (kind \"static\") for the biases");

  std::array<double, kParams> est = get6(opt.prior);
  const std::array<double, kParams> prior = est;
  std::vector<Eigen::Vector2d> tilt_first(turns.size()), tilt_last(turns.size());
  LsqFit fit;
  std::vector<int> cols;
  std::vector<std::string> undetermined;
  for (int it = 0; it <= opt.iterations; ++it) {
    const core::Misalignment cur = with6(opt.prior, est);
    const Mat3 A = triad(cur);
    Eigen::MatrixXd J(2 * static_cast<Eigen::Index>(turns.size()), kParams);
    Eigen::VectorXd y(J.rows()), w(J.rows());
    for (std::size_t i = 0; i < turns.size(); ++i) {
      const Turn& t = turns[i];
      const Setup s = t.seg->conditions.setup;
      const BiasEstimate be = bias_for(statics, s, A);
      const Eigen::Vector2d e = tilt_error(data, t, A, be.bias, earth_L);
      if (it == 0) tilt_first[i] = e;
      tilt_last[i] = e;
      const Vec3 u = up_axis_P(s);
      const Eigen::Matrix<double, 3, kParams> Jt =
          integrated_rotation(t.theta) * R_L_P_setup(s, t.psi0) * lean_sensitivity(u);
      const auto r = static_cast<Eigen::Index>(2 * i);
      J.middleRows(r, 2) = Jt.topRows<2>();
      y.segment<2>(r) = e;
      // Noise of the two horizontal gyros: ARW over the segment and the bias error × T.
      double arw2 = 0, se2 = 0;
      int nh = 0;
      for (int j = 0; j < 3; ++j) {
        if (std::abs(u(j)) >= 0.5) continue;
        arw2 += be.arw(j) * be.arw(j);
        se2 += be.se(j) * be.se(j);
        ++nh;
      }
      const double var = (arw2 / nh) * t.T_s + (se2 / nh) * t.T_s * t.T_s + 1e-18;  // floor: noise-free data
      w(r) = w(r + 1) = 1.0 / var;
    }
    if (it == opt.iterations) break;  // the last pass only gives the tilts after compensation
    if (it == 0) {
      for (int k = 0; k < kParams; ++k) {
        if (J.col(k).norm() > 1e-3)
          cols.push_back(k);
        else
          undetermined.push_back(kNames[k]);
      }
      if (cols.empty())
        throw std::invalid_argument(
            "axes-m2: the turns determine none of the six angles (need turns of ≈ 180°)");
    }
    Eigen::MatrixXd Js(J.rows(), static_cast<Eigen::Index>(cols.size()));
    for (std::size_t k = 0; k < cols.size(); ++k) Js.col(static_cast<Eigen::Index>(k)) = J.col(cols[k]);
    if (matrix_rank(w.cwiseSqrt().asDiagonal() * Js) < static_cast<int>(cols.size()))
      throw std::invalid_argument(
          "axes-m2: the turns do not determine the angles (need turns with Z, X and Y up)");
    fit = least_squares(Js, y, w, /*known_weights=*/true);
    for (std::size_t k = 0; k < cols.size(); ++k)
      est[static_cast<std::size_t>(cols[k])] += fit.x(static_cast<Eigen::Index>(k));
  }

  Result res;
  res.pipeline = "axes-m2";
  res.version = 1;
  res.run = data.run;
  double worst_se = 0;
  for (std::size_t k = 0; k < cols.size(); ++k) {
    const int c = cols[k];
    const double se =
        units::rad_to_arcsec(std::sqrt(fit.cov(static_cast<Eigen::Index>(k), static_cast<Eigen::Index>(k))));
    worst_se = std::max(worst_se, se);
    res.parameters.push_back(
        {kNames[c], "arcsec", units::rad_to_arcsec(est[static_cast<std::size_t>(c)]), se, std::nullopt});
  }
  std::sort(res.parameters.begin(), res.parameters.end(),
            [](const Parameter& a, const Parameter& b) { return a.name < b.name; });
  nlohmann::json per = nlohmann::json::array();
  double rms_before = 0, rms_after = 0;
  for (std::size_t i = 0; i < turns.size(); ++i) {
    const auto& t = turns[i];
    const double b = units::rad_to_arcsec(tilt_first[i].norm()),
                 a = units::rad_to_arcsec(tilt_last[i].norm());
    rms_before += b * b;
    rms_after += a * a;
    per.push_back({{"turn", t.seg->label},
                   {"setup", std::string(to_string(t.seg->conditions.setup))},
                   {"turn_deg", units::rad_to_deg(t.theta)},
                   {"duration_s", t.T_s},
                   {"tilt_error_before_arcsec",
                    {units::rad_to_arcsec(tilt_first[i](0)), units::rad_to_arcsec(tilt_first[i](1))}},
                   {"tilt_error_after_arcsec",
                    {units::rad_to_arcsec(tilt_last[i](0)), units::rad_to_arcsec(tilt_last[i](1))}}});
  }
  rms_before = std::sqrt(rms_before / static_cast<double>(turns.size()));
  rms_after = std::sqrt(rms_after / static_cast<double>(turns.size()));
  nlohmann::json prior_json = nlohmann::json::object();
  for (int k = 0; k < kParams; ++k)
    prior_json[kNames[k]] = units::rad_to_arcsec(prior[static_cast<std::size_t>(k)]);
  res.diagnostics = {{"turns", per},
                     {"static_segments", statics.size()},
                     {"iterations", opt.iterations},
                     {"prior_arcsec", prior_json},
                     {"undetermined", undetermined},
                     {"tilt_rms_before_arcsec", rms_before},
                     {"tilt_rms_after_arcsec", rms_after},
                     {"attitude_error_dropped", rms_after < rms_before}};
  res.verdict = printf_string(
      "%zu axis angles of gyros 1–3 from %zu turns by the strapdown method; largest standard error %.2f″; "
      "tilt error "
      "after the turns %.2f″ RMS with the nominal axes, %.2f″ with the estimated ones",
      cols.size(), turns.size(), worst_se, rms_before, rms_after);
  return res;
}

}  // namespace fogrig::pipelines
