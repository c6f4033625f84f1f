// Scale factor from 360° manoeuvres (orbital_calibration.hpp, step 3).
#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "procedures/pipelines/orbital_internal.hpp"

namespace fogrig::pipelines::orbital::detail {

using core::Quat;
using core::Vec3;

namespace {
std::size_t index_at(const Telemetry& tm, double t) {
  return static_cast<std::size_t>(std::lower_bound(tm.t_s.begin(), tm.t_s.end(), t) - tm.t_s.begin());
}
}  // namespace

bool tracker_at_epoch(const Telemetry& tm, const std::vector<Quat>& G, std::size_t from, std::size_t to,
                      std::size_t at, Quat& mean, double& scatter, std::size_t& count) {
  std::vector<Quat> est;
  for (std::size_t j = from; j < to && j < tm.size(); ++j)
    if (tm.st_valid[j]) est.push_back((tm.st_q[j] * G[j].conjugate() * G[at]).normalized());
  count = est.size();
  if (est.size() < 3) return false;
  const Quat ref = est.front();
  Vec3 m = Vec3::Zero();
  std::vector<Vec3> d;
  for (const auto& q : est) d.push_back(core::quat_log(ref.conjugate() * q));
  for (const auto& v : d) m += v;
  m /= static_cast<double>(d.size());
  double ss = 0.0;
  for (const auto& v : d) ss += (v - m).squaredNorm();
  scatter = std::sqrt(ss / (3.0 * static_cast<double>(d.size() - 1)));
  mean = (ref * core::quat_exp(m)).normalized();
  return true;
}

void estimate_scale_factor(const Telemetry& tm, const OrbitalOptions& opt, OrbitalCalibration& cal) {
  struct Turn {
    std::size_t seg;
    std::size_t a, b, pre0, post1;
  };
  std::vector<Turn> turns;
  const auto& segs = cal.segments;
  for (std::size_t k = 0; k < segs.size(); ++k) {
    if (!segs[k].sf) continue;
    if (k == 0 || k + 1 >= segs.size()) {
      cal.notes.push_back("a 360° manoeuvre without holds on both sides was skipped");
      continue;
    }
    Turn t{k, segs[k].begin, segs[k].end - 1, 0, 0};
    t.pre0 = std::max(segs[k - 1].begin, index_at(tm, tm.t_s[t.a] - opt.sf_window_s));
    t.post1 = std::min(segs[k + 1].end, index_at(tm, tm.t_s[t.b] + opt.sf_window_s));
    turns.push_back(t);
  }
  if (turns.empty()) {
    cal.notes.push_back("scale factor not estimated: no 360° manoeuvre in the telemetry");
    return;
  }
  const double N = cal.arw_rad_rts;
  Vec3 dK = Vec3::Zero();
  cal.dK = dK;
  double scatter_ss = 0.0;
  std::size_t scatter_n = 0;
  for (int it = 0; it < std::max(1, opt.sf_iterations); ++it) {
    const std::vector<Quat> G = integrate_gyro(tm, &cal);
    std::vector<Eigen::RowVector3d> rows;
    std::vector<double> ks, sig;
    std::vector<SfManoeuvre> out;
    for (const auto& t : turns) {
      Quat qa, qb;
      double sa = 0, sb = 0;
      std::size_t na = 0, nb = 0;
      if (!tracker_at_epoch(tm, G, t.pre0, t.a, t.a, qa, sa, na) ||
          !tracker_at_epoch(tm, G, t.b + 1, t.post1, t.b, qb, sb, nb)) {
        if (it == 0)
          cal.notes.push_back("a 360° manoeuvre at t = " + std::to_string(tm.t_s[t.a]) +
                              " s was skipped: fewer than 3 tracker samples in a window beside it");
        continue;
      }
      if (it == 0) {
        scatter_ss += sa * sa * static_cast<double>(na) + sb * sb * static_cast<double>(nb);
        scatter_n += na + nb;
      }
      Vec3 integral = Vec3::Zero();
      for (std::size_t i = t.a + 1; i <= t.b; ++i)
        integral += cal.corrected(tm.omega_rads[i]) * (tm.t_s[i] - tm.t_s[i - 1]);
      const Vec3 u = integral.normalized();
      const double theta_g = integral.dot(u);
      const Quat dG = G[t.a].conjugate() * G[t.b];
      const Quat dS = qa.conjugate() * qb;
      const double r_u = core::quat_log(dG.conjugate() * dS).dot(u);
      const double k = r_u / (theta_g + r_u);
      const double T = tm.t_s[t.b] - tm.t_s[t.a];
      const double var = N * N * T + sa * sa / static_cast<double>(na) + sb * sb / static_cast<double>(nb) +
                         std::pow(cal.drift_sigma.x() * T, 2);
      SfManoeuvre m;
      m.t_start_s = tm.t_s[t.a];
      m.t_end_s = tm.t_s[t.b];
      m.axis = u;
      m.angle_rad = theta_g;
      m.k_axis = k;
      m.sigma = std::sqrt(var) / theta_g;
      if (it == 0) {
        // Running estimate through the turn (figure 8 of the paper).
        Vec3 run = Vec3::Zero();
        for (std::size_t j = t.a + 1; j <= t.b; ++j) {
          run += cal.corrected(tm.omega_rads[j]) * (tm.t_s[j] - tm.t_s[j - 1]);
          if (!tm.st_valid[j]) continue;
          const double th = run.dot(u);
          if (th < 0.5) continue;
          const Quat g = G[t.a].conjugate() * G[j];
          const double r = core::quat_log(g.conjugate() * (qa.conjugate() * tm.st_q[j])).dot(u);
          m.run_t_s.push_back(tm.t_s[j]);
          m.run_k.push_back(r / (th + r));
        }
      }
      rows.push_back(Eigen::RowVector3d(u.x() * u.x(), u.y() * u.y(), u.z() * u.z()));
      ks.push_back(k);
      sig.push_back(m.sigma);
      out.push_back(std::move(m));
    }
    const auto nr = static_cast<Eigen::Index>(rows.size());
    Eigen::MatrixXd A(nr, 3);
    Eigen::VectorXd y(nr);
    for (Eigen::Index i = 0; i < nr; ++i) {
      const double w = 1.0 / sig[static_cast<std::size_t>(i)];
      A.row(i) = rows[static_cast<std::size_t>(i)] * w;
      y(i) = ks[static_cast<std::size_t>(i)] * w;
    }
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeThinU | Eigen::ComputeThinV);
    const auto& sv = svd.singularValues();
    if (nr < 3 || sv(2) < 1e-3 * sv(0)) {
      cal.notes.push_back("scale factor not estimated: the usable 360° manoeuvres (" + std::to_string(nr) +
                          ") do not span three independent axis directions (need u_k² rows of rank 3)");
      cal.sf_done = false;
      cal.dK = Vec3::Zero();
      return;
    }
    const Vec3 res = svd.solve(y);
    const Eigen::Matrix3d cov = (A.transpose() * A).inverse();
    cal.dK = Vec3::Ones() - (Vec3::Ones() - cal.dK).cwiseProduct(Vec3::Ones() - res);
    cal.dK_sigma = cov.diagonal().cwiseSqrt();
    if (it == 0) cal.sf_manoeuvres = std::move(out);
    cal.sf_done = true;
  }
  if (scatter_n > 0) cal.st_sigma_rad = std::sqrt(scatter_ss / static_cast<double>(scatter_n));
  nlohmann::json list = nlohmann::json::array();
  for (const auto& m : cal.sf_manoeuvres) {
    std::vector<double> kppm;
    for (double v : m.run_k) kppm.push_back(v * 1e6);
    const auto idx = decimation_indices(m.run_t_s.size(), opt.series_points);
    std::vector<double> tt, kk;
    for (auto i : idx) {
      tt.push_back(m.run_t_s[i]);
      kk.push_back(kppm[i]);
    }
    list.push_back({{"t_start_s", m.t_start_s},
                    {"t_end_s", m.t_end_s},
                    {"axis", {m.axis.x(), m.axis.y(), m.axis.z()}},
                    {"angle_deg", m.angle_rad * 180.0 / 3.14159265358979323846},
                    {"k_axis_ppm", m.k_axis * 1e6},
                    {"sigma_ppm", m.sigma * 1e6},
                    {"t_s", tt},
                    {"k_ppm", kk}});
  }
  cal.series["sf"] = {{"unit", "ppm"},
                      {"manoeuvres", list},
                      {"estimate_ppm", {cal.dK.x() * 1e6, cal.dK.y() * 1e6, cal.dK.z() * 1e6}}};
}

}  // namespace fogrig::pipelines::orbital::detail
