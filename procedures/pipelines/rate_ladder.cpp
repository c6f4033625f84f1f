#include "procedures/pipelines/rate_ladder.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "core/gyro_model.hpp"
#include "core/units.hpp"
#include "procedures/pipelines/axes_m1.hpp"
#include "procedures/pipelines/lsq.hpp"
#include "procedures/pipelines/text_format.hpp"

namespace fogrig::pipelines {

Result analyze_rate_ladder(const RunData& data, const RateLadderOptions& opt) {
  validate(data, 1);
  const int n_gyros = static_cast<int>(data.segments.empty() ? 0 : data.segments.front().rate_rads.size());
  const double fs = units::dps_to_rads(opt.full_scale_dps);
  Result res;
  res.pipeline = "rate-ladder";
  res.version = 2;
  res.run = data.run;
  nlohmann::json per = nlohmann::json::object();
  std::string verdict;
  for (int g = 1; g <= n_gyros; ++g) {
    const core::Vec3 a = core::sensitive_axis(g, opt.axes);
    std::vector<core::Vec3> v_in;  // input rate vector in P (table + Earth, segment mean)
    std::vector<double> w_out;
    std::vector<const SegmentData*> used;
    Eigen::MatrixXd ups(3, 0);
    for (const auto& s : data.segments) {
      const auto& c = s.conditions;
      if (s.kind != "rate" || !c.rate_dps) continue;
      if (std::abs(a.dot(up_axis_P(c.setup))) <= 0.5) continue;
      const double T = static_cast<double>(s.samples()) / data.rate_hz;
      const double turn = units::dps_to_rads(*c.rate_dps) * T;
      v_in.push_back(
          turn_reference_angles(data.site, c.setup, units::deg_to_rad(c.azimuth_deg.value_or(0.0)), turn, T) /
          T);
      w_out.push_back(mean_of(s.rate_rads[g - 1], s.label));
      used.push_back(&s);
      ups.conservativeResize(3, ups.cols() + 1);
      ups.col(ups.cols() - 1) = up_axis_P(c.setup);
    }
    if (v_in.empty()) continue;  // this gyro was never along the rotation axis
    int pos = 0, neg = 0;
    for (const auto& v : v_in) (a.dot(v) > 0 ? pos : neg)++;
    if (v_in.size() < 4 || pos == 0 || neg == 0)
      throw std::invalid_argument("rate-ladder: gyro " + std::to_string(g) +
                                  " needs ≥ 4 rates of both signs, has " + std::to_string(pos) +
                                  " positive and " + std::to_string(neg) + " negative");
    // Along three independent rotation axes (the skew gyro in the Z, X and Y setups) the
    // sensitivity vector s = (1 + k)·a itself is fitted: no prior axis needed.
    const bool vector = matrix_rank(ups) == 3 && v_in.size() >= 6;
    const std::size_t n = v_in.size();
    // The vector fit has one bias per setup: the unshielded magnetic error (and any mounting
    // effect) differs between setups, and a common bias would leak into s.
    std::vector<Setup> setups;
    for (const auto* s : used)
      if (std::find(setups.begin(), setups.end(), s->conditions.setup) == setups.end())
        setups.push_back(s->conditions.setup);
    const Eigen::Index cols = vector ? 4 + static_cast<Eigen::Index>(setups.size()) : 3;
    LsqFit f;
    core::Vec3 dir = a, sens = a;
    for (int pass = 0; pass < (vector ? 2 : 1); ++pass) {  // pass 2: |â·ω| with the fitted direction
      Eigen::MatrixXd A(n, cols);
      Eigen::VectorXd b(n);
      for (std::size_t i = 0; i < n; ++i) {
        const auto r = static_cast<Eigen::Index>(i);
        const double w = dir.dot(v_in[i]);
        if (vector) {
          A.row(r).setZero();
          A.row(r).head<4>() << v_in[i].x(), v_in[i].y(), v_in[i].z(), std::abs(w);
          A(r, 4 + std::find(setups.begin(), setups.end(), used[i]->conditions.setup) - setups.begin()) = 1.0;
        } else
          A.row(r) << w, std::abs(w), 1.0;
        b(r) = w_out[i] - a.dot(v_in[i]);  // fit the deviation from the prior, not 1 + k
      }
      f = least_squares(A, b);
      if (vector) {
        sens = a + f.x.head<3>();
        dir = sens.normalized();
      }
    }
    const Eigen::VectorXd se = f.dof > 0 ? f.std_errors() : Eigen::VectorXd::Constant(cols, std::nan(""));
    double k = 0, k_se = 0, k2 = 0, k2_se = 0, bias = 0;
    if (vector) {
      k = sens.norm() - 1.0;
      const Eigen::RowVector3d J = dir.transpose();
      k_se = f.dof > 0 ? std::sqrt((J * f.cov.topLeftCorner<3, 3>() * J.transpose())(0, 0)) : std::nan("");
      k2 = f.x(3), k2_se = se(3), bias = f.x.tail(static_cast<Eigen::Index>(setups.size())).mean();
    } else {
      k = f.x(0), k_se = se(0), k2 = f.x(1), k2_se = se(1), bias = f.x(2);
    }
    double max_res = 0;
    for (Eigen::Index i = 0; i < f.residuals.size(); ++i)
      max_res = std::max(max_res, std::abs(f.residuals(i)));
    const std::string gs = "_g" + std::to_string(g);
    auto opt_se = [&](double v) { return std::isfinite(v) ? std::optional<double>(v) : std::nullopt; };
    res.parameters.push_back({"sf" + gs, "ppm", units::to_ppm(k), opt_se(units::to_ppm(k_se)), std::nullopt});
    res.parameters.push_back(
        {"sf_asym" + gs, "ppm", units::to_ppm(k2), opt_se(units::to_ppm(k2_se)), std::nullopt});
    res.parameters.push_back(
        {"sf_nonlin" + gs, "ppm", units::to_ppm(max_res / fs), std::nullopt, std::nullopt});
    nlohmann::json pts = nlohmann::json::array();
    for (std::size_t i = 0; i < n; ++i)
      pts.push_back({{"label", used[i]->label},
                     {"rate_dps", *used[i]->conditions.rate_dps},
                     {"input_dps", units::rads_to_dps(dir.dot(v_in[i]))},
                     {"output_dps", units::rads_to_dps(w_out[i])}});
    nlohmann::json gj = {
        {"points", pts},
        {"bias_dph", units::rads_to_dph(bias)},
        {"residual_rms_dps", units::rads_to_dps(f.rms)},
        {"method", vector ? "sensitivity vector (three rotation axes)" : "along the prior axis"}};
    if (vector) {
      gj["sensitivity_vector"] = {sens.x(), sens.y(), sens.z()};
      gj["axis"] = {dir.x(), dir.y(), dir.z()};
      nlohmann::json bs = nlohmann::json::object();
      for (std::size_t i = 0; i < setups.size(); ++i)
        bs[std::string(to_string(setups[i]))] = units::rads_to_dph(f.x(4 + static_cast<Eigen::Index>(i)));
      gj["bias_by_setup_dph"] = bs;
      if (g == 4) {
        // a4 = −(cos β cos α, cos β sin α, sin β), α = π/4 + δ43, β = (γ − π/2) − δ42.
        auto angles = [](const core::Vec3& s) {
          const core::Vec3 u = s.normalized();
          return Eigen::Vector2d((core::skew_gamma_rad() - units::kPi / 2.0) - std::asin(-u.z()),
                                 std::atan2(-u.y(), -u.x()) - units::kPi / 4.0);
        };
        const Eigen::Vector2d d = angles(sens);
        Eigen::Matrix<double, 2, 3> J;
        for (int c = 0; c < 3; ++c) {
          core::Vec3 h = sens;
          h(c) += 1e-7;
          J.col(c) = (angles(h) - d) / 1e-7;
        }
        const Eigen::Matrix2d cov = J * f.cov.topLeftCorner<3, 3>() * J.transpose();
        for (int c = 0; c < 2; ++c)
          res.parameters.push_back(
              {c == 0 ? "d42" : "d43", "arcsec", units::rad_to_arcsec(d(c)),
               opt_se(f.dof > 0 ? units::rad_to_arcsec(std::sqrt(cov(c, c))) : std::nan("")), std::nullopt});
      }
    }
    per["g" + std::to_string(g)] = gj;
    verdict += printf_string("gyro %d: SF error %.1f ppm, asymmetry %.1f ppm, non-linearity %.1f ppm FS; ", g,
                             units::to_ppm(k), units::to_ppm(k2), units::to_ppm(max_res / fs));
  }
  if (res.parameters.empty())
    throw std::invalid_argument("rate-ladder: no segments of kind \"rate\" with rate_dps");
  res.diagnostics = {{"gyros", per}, {"full_scale_dps", opt.full_scale_dps}};
  res.verdict = verdict;
  return res;
}

}  // namespace fogrig::pipelines
