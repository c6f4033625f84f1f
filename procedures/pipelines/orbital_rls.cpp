// IMU-to-star-tracker misalignment by recursive least squares (orbital_calibration.hpp, step 4).
//
// The paper differentiates successive tracker quaternions into rates; with a tracker of σ″
// at f Hz those rates carry √2·σ·f of noise against a signal |ω|·ψ, so one-sample rates need
// millions of samples for arcsecond accuracy. We keep the paper's relation between the two
// rate estimates but take them over a baseline Δt (pairs of tracker samples Δt apart, every
// sample starting a pair): the noise falls as 1/Δt while the gyro's own errors (ARW √Δt,
// residual drift·Δt) stay small. ψ along a pair's rotation is unobservable from that pair, so
// the manoeuvres must turn about at least two different axes.
#include <Eigen/Dense>
#include <cmath>

#include "core/units.hpp"
#include "procedures/pipelines/orbital_internal.hpp"

namespace fogrig::pipelines::orbital::detail {

using core::Mat3;
using core::Quat;
using core::Vec3;

void estimate_misalignment(const Telemetry& tm, const OrbitalOptions& opt, OrbitalCalibration& cal) {
  const std::vector<Quat> G = integrate_gyro(tm, &cal);
  const double gap = cal.st_rate_hz > 0.0 ? 2.0 / cal.st_rate_hz : 0.5;
  std::vector<std::size_t> valid;
  for (std::size_t i = 0; i < tm.size(); ++i)
    if (tm.st_valid[i]) valid.push_back(i);

  Vec3 x = Vec3::Zero();
  Mat3 P = Mat3::Identity() * 1e2;  // rad², effectively uninformative
  Mat3 info = Mat3::Zero();
  Vec3 rhs = Vec3::Zero();
  struct Obs {
    Mat3 H;
    Vec3 y;
  };
  std::vector<Obs> obs;
  std::vector<double> t_start, st, sx, sy, sz;
  std::vector<Vec3> theta_g;
  std::size_t k = 0;
  for (std::size_t p = 0; p < valid.size(); ++p) {
    const std::size_t j = valid[p];
    const double target = tm.t_s[j] + opt.rls_baseline_s;
    if (k <= p) k = p + 1;
    while (k < valid.size() && tm.t_s[valid[k]] < target - 1e-9) ++k;
    if (k >= valid.size()) break;
    const std::size_t e = valid[k];
    if (tm.t_s[e] - target > gap) continue;  // an outage at the far end
    const Vec3 th_g = core::quat_log(G[j].conjugate() * G[e]);
    const double ang = th_g.norm();
    if (ang < opt.rls_min_angle_rad || ang > 3.0) continue;
    const Vec3 th_s = core::quat_log(tm.st_q[j].conjugate() * tm.st_q[e]);
    const Vec3 y = th_s - th_g;
    const Mat3 H = core::skew(th_g);
    // RLS, unit measurement covariance (scaled a posteriori).
    const Mat3 S = H * P * H.transpose() + Mat3::Identity();
    const Eigen::Matrix3d K = P * H.transpose() * S.inverse();
    x += K * (y - H * x);
    P = (Mat3::Identity() - K * H) * P;
    P = 0.5 * (P + P.transpose());
    info += H.transpose() * H;
    rhs += H.transpose() * y;
    obs.push_back({H, y});
    t_start.push_back(tm.t_s[j]);
    theta_g.push_back(th_g);
    st.push_back(tm.t_s[e]);
    sx.push_back(units::rad_to_arcsec(x.x()));
    sy.push_back(units::rad_to_arcsec(x.y()));
    sz.push_back(units::rad_to_arcsec(x.z()));
  }
  cal.rls_pairs = obs.size();
  Eigen::SelfAdjointEigenSolver<Mat3> es(info);
  if (obs.size() < 10 || es.eigenvalues()(0) < 1e-6 * std::max(1e-30, es.eigenvalues()(2))) {
    cal.notes.push_back("misalignment not estimated: too few tracker pairs turning about different axes (" +
                        std::to_string(obs.size()) + " pairs)");
    return;
  }
  cal.psi_done = true;
  cal.psi_rad = x;
  double ss = 0.0;
  for (const auto& o : obs) ss += (o.y - o.H * x).squaredNorm();
  const double s2 = ss / static_cast<double>(3 * obs.size() - 3);
  cal.rls_residual_rad = std::sqrt(s2);
  // The covariance: Newey–West (heteroscedasticity and autocorrelation consistent). The pairs
  // overlap in time — every pair whose interval meets another shares the gyro's integration over
  // the overlap, and a tracker sample ends one pair and starts the next — so their residuals are
  // correlated over about a baseline, and the formal error (× √2 for the shared tracker samples,
  // as before) was up to 8× too small: in the coverage campaign 44 % of the errors lay beyond
  // 3 of its SEs. The scores g_j = H_jᵀ r_j are summed with their neighbours' within two
  // baselines of start time, weighted 1 − |Δt|/(2·baseline) (Bartlett), between the inverse
  // information matrices.
  std::vector<Vec3> score(obs.size());
  for (std::size_t i = 0; i < obs.size(); ++i) score[i] = obs[i].H.transpose() * (obs[i].y - obs[i].H * x);
  const double band_s = 2.0 * std::max(opt.rls_baseline_s, 1e-9);
  Mat3 meat = Mat3::Zero();
  for (std::size_t i = 0; i < obs.size(); ++i) {
    meat += score[i] * score[i].transpose();
    for (std::size_t n = i + 1; n < obs.size() && t_start[n] - t_start[i] < band_s; ++n) {
      const double w = 1.0 - (t_start[n] - t_start[i]) / band_s;
      meat += w * (score[i] * score[n].transpose() + score[n] * score[i].transpose());
    }
  }
  const Mat3 info_inv = info.inverse();
  Mat3 cov = info_inv * meat * info_inv;
  // The gyro's drift and scale-factor errors estimated before (steps 2 and 3) are the same in
  // every pair: a drift error δd adds −δd·Δt to a pair's gyro angle, a scale error −δK∘θ_g. Their
  // covariances reach ψ through x = I⁻¹ Σ H_jᵀ y_j: J_d = I⁻¹ Σ H_jᵀ Δt_j, J_K = I⁻¹ Σ H_jᵀ diag(θ_g,j).
  Mat3 a_d = Mat3::Zero(), a_k = Mat3::Zero();
  for (std::size_t i = 0; i < obs.size(); ++i) {
    a_d += obs[i].H.transpose() * (st[i] - t_start[i]);
    a_k += obs[i].H.transpose() * theta_g[i].asDiagonal();
  }
  const Mat3 j_d = info_inv * a_d, j_k = info_inv * a_k;
  cov += j_d * cal.drift_sigma.cwiseAbs2().asDiagonal() * j_d.transpose() +
         j_k * cal.dK_sigma.cwiseAbs2().asDiagonal() * j_k.transpose();
  cal.psi_sigma = cov.diagonal().cwiseMax(0.0).cwiseSqrt();
  const auto idx = decimation_indices(st.size(), opt.series_points);
  std::vector<double> t2, x2, y2, z2;
  for (auto i : idx) {
    t2.push_back(st[i]);
    x2.push_back(sx[i]);
    y2.push_back(sy[i]);
    z2.push_back(sz[i]);
  }
  cal.series["psi"] = {
      {"unit", "arcsec"},
      {"t_s", t2},
      {"x", x2},
      {"y", y2},
      {"z", z2},
      {"estimate_arcsec",
       {units::rad_to_arcsec(x.x()), units::rad_to_arcsec(x.y()), units::rad_to_arcsec(x.z())}}};
}

}  // namespace fogrig::pipelines::orbital::detail
