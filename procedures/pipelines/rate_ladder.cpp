#include "procedures/pipelines/rate_ladder.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include "core/gyro_model.hpp"
#include "core/units.hpp"
#include "procedures/pipelines/axes_m1.hpp"
#include "procedures/pipelines/lsq.hpp"
#include "procedures/pipelines/text_format.hpp"

namespace fogrig::pipelines {
namespace {

enum Source { kCommanded = 0, kEncoder = 1 };
constexpr double kLadderNaN = std::numeric_limits<double>::quiet_NaN();

// What a segment gives the ladder: the samples the gyro mean is taken over and the table's mean
// rate about up over them.
struct Reference {
  const SegmentData* seg = nullptr;
  Source source = kCommanded;
  std::size_t first = 0, count = 0;
  double rate_rads = 0;  // mean table rate about up
  double T_s = 0;        // duration of the samples used
  double psi0_rad = 0;   // azimuth at the first of them
  double reading_s = 0;  // encoder: the interval between the two readings
};

Reference reference_of(const SegmentData& s, double start_s, double rate_hz, const RateLadderOptions& opt) {
  const SegmentConditions& c = s.conditions;
  Reference r;
  r.seg = &s;
  r.count = s.samples();
  r.rate_rads = units::dps_to_rads(*c.rate_dps);
  r.T_s = static_cast<double>(r.count) / rate_hz;
  r.psi0_rad = units::deg_to_rad(c.azimuth_deg.value_or(0.0));
  if (!c.table_angle_deg) return r;
  const std::string where = "rate-ladder: segment '" + s.label + "'";
  if (!c.table_angle_start_s || !c.table_angle_end_s)
    throw std::invalid_argument(where +
                                ": table_angle_deg needs table_angle_start_s and table_angle_end_s (the rig "
                                "times of the two encoder readings)");
  const double t0 = *c.table_angle_start_s, t1 = *c.table_angle_end_s, dt = t1 - t0;
  if (!(dt > 0))
    throw std::invalid_argument(where + ": table_angle_end_s must come after table_angle_start_s");
  const double expected = *c.rate_dps * dt, angle = *c.table_angle_deg;
  const double tol_deg =
      opt.encoder_tolerance_ppm * 1e-6 * std::abs(expected) + opt.encoder_tolerance_arcsec / 3600.0;
  if (!(std::abs(angle - expected) <= tol_deg))
    throw std::invalid_argument(printf_string(
        "%s: the table's encoder turned %.6f° in %.3f s where the commanded %.6g °/s gives %.6f°: %.1f″ "
        "apart, "
        "beyond the tolerance of %.1f″ (%.0f ppm + %.1f″) — the encoder reading jumped; the segment is "
        "refused and nothing is estimated (repeat the segment)",
        where.c_str(), angle, dt, *c.rate_dps, expected, 3600.0 * std::abs(angle - expected),
        3600.0 * tol_deg, opt.encoder_tolerance_ppm, opt.encoder_tolerance_arcsec));
  // Sample k spans [start + k/rate, start + (k + 1)/rate): those inside the readings' interval.
  const double k0 = std::max(0.0, std::ceil((t0 - start_s) * rate_hz - 1e-6));
  const double k1 = std::min(static_cast<double>(s.samples()), std::floor((t1 - start_s) * rate_hz + 1e-6));
  if (!(k1 - k0 >= 0.9 * dt * rate_hz))
    throw std::invalid_argument(printf_string(
        "%s: the encoder readings at %.3f s and %.3f s span %.3f s, but the segment's samples (from %.3f s, "
        "%zu samples) cover only %.3f s of it: readings and samples are not on the same clock",
        where.c_str(), t0, t1, dt, start_s, s.samples(), std::max(0.0, k1 - k0) / rate_hz));
  r.source = kEncoder;
  r.first = static_cast<std::size_t>(k0);
  r.count = static_cast<std::size_t>(k1 - k0);
  r.rate_rads = units::dps_to_rads(angle / dt);
  r.T_s = static_cast<double>(r.count) / rate_hz;
  r.psi0_rad -= units::dps_to_rads(*c.rate_dps) * k0 / rate_hz;  // ψ(t) = ψ0 − ω_t t
  r.reading_s = dt;
  return r;
}

// Variance × duration of a gyro's mean over a reference's samples, from its 2 s block means
// less the Earth rate each block sees along the prior axis a (a skew or tilted gyro's Earth-rate
// projection turns with the table: it is signal, not noise). NaN with fewer than 4 blocks.
double noise_q(const std::vector<double>& x, const Reference& ref, const core::Vec3& a,
               const core::Site& site, double rate_hz) {
  const auto L = static_cast<std::size_t>(std::max(1.0, std::round(2.0 * rate_hz)));
  const std::size_t nb = ref.count / L;
  if (nb < 4) return kLadderNaN;
  const Setup setup = ref.seg->conditions.setup;
  const double Tb = static_cast<double>(L) / rate_hz;
  std::vector<double> m(nb);
  for (std::size_t b = 0; b < nb; ++b) {
    double sum = 0;
    for (std::size_t k = 0; k < L; ++k) sum += x[ref.first + b * L + k];
    const double psi = ref.psi0_rad - ref.rate_rads * static_cast<double>(b) * Tb;
    const core::Vec3 earth = turn_reference_angles(site, setup, psi, ref.rate_rads * Tb, Tb) / Tb -
                             ref.rate_rads * up_axis_P(setup);
    m[b] = sum / static_cast<double>(L) - a.dot(earth);
  }
  double mean = 0, ss = 0;
  for (double v : m) mean += v / static_cast<double>(nb);
  for (double v : m) ss += (v - mean) * (v - mean);
  return ss / static_cast<double>(nb - 1) * Tb;
}

struct Row {
  const Reference* ref;
  core::Vec3 v_in;  // input rate vector in P (table + Earth, mean over the samples)
  double w_out;     // gyro mean
  double z;         // regressor of the reference's variance component
};

struct Gyro {
  int g = 0;
  core::Vec3 a;
  std::vector<Row> rows;
  bool vector = false;
  std::vector<Setup> setups;
  double q = kLadderNaN;  // noise variance × time of a mean
  // The fit.
  LsqFit f;
  Eigen::MatrixXd A;
  core::Vec3 dir, sens;
};

// lambda: [rate_dps source, encoder source, between-segment offset (z = 1: bias wander)].
Eigen::VectorXd variances(const Gyro& gy, const std::array<double, 3>& lambda) {
  Eigen::VectorXd v(static_cast<Eigen::Index>(gy.rows.size()));
  for (std::size_t i = 0; i < gy.rows.size(); ++i)
    v(static_cast<Eigen::Index>(i)) =
        gy.q / gy.rows[i].ref->T_s + lambda[gy.rows[i].ref->source] * gy.rows[i].z + lambda[2];
  return v;
}

// Weighted fit of one gyro with the given row variances (known weights: cov = (AᵀWA)⁻¹).
void fit(Gyro& gy, const Eigen::VectorXd& var) {
  const std::size_t n = gy.rows.size();
  const Eigen::Index cols = gy.vector ? 4 + static_cast<Eigen::Index>(gy.setups.size()) : 3;
  gy.dir = gy.sens = gy.a;
  for (int pass = 0; pass < (gy.vector ? 2 : 1); ++pass) {  // pass 2: |â·ω| with the fitted direction
    gy.A.resize(static_cast<Eigen::Index>(n), cols);
    Eigen::VectorXd b(static_cast<Eigen::Index>(n));
    for (std::size_t i = 0; i < n; ++i) {
      const auto r = static_cast<Eigen::Index>(i);
      const Row& row = gy.rows[i];
      const double w = gy.dir.dot(row.v_in);
      if (gy.vector) {
        gy.A.row(r).setZero();
        gy.A.row(r).head<4>() << row.v_in.x(), row.v_in.y(), row.v_in.z(), std::abs(w);
        const Setup su = row.ref->seg->conditions.setup;
        gy.A(r, 4 + std::find(gy.setups.begin(), gy.setups.end(), su) - gy.setups.begin()) = 1.0;
      } else {
        gy.A.row(r) << w, std::abs(w), 1.0;
      }
      b(r) = row.w_out - gy.a.dot(row.v_in);  // fit the deviation from the prior, not 1 + k
    }
    gy.f = least_squares(gy.A, b, var.cwiseInverse(), true);
    if (gy.vector) {
      gy.sens = gy.a + gy.f.x.head<3>();
      gy.dir = gy.sens.normalized();
    }
  }
}

}  // namespace

Result analyze_rate_ladder(const RunData& data, const RateLadderOptions& opt) {
  validate(data, 1);
  const int n_gyros = static_cast<int>(data.segments.empty() ? 0 : data.segments.front().rate_rads.size());
  const double fs = units::dps_to_rads(opt.full_scale_dps);
  const std::vector<double> starts = segment_start_times(data);
  std::vector<Reference> refs;
  refs.reserve(data.segments.size());
  for (std::size_t i = 0; i < data.segments.size(); ++i) {
    const auto& s = data.segments[i];
    if (s.kind != "rate" || !s.conditions.rate_dps || s.samples() == 0) continue;
    refs.push_back(reference_of(s, starts[i], data.rate_hz, opt));
  }
  std::vector<Gyro> gyros;
  for (int g = 1; g <= n_gyros; ++g) {
    Gyro gy;
    gy.g = g;
    gy.a = core::sensitive_axis(g, opt.axes);
    Eigen::MatrixXd ups(3, 0);
    std::vector<double> qs_low, qs_all, rates;
    for (const auto& ref : refs) {
      const SegmentConditions& c = ref.seg->conditions;
      const double along = gy.a.dot(up_axis_P(c.setup));
      if (std::abs(along) <= 0.5) continue;
      const double turn = ref.rate_rads * ref.T_s;
      Row row{&ref, turn_reference_angles(data.site, c.setup, ref.psi0_rad, turn, ref.T_s) / ref.T_s, 0.0,
              0.0};
      const auto& x = ref.seg->rate_rads[static_cast<std::size_t>(g - 1)];
      double sum = 0;
      for (std::size_t k = ref.first; k < ref.first + ref.count; ++k) sum += x[k];
      row.w_out = sum / static_cast<double>(ref.count);
      row.z = ref.source == kCommanded ? along * along * ref.rate_rads * ref.rate_rads
                                       : along * along / (ref.reading_s * ref.reading_s);
      gy.rows.push_back(row);
      rates.push_back(std::abs(ref.rate_rads));
      ups.conservativeResize(3, ups.cols() + 1);
      ups.col(ups.cols() - 1) = up_axis_P(c.setup);
      if (std::find(gy.setups.begin(), gy.setups.end(), c.setup) == gy.setups.end())
        gy.setups.push_back(c.setup);
    }
    if (gy.rows.empty()) continue;  // this gyro was never along the rotation axis
    int pos = 0, neg = 0;
    for (const auto& r : gy.rows) (gy.a.dot(r.v_in) > 0 ? pos : neg)++;
    if (gy.rows.size() < 4 || pos == 0 || neg == 0)
      throw std::invalid_argument("rate-ladder: gyro " + std::to_string(g) +
                                  " needs ≥ 4 rates of both signs, has " + std::to_string(pos) +
                                  " positive and " + std::to_string(neg) + " negative");
    // Along three independent rotation axes (the skew gyro in the Z, X and Y setups) the
    // sensitivity vector s = (1 + k)·a itself is fitted: no prior axis needed. One bias per
    // setup: the unshielded magnetic error differs between setups and would leak into s.
    gy.vector = matrix_rank(ups) == 3 && gy.rows.size() >= 6;
    // Gyro noise from the lower-rate half of its segments, where the table adds least.
    std::vector<double> sorted = rates;
    std::sort(sorted.begin(), sorted.end());
    const double median = sorted[(sorted.size() - 1) / 2];
    for (std::size_t i = 0; i < gy.rows.size(); ++i) {
      const Reference& ref = *gy.rows[i].ref;
      const double q =
          noise_q(ref.seg->rate_rads[static_cast<std::size_t>(g - 1)], ref, gy.a, data.site, data.rate_hz);
      if (!std::isfinite(q)) continue;
      qs_all.push_back(q);
      if (rates[i] <= median) qs_low.push_back(q);
    }
    const auto& qs = qs_low.empty() ? qs_all : qs_low;
    double qsum = 0;
    for (double q : qs) qsum += q;
    gy.q = qs.empty() ? 0.0 : qsum / static_cast<double>(qs.size());
    if (!(gy.q > 0)) gy.q = 1e-30;  // noise-free data: the χ² scaling below sets the scale
    gyros.push_back(std::move(gy));
  }
  if (gyros.empty()) throw std::invalid_argument("rate-ladder: no segments of kind \"rate\" with rate_dps");

  // The reference's variance components (pooled over every gyro: one table), by the moment
  // equations Σ u²z (r² − (1 − h) q/T − (1 − h) λ z) = 0 of the weighted residuals.
  std::array<double, 3> lambda{0.0, 0.0, 0.0};
  for (int iter = 0; iter < 8; ++iter) {
    Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
    Eigen::Vector3d rhs = Eigen::Vector3d::Zero();
    for (auto& gy : gyros) {
      const Eigen::VectorXd var = variances(gy, lambda);
      fit(gy, var);
      for (std::size_t i = 0; i < gy.rows.size(); ++i) {
        const auto r = static_cast<Eigen::Index>(i);
        const double u = 1.0 / var(r);
        const double h = u * (gy.A.row(r) * gy.f.cov * gy.A.row(r).transpose())(0, 0);
        const Row& row = gy.rows[i];
        Eigen::Vector3d z = Eigen::Vector3d::Zero();
        z(row.ref->source) = row.z;
        z(2) = 1.0;
        M += u * u * (1 - h) * z * z.transpose();
        rhs += u * u * z * (gy.f.residuals(r) * gy.f.residuals(r) - (1 - h) * gy.q / row.ref->T_s);
      }
    }
    // Non-negative solution of M λ = rhs (projected coordinate descent; a component no row
    // carries stays 0).
    for (int sweep = 0; sweep < 100; ++sweep)
      for (int j = 0; j < 3; ++j) {
        if (!(M(j, j) > 0)) continue;
        double g = rhs(j);
        for (int k = 0; k < 3; ++k)
          if (k != j) g -= M(j, k) * lambda[static_cast<std::size_t>(k)];
        lambda[static_cast<std::size_t>(j)] = std::max(0.0, g / M(j, j));
      }
  }

  Result res;
  res.pipeline = "rate-ladder";
  res.version = 3;
  res.run = data.run;
  nlohmann::json per = nlohmann::json::object();
  std::string verdict;
  std::array<int, 2> n_source{0, 0};
  for (const auto& ref : refs) n_source[ref.source]++;
  for (auto& gy : gyros) {
    fit(gy, variances(gy, lambda));
    const LsqFit& f = gy.f;
    const double chi2_dof = f.dof > 0 ? f.rss / f.dof : kLadderNaN;
    const double scale = f.dof > 0 ? std::max(1.0, chi2_dof) : kLadderNaN;
    Eigen::MatrixXd cov = f.cov * scale;
    const Eigen::VectorXd se = cov.diagonal().cwiseSqrt();
    // The rotation axis's direction in the unit's frame, per setup (the table's wobble, the
    // fixture's faces): an error δu ⊥ u of σ = ε/√2 per direction makes the fitted component of
    // s along u off by s·δu, variance ε²|s⊥|²/2 (s⊥: s less its part along u). The skew gyro
    // sees it to first order; a gyro along the axis only to second (not modelled).
    if (gy.vector && opt.rotation_axis_error_arcsec > 0) {
      const double eps = units::arcsec_to_rad(opt.rotation_axis_error_arcsec);
      for (const Setup su : gy.setups) {
        const core::Vec3 u = up_axis_P(su);
        const core::Vec3 s_perp = gy.sens - gy.sens.dot(u) * u;
        cov.topLeftCorner<3, 3>() += (0.5 * eps * eps * s_perp.squaredNorm()) * (u * u.transpose());
      }
    }
    double k = 0, k_se = 0, k2 = 0, k2_se = 0, bias = 0;
    if (gy.vector) {
      k = gy.sens.norm() - 1.0;
      const Eigen::RowVector3d J = gy.dir.transpose();
      k_se = std::sqrt((J * cov.topLeftCorner<3, 3>() * J.transpose())(0, 0));
      k2 = f.x(3), k2_se = se(3), bias = f.x.tail(static_cast<Eigen::Index>(gy.setups.size())).mean();
    } else {
      k = f.x(0), k_se = se(0), k2 = f.x(1), k2_se = se(1), bias = f.x(2);
    }
    double max_res = 0;
    for (Eigen::Index i = 0; i < f.residuals.size(); ++i)
      max_res = std::max(max_res, std::abs(f.residuals(i)));
    const std::string gs = "_g" + std::to_string(gy.g);
    auto opt_se = [](double v) { return std::isfinite(v) ? std::optional<double>(v) : std::nullopt; };
    res.parameters.push_back({"sf" + gs, "ppm", units::to_ppm(k), opt_se(units::to_ppm(k_se)), std::nullopt});
    res.parameters.push_back(
        {"sf_asym" + gs, "ppm", units::to_ppm(k2), opt_se(units::to_ppm(k2_se)), std::nullopt});
    res.parameters.push_back(
        {"sf_nonlin" + gs, "ppm", units::to_ppm(max_res / fs), std::nullopt, std::nullopt});
    nlohmann::json pts = nlohmann::json::array();
    for (const auto& row : gy.rows)
      pts.push_back({{"label", row.ref->seg->label},
                     {"rate_dps", *row.ref->seg->conditions.rate_dps},
                     {"reference", row.ref->source == kEncoder ? "encoder" : "rate_dps"},
                     {"input_dps", units::rads_to_dps(gy.dir.dot(row.v_in))},
                     {"output_dps", units::rads_to_dps(row.w_out)}});
    nlohmann::json gj = {
        {"points", pts},
        {"bias_dph", units::rads_to_dph(bias)},
        {"residual_rms_dps", units::rads_to_dps(f.rms)},
        {"noise_dph_rthz", units::rads_to_dph(std::sqrt(gy.q))},
        {"chi2_per_dof", chi2_dof},
        {"method", gy.vector ? "sensitivity vector (three rotation axes)" : "along the prior axis"}};
    if (gy.vector) {
      gj["sensitivity_vector"] = {gy.sens.x(), gy.sens.y(), gy.sens.z()};
      gj["axis"] = {gy.dir.x(), gy.dir.y(), gy.dir.z()};
      nlohmann::json bs = nlohmann::json::object();
      for (std::size_t i = 0; i < gy.setups.size(); ++i)
        bs[std::string(to_string(gy.setups[i]))] = units::rads_to_dph(f.x(4 + static_cast<Eigen::Index>(i)));
      gj["bias_by_setup_dph"] = bs;
      if (gy.g == 4) {
        // a4 = −(cos β cos α, cos β sin α, sin β), α = π/4 + δ43, β = (γ − π/2) − δ42.
        auto angles = [](const core::Vec3& s) {
          const core::Vec3 u = s.normalized();
          return Eigen::Vector2d((core::skew_gamma_rad() - units::kPi / 2.0) - std::asin(-u.z()),
                                 std::atan2(-u.y(), -u.x()) - units::kPi / 4.0);
        };
        const Eigen::Vector2d d = angles(gy.sens);
        Eigen::Matrix<double, 2, 3> J;
        for (int c = 0; c < 3; ++c) {
          core::Vec3 h = gy.sens;
          h(c) += 1e-7;
          J.col(c) = (angles(h) - d) / 1e-7;
        }
        const Eigen::Matrix2d cd = J * cov.topLeftCorner<3, 3>() * J.transpose();
        for (int c = 0; c < 2; ++c)
          res.parameters.push_back({c == 0 ? "d42" : "d43", "arcsec", units::rad_to_arcsec(d(c)),
                                    opt_se(units::rad_to_arcsec(std::sqrt(cd(c, c)))), std::nullopt});
      }
    }
    per["g" + std::to_string(gy.g)] = gj;
    verdict += printf_string("gyro %d: SF error %.1f ppm, asymmetry %.1f ppm, non-linearity %.1f ppm FS; ",
                             gy.g, units::to_ppm(k), units::to_ppm(k2), units::to_ppm(max_res / fs));
  }
  res.diagnostics = {
      {"gyros", per},
      {"full_scale_dps", opt.full_scale_dps},
      {"reference", {{"rate_dps", n_source[kCommanded]}, {"encoder", n_source[kEncoder]}}},
      {"table_rate_instability_ppm",
       n_source[kCommanded] > 0 ? nlohmann::json(1e6 * std::sqrt(lambda[kCommanded])) : nlohmann::json()},
      {"segment_offset_dph", units::rads_to_dph(std::sqrt(lambda[2]))},
      {"encoder_angle_noise_arcsec",
       n_source[kEncoder] > 0 ? nlohmann::json(units::rad_to_arcsec(std::sqrt(lambda[kEncoder] / 2.0)))
                              : nlohmann::json()}};
  res.verdict = verdict;
  return res;
}

}  // namespace fogrig::pipelines
