#include "procedures/pipelines/noise_fit.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <numbers>
#include <optional>
#include <stdexcept>

namespace fogrig::pipelines {

const char* noise_term_name(int j) {
  static constexpr const char* kNames[kNoiseTerms] = {"Q", "N", "B", "K", "R"};
  return j >= 0 && j < kNoiseTerms ? kNames[j] : "?";
}

double NoiseCoefficients::get(int j) const {
  switch (j) {
    case 0:
      return q;
    case 1:
      return n;
    case 2:
      return b;
    case 3:
      return k;
    default:
      return r;
  }
}

void NoiseCoefficients::set(int j, double v) {
  switch (j) {
    case 0:
      q = v;
      break;
    case 1:
      n = v;
      break;
    case 2:
      b = v;
      break;
    case 3:
      k = v;
      break;
    default:
      r = v;
  }
}

std::string terms_label(unsigned terms) {
  std::string s;
  for (int j = 0; j < kNoiseTerms; ++j)
    if ((terms >> j) & 1u) s += (s.empty() ? "" : "+") + std::string(noise_term_name(j));
  return s.empty() ? "none" : s;
}

// ------------------------------------------------------------------ AVAR covariance

namespace {

constexpr double kW[3] = {1.0, -2.0, 1.0};  // second difference x_{i} − 2x_{i+m} + x_{i+2m}
constexpr double kInvTwoPi = 0.5 / std::numbers::pi;

// Generalized covariances of the phase per unit coefficient², in samples (h in τ0), without
// the τ0 powers: white FM −|h|/2 (×τ0), flicker FM h²ln|h|/(2π) (×τ0²), random-walk FM
// |h|³/12 (×τ0³); white PM is δ(h) (handled on its points). Polynomials of degree ≤ 2 are
// annihilated by second differences, so these are defined up to them.
inline void kernels(double h, double& gn, double& gb, double& gk) {
  const double a = std::abs(h);
  gn = -0.5 * a;
  gb = a > 0.0 ? a * a * std::log(a) * kInvTwoPi : 0.0;
  gk = a * a * a / 12.0;
}

// Cross-covariance of the second differences d_m(i), d_p(i + k) per noise type (N, B, K).
inline void cross(double k, double m, double p, double out[3]) {
  out[0] = out[1] = out[2] = 0.0;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      double gn, gb, gk;
      kernels(k + b * p - a * m, gn, gb, gk);
      const double w = kW[a] * kW[b];
      out[0] += w * gn;
      out[1] += w * gb;
      out[2] += w * gk;
    }
}

// Number of (i, j) pairs with j − i = k, i < n_m, j < n_p (continuous in k).
inline double pair_count(double k, double nm, double np) {
  return std::max(0.0, std::min(nm, np - k) - std::max(0.0, -k));
}

constexpr int kGauss = 8;
constexpr double kGx[kGauss] = {-0.9602898564975363, -0.7966664774136267, -0.5255324099163290,
                                -0.1834346424956498, 0.1834346424956498,  0.5255324099163290,
                                0.7966664774136267,  0.9602898564975363};
constexpr double kGw[kGauss] = {0.1012285362903763, 0.2223810344533745, 0.3137066458778873,
                                0.3626837833783620, 0.3626837833783620, 0.3137066458778873,
                                0.2223810344533745, 0.1012285362903763};

// Σ_k count(k)·C_j(k)·C_l(k) for the pair (m, p): s[0..9] in the order QQ QN QB QK NN NB NK BB
// BK KK. Exact sums on small supports, Gauss–Legendre between the kernel breakpoints otherwise;
// the flicker term's tail (it decays as k⁻²) to 128 support widths.
void pair_sums(std::int64_t mi, std::int64_t pi, std::int64_t nmi, std::int64_t npi, double s[10]) {
  const double m = static_cast<double>(mi), p = static_cast<double>(pi);
  const double nm = static_cast<double>(nmi), np = static_cast<double>(npi);
  std::fill(s, s + 10, 0.0);
  auto add = [&](double cnt, const double c[3], bool support) {
    if (cnt <= 0.0) return;
    if (support) {
      s[4] += cnt * c[0] * c[0];
      s[5] += cnt * c[0] * c[1];
      s[6] += cnt * c[0] * c[2];
      s[8] += cnt * c[1] * c[2];
      s[9] += cnt * c[2] * c[2];
    }
    s[7] += cnt * c[1] * c[1];
  };
  // White PM: the points k = a·m − b·p where the arguments vanish.
  std::array<std::pair<std::int64_t, double>, 9> qpts{};
  int nq = 0;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      const std::int64_t k = a * mi - b * pi;
      int f = 0;
      while (f < nq && qpts[f].first != k) ++f;
      if (f == nq) qpts[nq++] = {k, 0.0};
      qpts[f].second += kW[a] * kW[b];
    }
  for (int f = 0; f < nq; ++f) {
    const double k = static_cast<double>(qpts[f].first), cq = qpts[f].second;
    const double cnt = pair_count(k, nm, np);
    if (cnt <= 0.0 || cq == 0.0) continue;
    double c[3];
    cross(k, m, p, c);
    s[0] += cnt * cq * cq;
    s[1] += cnt * cq * c[0];
    s[2] += cnt * cq * c[1];
    s[3] += cnt * cq * c[2];
  }
  const double lo_support = -2.0 * p, hi_support = 2.0 * m, width = m + p;
  const double k_min = -nm, k_max = np;
  const bool exact = 2 * (mi + pi) <= 512;
  std::vector<double> bps;
  double tail_lo = lo_support, tail_hi = hi_support;
  if (exact) {
    // Integer k over the support and a margin of 8, then the tail as below.
    const auto first = static_cast<std::int64_t>(std::max(k_min + 1.0, lo_support - 8.0));
    const auto last = static_cast<std::int64_t>(std::min(k_max - 1.0, hi_support + 8.0));
    for (std::int64_t k = first; k <= last; ++k) {
      const double kd = static_cast<double>(k);
      double c[3];
      cross(kd, m, p, c);
      add(pair_count(kd, nm, np), c, true);
    }
    tail_lo = static_cast<double>(first) - 0.5;
    tail_hi = static_cast<double>(last) + 0.5;
  } else {
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) bps.push_back(a * m - b * p);
    for (double v : {0.0, np - nm}) bps.push_back(v);
  }
  for (double step = 1.0; step <= 128.0; step *= 2.0) {
    bps.push_back(tail_hi + step * width);
    bps.push_back(tail_lo - step * width);
  }
  bps.push_back(tail_lo);
  bps.push_back(tail_hi);
  bps.push_back(k_min);
  bps.push_back(k_max);
  for (double& v : bps) v = std::clamp(v, k_min, k_max);
  std::sort(bps.begin(), bps.end());
  bps.erase(std::unique(bps.begin(), bps.end()), bps.end());
  for (std::size_t i = 0; i + 1 < bps.size(); ++i) {
    const double u = bps[i], v = bps[i + 1];
    if (v <= u) continue;
    if (exact && u >= tail_lo && v <= tail_hi) continue;  // summed exactly
    const bool support = !exact && u >= lo_support && v <= hi_support;
    const double half = 0.5 * (v - u), mid = 0.5 * (u + v);
    for (int g = 0; g < kGauss; ++g) {
      const double k = mid + half * kGx[g];
      double c[3];
      cross(k, m, p, c);
      add(half * kGw[g] * pair_count(k, nm, np), c, support);
    }
  }
}

// ∫∫ over blocks [a1, a1+l1) × [a2, a2+l2) of G(s − t) for G = white FM, flicker FM, RRW (per
// unit coefficient², in samples) and white PM (overlap length), via the second antiderivative
// F (F'' = G): F(b1−a2) − F(a1−a2) − F(b1−b2) + F(a1−b2).
void block_pair(double a1, double l1, double a2, double l2, double out[4]) {
  auto f = [](long double h, long double r[4]) {
    const long double a = std::fabs(h);
    r[0] = a / 2.0L;            // white PM
    r[1] = -a * a * a / 12.0L;  // white FM
    r[2] = a > 0.0L ? (a * a * a * a * std::log(a) / 12.0L - 7.0L * a * a * a * a / 144.0L) /
                          (2.0L * std::numbers::pi_v<long double>)
                    : 0.0L;             // flicker FM
    r[3] = a * a * a * a * a / 240.0L;  // RRW
  };
  const long double b1 = a1 + l1, b2 = a2 + l2;
  long double f1[4], f2[4], f3[4], f4[4];
  f(b1 - a2, f1);
  f(a1 - a2, f2);
  f(b1 - b2, f3);
  f(a1 - b2, f4);
  for (int t = 0; t < 4; ++t) out[t] = static_cast<double>(f1[t] - f2[t] - f3[t] + f4[t]);
}

struct Block {
  double start, len, value;
};

// The weights u(t) of Σ_i d_m(i) = Σ_t u(t)·x_t as blocks, split in a group at the record's start
// and one at its end (the end group empty when n < 2m: the blocks overlap).
void ramp_groups(double m, double n, std::vector<Block>& start, std::vector<Block>& end) {
  start.clear();
  end.clear();
  if (n >= 2.0 * m) {
    start = {{0.0, m, 1.0}, {m, m, -1.0}};
    end = {{n, m, -1.0}, {n + m, m, 1.0}};
    return;
  }
  // Piecewise-constant sum of 1[0,n) − 2·1[m,m+n) + 1[2m,2m+n).
  std::vector<double> cuts = {0.0, n, m, m + n, 2.0 * m, 2.0 * m + n};
  std::sort(cuts.begin(), cuts.end());
  for (std::size_t i = 0; i + 1 < cuts.size(); ++i) {
    const double a = cuts[i], b = cuts[i + 1];
    if (b <= a) continue;
    const double t = 0.5 * (a + b);
    double v = 0.0;
    if (t < n) v += 1.0;
    if (t >= m && t < m + n) v -= 2.0;
    if (t >= 2.0 * m && t < 2.0 * m + n) v += 1.0;
    if (v != 0.0) start.push_back({a, b - a, v});
  }
}

// Σ over two block groups of v·v′·∫∫G, closed form when they are near, Gauss–Legendre (G smooth
// there) when far apart, per noise type (Q N B K).
void group_pair(const std::vector<Block>& g1, const std::vector<Block>& g2, double out[4]) {
  std::fill(out, out + 4, 0.0);
  if (g1.empty() || g2.empty()) return;
  const double lo1 = g1.front().start, hi1 = g1.back().start + g1.back().len;
  const double lo2 = g2.front().start, hi2 = g2.back().start + g2.back().len;
  const double gap = std::max(lo2 - hi1, lo1 - hi2);
  const bool far = gap > 2.0 * ((hi1 - lo1) + (hi2 - lo2));
  for (const Block& x : g1)
    for (const Block& y : g2) {
      double r[4] = {0, 0, 0, 0};
      if (!far) {
        block_pair(x.start, x.len, y.start, y.len, r);
      } else {
        for (int i = 0; i < kGauss; ++i)
          for (int j = 0; j < kGauss; ++j) {
            const double s = x.start + 0.5 * x.len * (1.0 + kGx[i]);
            const double t = y.start + 0.5 * y.len * (1.0 + kGx[j]);
            double gn, gb, gk;
            kernels(s - t, gn, gb, gk);
            const double w = 0.25 * x.len * y.len * kGw[i] * kGw[j];
            r[1] += w * gn;
            r[2] += w * gb;
            r[3] += w * gk;
          }
      }
      for (int t = 0; t < 4; ++t) out[t] += x.value * y.value * r[t];
    }
}

}  // namespace

AvarCovariance::AvarCovariance(std::vector<std::int64_t> m, std::vector<std::int64_t> n, double tau0_s)
    : m_(std::move(m)), n_(std::move(n)), tau0_s_(tau0_s) {
  const auto rows = static_cast<Eigen::Index>(m_.size());
  for (auto& x : noise_) x = Eigen::MatrixXd::Zero(rows, rows);
  for (auto& x : ramp_) x = Eigen::MatrixXd::Zero(rows, rows);
  // τ0 powers of the pair sums: e_j = 0, 1, 2, 3 for Q, N, B, K.
  static constexpr int kPair[10][2] = {{0, 0}, {0, 1}, {0, 2}, {0, 3}, {1, 1},
                                       {1, 2}, {1, 3}, {2, 2}, {2, 3}, {3, 3}};
  const double t0 = tau0_s_;
  std::vector<std::vector<Block>> starts(m_.size()), ends(m_.size());
  for (std::size_t i = 0; i < m_.size(); ++i)
    ramp_groups(static_cast<double>(m_[i]), static_cast<double>(n_[i]), starts[i], ends[i]);
  for (Eigen::Index i = 0; i < rows; ++i)
    for (Eigen::Index j = i; j < rows; ++j) {
      const auto ui = static_cast<std::size_t>(i), uj = static_cast<std::size_t>(j);
      const double mi = static_cast<double>(m_[ui]), mj = static_cast<double>(m_[uj]);
      const double ni = static_cast<double>(n_[ui]), nj = static_cast<double>(n_[uj]);
      double s[10];
      pair_sums(m_[ui], m_[uj], n_[ui], n_[uj], s);
      // Cov(σ̂²_i, σ̂²_j) = Σ c_a c_b τ0^(e_a+e_b) S_ab / (2 m_i² m_j² τ0⁴ n_i n_j).
      const double norm = 1.0 / (2.0 * mi * mi * mj * mj * std::pow(t0, 4) * ni * nj);
      for (int t = 0; t < 10; ++t) {
        const double v = s[t] * std::pow(t0, kPair[t][0] + kPair[t][1]) * norm;
        noise_[t](i, j) = noise_[t](j, i) = v;
      }
      // Ramp cross term: X_i = (R/n_i) Σ_t u_i(t) x_t; Cov(X_i, X_j) = R²/(n_i n_j) Σ u_i u_j G.
      double acc[4] = {0, 0, 0, 0};
      for (const auto* gi : {&starts[ui], &ends[ui]})
        for (const auto* gj : {&starts[uj], &ends[uj]}) {
          double r[4];
          group_pair(*gi, *gj, r);
          for (int t = 0; t < 4; ++t) acc[t] += r[t];
        }
      for (int t = 0; t < 4; ++t) {
        const double v = acc[t] * std::pow(t0, t) / (ni * nj);
        ramp_[t](i, j) = ramp_[t](j, i) = v;
      }
    }
}

Eigen::MatrixXd AvarCovariance::at(const Eigen::VectorXd& c) const {
  static constexpr int kPair[10][2] = {{0, 0}, {0, 1}, {0, 2}, {0, 3}, {1, 1},
                                       {1, 2}, {1, 3}, {2, 2}, {2, 3}, {3, 3}};
  const auto rows = static_cast<Eigen::Index>(m_.size());
  Eigen::MatrixXd v = Eigen::MatrixXd::Zero(rows, rows);
  for (int t = 0; t < 10; ++t) {
    const int a = kPair[t][0], b = kPair[t][1];
    const double w = (a == b ? 1.0 : 2.0) * c(a) * c(b);
    if (w != 0.0) v += w * noise_[t];
  }
  // The ramp's cross term X_i = (R/n_i)·Σ d_i(k) (σ̂² = noise part + R²τ²/2 + X): Cov(X_i, X_j).
  for (int t = 0; t < 4; ++t)
    if (c(4) * c(t) != 0.0) v += c(4) * c(t) * ramp_[t];
  return v;
}

// ----------------------------------------------------------------------------- the fit

namespace {

constexpr double kFitNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kZ95 = 1.6448536269514722;  // one-sided 95 %
constexpr double kZ975 = 1.959963984540054;  // two-sided 95 %

double basis(int j, double tau) {
  switch (j) {
    case 0:
      return 3.0 / (tau * tau);
    case 1:
      return 1.0 / tau;
    case 2:
      return 2.0 * std::numbers::ln2 / std::numbers::pi;
    case 3:
      return tau / 3.0;
    default:
      return tau * tau / 2.0;
  }
}

double point_edf(const AllanPoint& p) {
  if (p.edf > 0.0) return p.edf;
  return std::max(1.0, static_cast<double>(p.n) / static_cast<double>(std::max<std::int64_t>(p.m, 1)));
}

// y and A whitened by V = D·C·D (C a correlation matrix, Cholesky C = L·Lᵀ): L⁻¹D⁻¹.
struct Whitened {
  Eigen::MatrixXd a;
  Eigen::VectorXd y;
  double logdet = 0.0;  // log det V
};

Whitened whiten(const Eigen::MatrixXd& v, const Eigen::MatrixXd& a, const Eigen::VectorXd& y) {
  const Eigen::VectorXd d = v.diagonal().cwiseMax(std::numeric_limits<double>::min()).cwiseSqrt();
  const Eigen::VectorXd dinv = d.cwiseInverse();
  Eigen::MatrixXd c = dinv.asDiagonal() * v * dinv.asDiagonal();
  // Correlations of neighbouring octave points reach ~0.9; a tiny ridge keeps the factor
  // defined when rounding makes C semi-definite.
  for (double ridge = 0.0; ridge < 1.0; ridge = ridge == 0.0 ? 1e-10 : ridge * 10.0) {
    Eigen::MatrixXd cr = c;
    cr.diagonal().array() += ridge;
    const Eigen::LLT<Eigen::MatrixXd> llt(cr);
    if (llt.info() != Eigen::Success) continue;
    Whitened w;
    w.a = llt.matrixL().solve(dinv.asDiagonal() * a);
    w.y = llt.matrixL().solve(dinv.asDiagonal() * y);
    w.logdet = 2.0 * (d.array().log().sum() + llt.matrixL().toDenseMatrix().diagonal().array().log().sum());
    return w;
  }
  Whitened w;  // not reached for a covariance from the model; diagonal weights then
  w.a = dinv.asDiagonal() * a;
  w.y = dinv.asDiagonal() * y;
  w.logdet = 2.0 * d.array().log().sum();
  return w;
}

struct SubsetFit {
  bool ok = false;
  Eigen::VectorXd c = Eigen::VectorXd::Zero(kNoiseTerms);
  Eigen::VectorXd var = Eigen::VectorXd::Constant(kNoiseTerms, kFitNaN);  // of c
  double chi2 = 0.0;
};

// Unconstrained GLS on the terms of `set` (whitened), columns scaled to unit norm (their
// magnitudes span ~10 decades).
SubsetFit solve_subset(const Whitened& w, unsigned set) {
  SubsetFit f;
  std::vector<int> cols;
  for (int j = 0; j < kNoiseTerms; ++j)
    if ((set >> j) & 1u) cols.push_back(j);
  const auto nc = static_cast<Eigen::Index>(cols.size());
  if (nc == 0 || nc > w.a.rows()) return f;
  Eigen::MatrixXd as(w.a.rows(), nc);
  Eigen::VectorXd scale(nc);
  for (Eigen::Index c = 0; c < nc; ++c) {
    as.col(c) = w.a.col(cols[static_cast<std::size_t>(c)]);
    scale(c) = as.col(c).norm();
    if (!(scale(c) > 0.0)) return f;
    as.col(c) /= scale(c);
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(as);
  if (qr.rank() < nc) return f;
  const Eigen::VectorXd cs = qr.solve(w.y);
  const Eigen::MatrixXd inv = (as.transpose() * as).inverse();
  if (!cs.allFinite() || !inv.allFinite()) return f;
  f.chi2 = (as * cs - w.y).squaredNorm();
  for (Eigen::Index c = 0; c < nc; ++c) {
    const int j = cols[static_cast<std::size_t>(c)];
    f.c(j) = cs(c) / scale(c);
    f.var(j) = inv(c, c) / (scale(c) * scale(c));
  }
  f.ok = true;
  return f;
}

bool admissible(const SubsetFit& f, unsigned set) {
  if (!f.ok) return false;
  for (int j = 0; j < kNoiseTerms; ++j)
    if (((set >> j) & 1u) && !(f.c(j) > 0.0)) return false;
  return true;
}

// Exact NNLS: the optimum is the unconstrained solution on one support with all its
// coefficients positive; every support is tried.
Eigen::VectorXd nnls(const Whitened& w) {
  Eigen::VectorXd best = Eigen::VectorXd::Zero(kNoiseTerms);
  double best_chi2 = std::numeric_limits<double>::infinity();
  for (unsigned set = 1; set < (1u << kNoiseTerms); ++set) {
    const SubsetFit f = solve_subset(w, set);
    if (admissible(f, set) && f.chi2 < best_chi2) {
      best_chi2 = f.chi2;
      best = f.c;
    }
  }
  return best;
}

}  // namespace

CoefficientFit fit_allan_model(const AllanCurve& curve) {
  std::vector<const AllanPoint*> pts;
  for (const AllanPoint& p : curve.points)
    if (p.adev > 0.0 && p.tau_s > 0.0) pts.push_back(&p);
  const auto rows = static_cast<Eigen::Index>(pts.size());
  if (rows < 2) throw std::invalid_argument("noise: need at least 2 ADEV points for the coefficient fit");
  Eigen::MatrixXd a(rows, kNoiseTerms);
  Eigen::VectorXd y(rows), edf(rows);
  for (Eigen::Index i = 0; i < rows; ++i) {
    const AllanPoint& p = *pts[static_cast<std::size_t>(i)];
    for (int j = 0; j < kNoiseTerms; ++j) a(i, j) = basis(j, p.tau_s);
    y(i) = p.adev * p.adev;
    edf(i) = point_edf(p);
  }
  // The full covariance needs each point's m and n on one sampling interval τ0.
  const double tau0 = curve.rate_hz > 0.0  ? 1.0 / curve.rate_hz
                      : pts.front()->m > 0 ? pts.front()->tau_s / static_cast<double>(pts.front()->m)
                                           : 0.0;
  bool full = tau0 > 0.0;
  std::vector<std::int64_t> ms, ns;
  for (const AllanPoint* p : pts) {
    if (p->m < 1 || p->n < 1 || std::abs(static_cast<double>(p->m) * tau0 - p->tau_s) > 1e-6 * p->tau_s)
      full = false;
    ms.push_back(p->m);
    ns.push_back(p->n);
  }
  CoefficientFit fit;
  fit.points = pts.size();
  fit.full_covariance = full;
  std::optional<AvarCovariance> model_cov;
  if (full) model_cov.emplace(ms, ns, tau0);
  // V on the model c; where the model falls below half the measured value (a term not yet in
  // the model), its rows are scaled up so that no point gets an unbounded weight.
  auto covariance = [&](const Eigen::VectorXd& c) {
    const Eigen::VectorXd mu = a * c;
    Eigen::VectorXd s(rows);
    for (Eigen::Index i = 0; i < rows; ++i) s(i) = mu(i) > 0.0 ? std::max(1.0, 0.5 * y(i) / mu(i)) : 1.0;
    Eigen::MatrixXd v;
    if (model_cov && (c.head(4).array() > 0.0).any()) {
      v = s.asDiagonal() * model_cov->at(c) * s.asDiagonal();
    } else {
      v = Eigen::MatrixXd::Zero(rows, rows);
      for (Eigen::Index i = 0; i < rows; ++i) {
        const double level = std::max(mu(i), 0.5 * y(i));
        v(i, i) = 2.0 * level * level / edf(i);
      }
    }
    return v;
  };
  // Start: EDF weights on the measured values; then V on the model, iterated.
  Eigen::MatrixXd v = Eigen::MatrixXd::Zero(rows, rows);
  for (Eigen::Index i = 0; i < rows; ++i) v(i, i) = 2.0 * y(i) * y(i) / edf(i);
  Eigen::VectorXd c = nnls(whiten(v, a, y));
  for (int iteration = 0; iteration < 8; ++iteration) {
    v = covariance(c);
    const Eigen::VectorXd next = nnls(whiten(v, a, y));
    const double change = (next - c).cwiseAbs().cwiseQuotient(next.cwiseAbs().cwiseMax(1e-300)).maxCoeff();
    c = next;
    if (change < 1e-4) break;
  }
  if (!(c.array() > 0.0).any()) {
    fit.value = {kFitNaN, kFitNaN, kFitNaN, kFitNaN, kFitNaN};
    fit.std_error = fit.upper_95 = fit.value;
    return fit;
  }
  v = covariance(c);
  const Whitened w = whiten(v, a, y);
  // Model choice. Every term subset with an all-positive GLS solution is a candidate, fitted
  // with V on its own model (iterated): a model without a term's variance must not judge the
  // others by it. Scored by the Gaussian quasi-likelihood −2 log L = χ² + log det V; least
  // AIC = −2 log L + 2·terms is kept; every candidate weighted by exp(−ΔAIC/2) (Akaike weights)
  // for the errors below.
  struct Candidate {
    unsigned set;
    double weight;
    Whitened w;
    Eigen::VectorXd c;
  };
  std::vector<Candidate> cands;
  for (unsigned set = 1; set < (1u << kNoiseTerms); ++set) {
    // A ramp only on top of a rate random walk: over a finite record a random walk's
    // realisation looks like a ramp, and the deterministic ramp, having no variance of its own,
    // would otherwise win by its sharp likelihood.
    if (((set >> 4) & 1u) && !((set >> 3) & 1u)) continue;
    SubsetFit f = solve_subset(w, set);
    if (!admissible(f, set)) continue;
    Whitened own = w;
    bool ok = true;
    for (int it = 0; it < 3 && ok; ++it) {
      own = whiten(covariance(f.c), a, y);
      f = solve_subset(own, set);
      ok = admissible(f, set);
    }
    if (!ok) continue;
    const double m2ll = f.chi2 + own.logdet;
    fit.models.push_back({set, f.chi2, m2ll + 2.0 * static_cast<double>(std::popcount(set))});
    cands.push_back({set, 0.0, std::move(own), f.c});
  }
  if (cands.empty()) {
    fit.value = {kFitNaN, kFitNaN, kFitNaN, kFitNaN, kFitNaN};
    fit.std_error = fit.upper_95 = fit.value;
    return fit;
  }
  std::sort(fit.models.begin(), fit.models.end(),
            [](const ModelScore& x, const ModelScore& z) { return x.aic < z.aic; });
  fit.kept = fit.models.front().terms;
  fit.aic = fit.models.front().aic;
  fit.chi2 = fit.models.front().chi2;
  double weight_sum = 0.0;
  for (Candidate& cd : cands) {
    for (const ModelScore& m : fit.models)
      if (m.terms == cd.set) cd.weight = std::exp(-0.5 * (m.aic - fit.aic));
    if (cd.weight < 1e-4) cd.weight = 0.0;
    weight_sum += cd.weight;
  }
  for (Candidate& cd : cands) cd.weight /= weight_sum;
  const Candidate* kept = nullptr;
  for (const Candidate& cd : cands)
    if (cd.set == fit.kept) kept = &cd;
  const SubsetFit best = solve_subset(kept->w, fit.kept);
  const double dof = static_cast<double>(rows - std::popcount(fit.kept));
  fit.chi2_per_dof = dof > 0.0 ? fit.chi2 / dof : 0.0;
  // χ² above its expectation (a model the data reject in part) widens every error.
  const double inflate = std::max(1.0, fit.chi2_per_dof);
  // se(c_j) around the kept model's ĉ_j over the weighted candidates (Burnham & Anderson's
  // unconditional error): Σ w_i √(s_ij² + (c_ij − ĉ_j)²), c_ij = 0 and s_ij from the model
  // plus term j where candidate i lacks it — a term traded for another (B for K, K for R)
  // shows in both errors.
  // se_override: candidate whitenings replaced by one (the upper-side re-evaluation).
  auto unconditional_se = [&](const Whitened* override_w, int j, double centre) {
    double se = 0.0;
    for (const Candidate& cd : cands) {
      if (cd.weight == 0.0) continue;
      const bool has = (cd.set >> j) & 1u;
      const SubsetFit f = solve_subset(override_w ? *override_w : cd.w, has ? cd.set : cd.set | (1u << j));
      if (!f.ok) return kFitNaN;
      const double cij = has ? f.c(j) : 0.0;
      se += cd.weight * std::sqrt(f.var(j) * inflate + (cij - centre) * (cij - centre));
    }
    return se;
  };
  for (int j = 0; j < kNoiseTerms; ++j) {
    const double cj = fit.is_kept(j) ? best.c(j) : 0.0;
    const double se0 = unconditional_se(nullptr, j, cj);
    // The upper side with V evaluated where term j sits at its upper bound (V grows with c_j:
    // a realisation that came out low must not make the bound tight), to a fixed point.
    double se_up = se0;
    for (int it = 0; it < 1 && std::isfinite(se_up); ++it) {
      Eigen::VectorXd cu = kept->c;
      cu(j) = std::max(cj, 0.0) + kZ95 * se_up;
      const Whitened wu = whiten(covariance(cu), a, y);
      const double next = unconditional_se(&wu, j, cj);
      if (!std::isfinite(next)) break;
      se_up = std::max(se0, next);
    }
    const double root = std::sqrt(std::max(cj, 0.0));
    const double up = std::sqrt(root * root + kZ975 * se_up) - root;
    const double down = root - std::sqrt(std::max(root * root - kZ975 * se0, 0.0));
    fit.value.set(j, root);
    fit.std_error.set(j, std::isfinite(se0) ? std::max(up, down) / kZ975 : kFitNaN);
    fit.upper_95.set(j, std::sqrt(root * root + kZ95 * se_up));
    if (fit.is_kept(j) && cj > kZ95 * se0) fit.resolved |= 1u << j;
  }
  return fit;
}

// ------------------------------------------------------------- K by REML on block means

namespace {

// The restricted log-likelihood of d (n) under Σ = Σ_t θ_t G_t, its score and expected
// information in θ (REML: the mean of d projected out).
struct RemlPoint {
  bool ok = false;
  double loglik = -std::numeric_limits<double>::infinity();
  Eigen::Vector3d score = Eigen::Vector3d::Zero();
  Eigen::Matrix3d info = Eigen::Matrix3d::Zero();
};

RemlPoint reml_at(const std::array<Eigen::MatrixXd, 3>& g, const Eigen::VectorXd& d,
                  const Eigen::Vector3d& theta, unsigned derivatives) {
  RemlPoint r;
  const Eigen::Index n = d.size();
  Eigen::MatrixXd s = theta(0) * g[0] + theta(1) * g[1] + theta(2) * g[2];
  const Eigen::LLT<Eigen::MatrixXd> llt(s);
  if (llt.info() != Eigen::Success) return r;
  const Eigen::MatrixXd si = llt.solve(Eigen::MatrixXd::Identity(n, n));
  const Eigen::VectorXd u = si.rowwise().sum();  // Σ⁻¹·1
  const double q = u.sum();
  if (!(q > 0.0)) return r;
  const Eigen::MatrixXd p = si - u * u.transpose() / q;
  const Eigen::VectorXd pd = p * d;
  const double logdet = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
  r.loglik = -0.5 * (logdet + std::log(q) + d.dot(pd));
  if (!std::isfinite(r.loglik)) return r;
  r.ok = true;
  if (derivatives == 0u) return r;
  // Score and information only for the terms in `derivatives` (bit t): the n³ products P·G_t
  // are the cost.
  std::array<Eigen::MatrixXd, 3> a;
  for (int t = 0; t < 3; ++t) {
    if (((derivatives >> t) & 1u) == 0u) continue;
    a[static_cast<std::size_t>(t)].noalias() = p * g[static_cast<std::size_t>(t)];
    r.score(t) = 0.5 * (pd.dot(g[static_cast<std::size_t>(t)] * pd) - a[static_cast<std::size_t>(t)].trace());
  }
  for (int t = 0; t < 3; ++t)
    for (int v = t; v < 3; ++v)
      if ((((derivatives >> t) & (derivatives >> v)) & 1u) != 0u)
        r.info(t, v) = r.info(v, t) =
            0.5 *
            a[static_cast<std::size_t>(t)].cwiseProduct(a[static_cast<std::size_t>(v)].transpose()).sum();
  return r;
}

// The diagonal of the inverse information over the terms of `set` (NaN elsewhere; a ridge
// where a term is not identified).
Eigen::Vector3d inverse_diagonal(const Eigen::Matrix3d& info, unsigned set) {
  std::vector<int> idx;
  for (int t = 0; t < 3; ++t)
    if ((set >> t) & 1u) idx.push_back(t);
  const auto k = static_cast<Eigen::Index>(idx.size());
  Eigen::MatrixXd f(k, k);
  for (Eigen::Index i = 0; i < k; ++i)
    for (Eigen::Index j = 0; j < k; ++j)
      f(i, j) = info(idx[static_cast<std::size_t>(i)], idx[static_cast<std::size_t>(j)]);
  Eigen::Vector3d out = Eigen::Vector3d::Constant(kFitNaN);
  for (double ridge = 0.0; ridge < 1.0; ridge = ridge == 0.0 ? 1e-12 : ridge * 100.0) {
    Eigen::MatrixXd fr = f;
    fr.diagonal().array() += ridge * std::max(f.trace(), 1e-300);
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(fr);
    if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) continue;
    const Eigen::MatrixXd inv = ldlt.solve(Eigen::MatrixXd::Identity(k, k));
    if (!inv.allFinite() || !(inv.diagonal().array() > 0.0).all()) continue;
    for (Eigen::Index i = 0; i < k; ++i) out(idx[static_cast<std::size_t>(i)]) = inv(i, i);
    return out;
  }
  return out;
}

}  // namespace

namespace {

// The means of `blocks` consecutive blocks of m samples, each sample times `each`, the mean times
// `scale` (counts: each = the LSB, so the sums are those of the SI series, bit for bit).
template <class T>
std::vector<double> block_means(std::span<const T> rate, double each, double scale, std::size_t blocks,
                                std::size_t m) {
  std::vector<double> mean(blocks);
  for (std::size_t b = 0; b < blocks; ++b) {
    double sum = 0.0;
    for (std::size_t i = b * m; i < (b + 1) * m; ++i) sum += static_cast<double>(rate[i]) * each;
    mean[b] = scale * sum / static_cast<double>(m);
  }
  return mean;
}

BlockRemlFit block_reml_of_means(const std::vector<double>& mean, std::size_t m, double rate_hz,
                                 const NoiseCoefficients& start, std::size_t blocks);

}  // namespace

BlockRemlFit fit_block_reml(std::span<const double> rate, double rate_hz, double scale,
                            const NoiseCoefficients& start, std::size_t blocks) {
  if (!(rate_hz > 0.0) || blocks < 16 || rate.size() < 8 * blocks) return {};
  const std::size_t m = rate.size() / blocks;
  return block_reml_of_means(block_means(rate, 1.0, scale, blocks, m), m, rate_hz, start, blocks);
}

BlockRemlFit fit_block_reml(std::span<const std::int32_t> counts, double lsb, double rate_hz, double scale,
                            const NoiseCoefficients& start, std::size_t blocks) {
  if (!(rate_hz > 0.0) || blocks < 16 || counts.size() < 8 * blocks) return {};
  const std::size_t m = counts.size() / blocks;
  return block_reml_of_means(block_means(counts, lsb, scale, blocks, m), m, rate_hz, start, blocks);
}

namespace {

BlockRemlFit block_reml_of_means(const std::vector<double>& mean, std::size_t m, double rate_hz,
                                 const NoiseCoefficients& start, std::size_t blocks) {
  BlockRemlFit out;
  const double tau0 = 1.0 / rate_hz, tb = static_cast<double>(m) * tau0;
  const auto n = static_cast<Eigen::Index>(blocks - 1);
  Eigen::VectorXd d(n);
  for (Eigen::Index i = 0; i < n; ++i)
    d(i) = mean[static_cast<std::size_t>(i) + 1] - mean[static_cast<std::size_t>(i)];
  // Cov(d_i, d_{i+l}) per unit N², B², K²: the second differences of the phase at lag m, l·m
  // apart, over the block length squared.
  const double md = static_cast<double>(m);
  Eigen::MatrixXd lag(n, 3);
  for (Eigen::Index l = 0; l < n; ++l) {
    double c3[3];
    cross(static_cast<double>(l) * md, md, md, c3);
    for (int t = 0; t < 3; ++t) lag(l, t) = c3[t] * std::pow(tau0, t + 1) / (tb * tb);
  }
  // Normalised: each term's G with unit diagonal, d with unit variance.
  const double dm = d.mean();
  const double var = (d.array() - dm).square().sum() / static_cast<double>(n - 1);
  if (!(var > 0.0) || !(lag.row(0).array() > 0.0).all()) return out;
  const Eigen::VectorXd dn = d / std::sqrt(var);
  std::array<Eigen::MatrixXd, 3> g;
  for (int t = 0; t < 3; ++t) {
    Eigen::MatrixXd& x = g[static_cast<std::size_t>(t)];
    x.resize(n, n);
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = 0; j < n; ++j) x(i, j) = lag(std::abs(i - j), t) / lag(0, t);
  }
  const Eigen::Vector3d to_theta(lag(0, 0) / var, lag(0, 1) / var, lag(0, 2) / var);
  Eigen::Vector3d seed;
  const double s0[3] = {start.n, start.b, start.k};
  for (int t = 0; t < 3; ++t)
    seed(t) = std::max(std::isfinite(s0[t]) ? s0[t] * s0[t] * to_theta(t) : 0.0, 0.01);
  // N from the start (the ADEV fit, which has it to ~0.1 %: every short τ) is held fixed; the
  // block means alone would know it to ~10 %, and its error would spill into B and K.
  const bool fixed_n = std::isfinite(start.n) && start.n > 0.0;
  if (fixed_n) seed(0) = start.n * start.n * to_theta(0);
  const unsigned fitted = fixed_n ? 6u : 7u;  // the terms estimated here
  // One candidate: the terms of `set` (bit 0 N, 1 B, 2 K) ≥ 0, the others 0. Fisher scoring on
  // the terms that are positive or would grow; halved steps, clamped at 0.
  struct Candidate {
    unsigned set = 0;
    bool ok = false;
    Eigen::Vector3d theta = Eigen::Vector3d::Zero();
    Eigen::Vector3d var = Eigen::Vector3d::Constant(kFitNaN);  // of θ (inverse information)
    RemlPoint at;
    double aic = 0.0, weight = 0.0;
    int iterations = 0;
  };
  auto fit_set = [&](unsigned set) {
    Candidate cd;
    cd.set = set;
    Eigen::Vector3d theta;
    for (int t = 0; t < 3; ++t) theta(t) = ((set >> t) & 1u) ? seed(t) : 0.0;
    RemlPoint at = reml_at(g, dn, theta, fitted);
    for (int t = 0; t < 3 && !at.ok; ++t)
      if ((set >> t) & 1u) {
        theta(t) += 1.0;
        at = reml_at(g, dn, theta, fitted);
      }
    if (!at.ok) return cd;
    int it = 0;
    for (; it < 100; ++it) {
      std::vector<int> free;
      for (int t = 0; t < 3; ++t)
        if ((((set & fitted) >> t) & 1u) != 0u && (theta(t) > 0.0 || at.score(t) > 0.0)) free.push_back(t);
      if (free.empty()) break;
      const auto nf = static_cast<Eigen::Index>(free.size());
      Eigen::MatrixXd f(nf, nf);
      Eigen::VectorXd sc(nf);
      for (Eigen::Index i = 0; i < nf; ++i) {
        sc(i) = at.score(free[static_cast<std::size_t>(i)]);
        for (Eigen::Index j = 0; j < nf; ++j)
          f(i, j) = at.info(free[static_cast<std::size_t>(i)], free[static_cast<std::size_t>(j)]);
      }
      const Eigen::VectorXd step = f.ldlt().solve(sc);
      if (!step.allFinite()) break;
      bool moved = false;
      for (double alpha = 1.0; alpha > 1e-6; alpha *= 0.5) {
        Eigen::Vector3d next = theta;
        for (Eigen::Index i = 0; i < nf; ++i) {
          const int t = free[static_cast<std::size_t>(i)];
          next(t) = std::max(theta(t) + alpha * step(i), 0.0);
        }
        const RemlPoint trial = reml_at(g, dn, next, fitted);
        if (trial.ok && trial.loglik >= at.loglik - 1e-12) {
          const double gain = trial.loglik - at.loglik;
          const double change = (next - theta).cwiseAbs().maxCoeff() / std::max(next.maxCoeff(), 1e-300);
          theta = next;
          at = trial;
          moved = gain > 1e-9 || change > 1e-7;
          break;
        }
      }
      if (!moved) break;
    }
    cd.var = inverse_diagonal(at.info, set & fitted);
    cd.ok = true;
    for (int t = 0; t < 3; ++t)
      if ((((set & fitted) >> t) & 1u) && !std::isfinite(cd.var(t))) cd.ok = false;
    cd.theta = theta;
    cd.at = at;
    cd.iterations = it;
    cd.aic = -2.0 * at.loglik + 2.0 * static_cast<double>(std::popcount(set));
    return cd;
  };
  // The candidates (N always), the least AIC kept, Akaike weights.
  std::vector<Candidate> cands;
  for (unsigned set : {1u, 3u, 5u, 7u}) {
    Candidate cd = fit_set(set);
    if (cd.ok) cands.push_back(std::move(cd));
  }
  if (cands.empty()) return out;
  const Candidate* kept = &cands.front();
  for (const Candidate& cd : cands)
    if (cd.aic < kept->aic) kept = &cd;
  double wsum = 0.0;
  for (Candidate& cd : cands) {
    cd.weight = std::exp(-0.5 * (cd.aic - kept->aic));
    wsum += cd.weight;
  }
  for (Candidate& cd : cands) cd.weight /= wsum;
  auto find = [&](unsigned set) -> const Candidate* {
    for (const Candidate& cd : cands)
      if (cd.set == set) return &cd;
    return nullptr;
  };
  // K²'s error, unconditional over the candidates (as the ADEV fit's): Σ w_i √(s_i² + (c_i − ĉ)²),
  // a candidate without K by its counterpart with K (s_i) and c_i = 0.
  const double ck = kept->theta(2);
  double se_k = 0.0;
  for (const Candidate& cd : cands) {
    const Candidate* with = (cd.set & 4u) ? &cd : find(cd.set | 4u);
    if (with == nullptr) return out;
    const double ci = (cd.set & 4u) ? cd.theta(2) : 0.0;
    se_k += cd.weight * std::sqrt(with->var(2) + (ci - ck) * (ci - ck));
  }
  // The upper side: the information of the kept model (with K) at K² + 1.645·se.
  const Candidate* base = (kept->set & 4u) ? kept : find(kept->set | 4u);
  Eigen::Vector3d up = base->theta;
  up(2) = ck + kZ95 * se_k;
  const RemlPoint at_up = reml_at(g, dn, up, fitted);
  const Eigen::Vector3d var_up = at_up.ok ? inverse_diagonal(at_up.info, base->set & fitted) : base->var;
  const double ratio = std::isfinite(var_up(2)) ? std::sqrt(var_up(2) / base->var(2)) : 1.0;
  out.ok = true;
  out.blocks = blocks;
  out.block_s = tb;
  out.iterations = kept->iterations;
  out.kept = kept->set;
  for (int t = 0; t < 3; ++t) {
    out.c[t] = kept->theta(t) / to_theta(t);
    const Candidate* own = ((kept->set >> t) & 1u) ? kept : find(kept->set | (1u << t));
    out.se[t] = (own ? std::sqrt(own->var(t)) : kFitNaN) / to_theta(t);
    if (t == 0 && fixed_n) out.se[t] = 0.0;
  }
  out.se[2] = se_k / to_theta(2);
  out.se_k_up = out.se[2] * std::max(1.0, ratio);
  return out;
}

}  // namespace

namespace {
CoefficientFit with_block_k(CoefficientFit fit, const BlockRemlFit& ml);
}

CoefficientFit fit_noise_model(const AllanCurve& curve, std::span<const double> rate, double rate_hz,
                               double scale) {
  CoefficientFit fit = fit_allan_model(curve);
  const BlockRemlFit ml = fit_block_reml(rate, rate_hz, scale, fit.value);
  return with_block_k(std::move(fit), ml);
}

CoefficientFit fit_noise_model(const AllanCurve& curve, std::span<const std::int32_t> counts, double lsb,
                               double rate_hz, double scale) {
  CoefficientFit fit = fit_allan_model(curve);
  const BlockRemlFit ml = fit_block_reml(counts, lsb, rate_hz, scale, fit.value);
  return with_block_k(std::move(fit), ml);
}

namespace {
CoefficientFit with_block_k(CoefficientFit fit, const BlockRemlFit& ml) {
  if (!ml.ok) return fit;
  constexpr int kK = 3;
  const double ck = ml.c[2], se0 = ml.se[2], se_up = ml.se_k_up;
  const double root = std::sqrt(std::max(ck, 0.0));
  const double up = std::sqrt(root * root + kZ975 * se_up) - root;
  const double down = root - std::sqrt(std::max(root * root - kZ975 * se0, 0.0));
  const double se_k = std::max(up, down) / kZ975;
  // Where the ADEV fit resolved K with the smaller error (K dominating many octaves: the τ
  // below the block length carry it too), its K stays.
  if (fit.is_resolved(kK) && fit.std_error.k <= se_k) return fit;
  fit.value.k = root;
  fit.std_error.k = se_k;
  fit.upper_95.k = std::sqrt(root * root + kZ95 * se_up);
  fit.kept = (ml.kept & 4u) != 0u ? fit.kept | (1u << kK) : fit.kept & ~(1u << kK);
  fit.resolved =
      (ml.kept & 4u) != 0u && ck > kZ95 * se0 ? fit.resolved | (1u << kK) : fit.resolved & ~(1u << kK);
  fit.k_method = "block_reml";
  fit.k_blocks = ml.blocks;
  fit.k_block_s = ml.block_s;
  return fit;
}
}  // namespace

}  // namespace fogrig::pipelines
