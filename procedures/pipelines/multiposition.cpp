#include "procedures/pipelines/multiposition.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "core/gyro_model.hpp"
#include "core/parallel.hpp"
#include "core/units.hpp"
#include "procedures/pipelines/text_format.hpp"

namespace fogrig::pipelines {

namespace {

// One gyro's static segment, Earth projection removed.
struct StaticMean {
  TimeSpan interval;
  double mean = 0;
  double white_var = 0;  // of the mean
  core::Vec3 earth_P = core::Vec3::Zero();
};

// Block means of a residual series (values − offset) starting at start_s, appended to out with
// group column `group` and, for the multi-position statics, the Earth projection.
struct BlockRow {
  TimeSpan interval;
  double mean, white_var;
  int group;
  core::Vec3 earth_P;
};

void add_blocks(std::vector<BlockRow>& out, const std::vector<double>& v, double offset, double start_s,
                double rate_hz, double block_s, int group, const core::Vec3& earth_P) {
  const auto n = v.size();
  if (n < 2) return;
  long double s = 0, q = 0;
  for (double x : v) s += x;
  const double m = static_cast<double>(s / static_cast<long double>(n));
  for (double x : v) q += (x - m) * (x - m);
  const double var = static_cast<double>(q / static_cast<long double>(n - 1));
  const double dur = static_cast<double>(n) / rate_hz;
  const auto nb = static_cast<std::size_t>(std::max(1.0, std::round(dur / block_s)));
  for (std::size_t k = 0; k < nb; ++k) {
    const std::size_t a = k * n / nb, b = (k + 1) * n / nb;
    long double sb = 0;
    for (std::size_t i = a; i < b; ++i) sb += v[i];
    const double len = static_cast<double>(b - a);
    out.push_back({{start_s + static_cast<double>(a) / rate_hz, len / rate_hz},
                   static_cast<double>(sb / static_cast<long double>(b - a)) - offset,
                   var / len,
                   group,
                   earth_P});
  }
}

// One gyro's bias, its standard error and what they rest on.
struct GyroBias {  // NOLINT(bugprone-exception-escape): tidy takes its implicit members for noexcept ones
                   // that throw
  Parameter bias;
  nlohmann::json detail;
  std::string verdict;
};

GyroBias gyro_bias(const RunData& data, const MultipositionOptions& opt, const std::vector<double>& starts,
                   int g) {
  const core::Vec3 earth_L = core::earth_rate_L(data.site);
  const core::Vec3 a = core::sensitive_axis(g, core::Misalignment{});
  std::vector<StaticMean> segs;
  std::vector<BlockRow> blocks;
  nlohmann::json pos = nlohmann::json::array();
  for (std::size_t k = 0; k < data.segments.size(); ++k) {
    const auto& s = data.segments[k];
    if (s.kind != "static") continue;
    if (!s.conditions.azimuth_deg)
      throw std::invalid_argument("multiposition: static segment '" + s.label + "' has no azimuth_deg");
    const core::Vec3 w_P =
        R_L_P_setup(s.conditions.setup, units::deg_to_rad(*s.conditions.azimuth_deg)).transpose() * earth_L;
    const auto& ch = s.rate_rads[g - 1];
    const double m = mean_of(ch, s.label);
    long double q = 0;
    for (double v : ch) q += (v - m) * (v - m);
    const double n = static_cast<double>(ch.size());
    const double var_sample = ch.size() > 1 ? static_cast<double>(q / (n - 1)) : 0.0;
    segs.push_back({{starts[k], n / data.rate_hz}, m - a.dot(w_P), var_sample / n, w_P});
    add_blocks(blocks, ch, a.dot(w_P), starts[k], data.rate_hz, opt.block_s, 0, w_P);
    pos.push_back({{"label", s.label},
                   {"setup", std::string(to_string(s.conditions.setup))},
                   {"azimuth_deg", *s.conditions.azimuth_deg},
                   {"error_dph", units::rads_to_dph(segs.back().mean)}});
  }
  if (segs.empty()) throw std::invalid_argument("multiposition: no static segments");
  double total = 0;
  for (const auto& s : segs) total += s.interval.duration_s;
  Eigen::VectorXd w(static_cast<Eigen::Index>(segs.size()));
  double b = 0, white2 = 0;
  std::vector<TimeSpan> intervals;
  for (std::size_t i = 0; i < segs.size(); ++i) {
    w(static_cast<Eigen::Index>(i)) = segs[i].interval.duration_s / total;
    b += w(static_cast<Eigen::Index>(i)) * segs[i].mean;
    white2 += w(static_cast<Eigen::Index>(i)) * w(static_cast<Eigen::Index>(i)) * segs[i].white_var;
    intervals.push_back(segs[i].interval);
  }
  const double se_white = std::sqrt(white2);
  double se_scatter = 0;
  if (segs.size() >= 2) {
    double q = 0;
    for (const auto& s : segs) q += (s.mean - b) * (s.mean - b);
    se_scatter = std::sqrt(q / static_cast<double>(segs.size() - 1) / static_cast<double>(segs.size()));
  }
  // Bias instability from the static data: the statics, then the extra segments (own means).
  double far = -1e7;  // extra segments without a start time: far from the rest
  int groups = 1;
  for (const SegmentData* s : opt.instability_segments) {
    if (!s || s->rate_rads.size() < static_cast<std::size_t>(g)) continue;
    const double dur = static_cast<double>(s->samples()) / data.rate_hz;
    const double t0 = s->start_s ? *s->start_s : (far -= dur + 1e7);
    add_blocks(blocks, s->rate_rads[g - 1], 0.0, t0, data.rate_hz, opt.block_s, groups++, core::Vec3::Zero());
  }
  BlockMeans bm;
  const auto nb = static_cast<Eigen::Index>(blocks.size());
  bm.means.resize(nb);
  bm.white_var.resize(nb);
  bm.fixed = Eigen::MatrixXd::Zero(nb, groups + 3);
  for (Eigen::Index i = 0; i < nb; ++i) {
    const BlockRow& r = blocks[static_cast<std::size_t>(i)];
    bm.intervals.push_back(r.interval);
    bm.means(i) = r.mean;
    bm.white_var(i) = r.white_var;
    bm.fixed(i, r.group) = 1.0;
    if (r.group == 0) bm.fixed.block(i, groups, 1, 3) = r.earth_P.transpose();
  }
  nlohmann::json inst = nullptr;
  double se_inst = 0;
  try {
    const InstabilityEstimate est = estimate_bias_instability(bm, opt.flicker);
    const double wCw = w.dot(flicker_mean_covariance(intervals, opt.flicker) * w);
    // B² at its estimate plus one standard error: short statics leave B poorly determined
    // (often B̂ = 0 with 120 s segments), and the plug-in B̂ then understates the offset.
    const double b_used = std::sqrt(est.bias_instability * est.bias_instability + est.variance_std_error);
    se_inst = b_used * std::sqrt(std::max(0.0, wCw));
    inst = {
        {"bias_instability_dph", units::rads_to_dph(est.bias_instability)},
        {"bias_instability_used_dph", units::rads_to_dph(b_used)},
        {"bias_instability_se_dph", units::rads_to_dph(est.std_error)},
        {"bias_instability_variance_se_dph2", units::rads_to_dph(units::rads_to_dph(est.variance_std_error))},
        {"blocks", est.blocks},
        {"dof", est.dof},
        {"offset_per_B", std::sqrt(std::max(0.0, wCw))}};
  } catch (const std::invalid_argument& e) {
    inst = {{"not_estimated", e.what()}};
  }
  const double se = std::max(std::hypot(se_white, se_inst), se_scatter);
  GyroBias out;
  out.bias = {"bias_g" + std::to_string(g), "deg/h", units::rads_to_dph(b), units::rads_to_dph(se),
              std::nullopt};
  out.detail = {{"positions", pos},
                {"std_error_white_dph", units::rads_to_dph(se_white)},
                {"std_error_instability_dph", units::rads_to_dph(se_inst)},
                {"std_error_scatter_dph", units::rads_to_dph(se_scatter)},
                {"instability", inst}};
  out.verdict = printf_string("gyro %d: bias %.4f ± %.4f °/h (white %.4f, instability %.4f); ", g,
                              units::rads_to_dph(b), units::rads_to_dph(se), units::rads_to_dph(se_white),
                              units::rads_to_dph(se_inst));
  return out;
}

}  // namespace

Result analyze_multiposition(const RunData& data, const MultipositionOptions& opt) {
  validate(data, 1);
  const int n_gyros = static_cast<int>(data.segments.empty() ? 0 : data.segments.front().rate_rads.size());
  const std::vector<double> starts = segment_start_times(data);
  // The gyros side by side on the caller's executor (each fits its own bias instability),
  // merged in their order.
  std::vector<GyroBias> gyros(static_cast<std::size_t>(n_gyros));
  core::for_each_task(opt.executor, gyros.size(), true, [&](std::size_t i) {
    gyros[i] = gyro_bias(data, opt, starts, static_cast<int>(i) + 1);
  });
  Result res;
  res.pipeline = "multiposition";
  res.version = 2;
  res.run = data.run;
  nlohmann::json per = nlohmann::json::object();
  std::string verdict;
  for (std::size_t i = 0; i < gyros.size(); ++i) {
    res.parameters.push_back(std::move(gyros[i].bias));
    per["g" + std::to_string(i + 1)] = std::move(gyros[i].detail);
    verdict += gyros[i].verdict;
  }
  res.diagnostics = {
      {"gyros", per},
      {"flicker_model", {{"tau_min_s", opt.flicker.tau_min_s}, {"tau_max_s", opt.flicker.tau_max_s}}},
      {"std_error",
       "max(sqrt(white² + instability²), scatter between positions); instability = "
       "bias_instability_used (sqrt(B̂² + SE(B̂²))) × offset_per_B of the flicker model"}};
  res.verdict = verdict;
  return res;
}

}  // namespace fogrig::pipelines
