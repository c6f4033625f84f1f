#include "procedures/pipelines/orbital_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "procedures/pipelines/orbital_internal.hpp"

namespace fogrig::pipelines::orbital {

using core::Quat;
using core::Vec3;

namespace {
constexpr double kTwoPi = 2.0 * std::numbers::pi;
}  // namespace

core::Vec3 OrbitalCalibration::corrected(const core::Vec3& omega_meas) const {
  return (omega_meas - drift_rads).cwiseQuotient(Vec3::Ones() - dK);
}

std::vector<std::size_t> decimation_indices(std::size_t n, std::size_t points) {
  std::vector<std::size_t> idx;
  if (n == 0) return idx;
  if (points < 2 || n <= points) {
    for (std::size_t i = 0; i < n; ++i) idx.push_back(i);
    return idx;
  }
  for (std::size_t k = 0; k < points; ++k) idx.push_back(k * (n - 1) / (points - 1));
  return idx;
}

std::vector<Quat> integrate_gyro(const Telemetry& tm, const OrbitalCalibration* cal) {
  std::vector<Quat> g(tm.size());
  if (tm.size() == 0) return g;
  g[0] = Quat::Identity();
  for (std::size_t i = 1; i < tm.size(); ++i) {
    const Vec3 w = cal ? cal->corrected(tm.omega_rads[i]) : tm.omega_rads[i];
    g[i] = core::integrate_body_rate(g[i - 1], w, tm.t_s[i] - tm.t_s[i - 1]);
  }
  return g;
}

std::vector<Segment> segment_telemetry(const Telemetry& tm, const OrbitalOptions& opt) {
  tm.validate();
  const std::size_t n = tm.size();
  // 1 s moving average of ω*, then its norm against the threshold.
  const double dt = (tm.t_s.back() - tm.t_s.front()) / static_cast<double>(n - 1);
  const auto half = static_cast<std::size_t>(std::max(1.0, std::round(0.5 / dt)));
  std::vector<Vec3> csum(n + 1, Vec3::Zero());
  for (std::size_t i = 0; i < n; ++i) csum[i + 1] = csum[i] + tm.omega_rads[i];
  std::vector<char> moving(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t a = i > half ? i - half : 0, b = std::min(n, i + half + 1);
    const Vec3 mean = (csum[b] - csum[a]) / static_cast<double>(b - a);
    moving[i] = mean.norm() > opt.quiet_rate_rads ? 1 : 0;
  }
  // Runs, then merge manoeuvres separated by short quiet gaps.
  std::vector<Segment> runs;
  for (std::size_t i = 0; i < n;) {
    std::size_t j = i;
    while (j < n && moving[j] == moving[i]) ++j;
    Segment r;
    r.begin = i;
    r.end = j;
    r.manoeuvre = moving[i] != 0;
    runs.push_back(r);
    i = j;
  }
  std::vector<Segment> merged;
  for (const auto& r : runs) {
    const double len = tm.t_s[r.end - 1] - tm.t_s[r.begin];
    if (!merged.empty() && !r.manoeuvre && len < opt.min_hold_s && r.end < n) {
      merged.back().end = r.end;  // short quiet gap inside a manoeuvre
      continue;
    }
    if (!merged.empty() && merged.back().manoeuvre == r.manoeuvre) {
      merged.back().end = r.end;
      continue;
    }
    merged.push_back(r);
  }
  // Pad manoeuvres by 2 s into the holds around them (the rate threshold cuts the ramps).
  const auto pad = static_cast<std::size_t>(std::round(2.0 / dt));
  for (std::size_t k = 0; k < merged.size(); ++k) {
    if (!merged[k].manoeuvre) continue;
    if (k > 0) {
      const std::size_t take = std::min(pad, (merged[k - 1].end - merged[k - 1].begin) / 2);
      merged[k - 1].end -= take;
      merged[k].begin -= take;
    }
    if (k + 1 < merged.size()) {
      const std::size_t take = std::min(pad, (merged[k + 1].end - merged[k + 1].begin) / 2);
      merged[k + 1].begin += take;
      merged[k].end += take;
    }
  }
  for (auto& s : merged) {
    s.t_begin_s = tm.t_s[s.begin];
    s.t_end_s = tm.t_s[s.end - 1];
    if (!s.manoeuvre) continue;
    Vec3 integral = Vec3::Zero();
    double path = 0.0;
    for (std::size_t i = std::max<std::size_t>(s.begin, 1); i < s.end; ++i) {
      const double h = tm.t_s[i] - tm.t_s[i - 1];
      integral += tm.omega_rads[i] * h;
      path += tm.omega_rads[i].norm() * h;
    }
    s.angle_rad = path;
    if (integral.norm() > 1e-9) s.axis = integral.normalized();
    // A turn about a fixed axis: the integral's norm is the angle turned... except for 360°,
    // where q = exp(∫ω) would be ≈ identity; the vector integral of the rate still is θ·u.
    s.sf = std::abs(integral.norm() - kTwoPi) < opt.sf_angle_tolerance_rad && integral.norm() > 0.98 * path;
    if (s.sf) s.angle_rad = integral.norm();
  }
  return merged;
}

OrbitalCalibration calibrate_orbital(const Telemetry& tm, const OrbitalOptions& opt) {
  OrbitalCalibration cal;
  cal.gains = ObserverGains::from_settling(opt.settle_s, opt.zeta);
  cal.segments = segment_telemetry(tm, opt);
  const std::size_t n = tm.size();
  cal.sample_dt_s = (tm.t_s.back() - tm.t_s.front()) / static_cast<double>(n - 1);
  cal.st_rate_hz = detail::tracker_rate_hz(tm);
  cal.arw_rad_rts = detail::white_noise_density(tm, cal.segments);

  detail::estimate_drift(tm, opt, cal);
  detail::estimate_scale_factor(tm, opt, cal);
  if (cal.sf_done) {
    detail::estimate_misalignment(tm, opt, cal);
  } else {
    cal.notes.push_back("misalignment not estimated: it needs the scale factor first");
  }
  return cal;
}

namespace detail {

double tracker_rate_hz(const Telemetry& tm) {
  std::vector<double> d;
  double last = -1.0;
  for (std::size_t i = 0; i < tm.size(); ++i) {
    if (!tm.st_valid[i]) continue;
    if (last >= 0.0) d.push_back(tm.t_s[i] - last);
    last = tm.t_s[i];
  }
  if (d.empty()) return 0.0;
  std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
  return 1.0 / d[d.size() / 2];
}

double white_noise_density(const Telemetry& tm, const std::vector<Segment>& segs) {
  double ss = 0.0;
  std::size_t cnt = 0;
  double dt_sum = 0.0;
  for (const auto& s : segs) {
    if (s.manoeuvre) continue;
    for (std::size_t i = s.begin + 2; i < s.end; ++i) {
      const Vec3 d = tm.omega_rads[i] - tm.omega_rads[i - 1];
      ss += d.squaredNorm();
      cnt += 3;
      dt_sum += tm.t_s[i] - tm.t_s[i - 1];
    }
  }
  if (cnt == 0) return 0.0;
  const double var = ss / static_cast<double>(cnt) / 2.0;
  const double dt = dt_sum / static_cast<double>(cnt / 3);
  return std::sqrt(var * dt);
}

std::vector<char> hold_mask(const Telemetry& tm, const std::vector<Segment>& segs) {
  std::vector<char> hold(tm.size(), 0);
  for (const auto& s : segs)
    if (!s.manoeuvre)
      for (std::size_t i = s.begin; i < s.end; ++i) hold[i] = 1;
  return hold;
}

void estimate_drift(const Telemetry& tm, const OrbitalOptions& opt, OrbitalCalibration& cal) {
  const std::size_t n = tm.size();
  std::size_t first = 0;
  while (first < n && !tm.st_valid[first]) ++first;
  DriftObserver obs(cal.gains, tm.st_q[first]);
  const std::vector<char> hold = hold_mask(tm, cal.segments);
  // Settled: in a hold, at least settle_s after the hold began and after the observer started.
  std::vector<char> settled(n, 0);
  for (const auto& s : cal.segments) {
    if (s.manoeuvre) continue;
    const double t0 = std::max(tm.t_s[s.begin], tm.t_s[first]) + opt.average_after_settles * opt.settle_s;
    for (std::size_t i = s.begin; i < s.end; ++i) settled[i] = tm.t_s[i] >= t0 ? 1 : 0;
  }
  const double t_nominal = cal.st_rate_hz > 0.0 ? 1.0 / cal.st_rate_hz : 0.2;
  double last_valid_t = tm.t_s[first];
  Vec3 sum = Vec3::Zero();
  double weight = 0.0;
  std::vector<double> st, sx, sy, sz;
  const auto every = std::max<std::size_t>(1, n / std::max<std::size_t>(1, opt.series_points));
  for (std::size_t i = first + 1; i < n; ++i) {
    const double h = tm.t_s[i] - tm.t_s[i - 1];
    obs.propagate(tm.omega_rads[i], h);
    if (tm.st_valid[i]) {
      const double dt_corr = std::min(tm.t_s[i] - last_valid_t, 1.5 * t_nominal);
      obs.correct(tm.st_q[i], dt_corr, hold[i] != 0);
      last_valid_t = tm.t_s[i];
    }
    if (settled[i]) {
      sum += obs.drift() * h;
      weight += h;
    }
    if (i % every == 0) {
      st.push_back(tm.t_s[i]);
      sx.push_back(obs.drift().x());
      sy.push_back(obs.drift().y());
      sz.push_back(obs.drift().z());
    }
  }
  if (weight <= 0.0)
    throw std::invalid_argument(
        "orbital: no settled hold to average the drift over (need a hold longer than " +
        std::to_string(opt.average_after_settles * opt.settle_s) + " s = average_after_settles x settle_s)");
  cal.drift_rads = sum / weight;
  cal.drift_average_s = weight;
  const double sig = cal.arw_rad_rts / std::sqrt(weight);
  cal.drift_sigma = Vec3::Constant(sig);
  cal.series["drift"] = {
      {"unit", "rad/s"}, {"t_s", st},
      {"x", sx},         {"y", sy},
      {"z", sz},         {"estimate", {cal.drift_rads.x(), cal.drift_rads.y(), cal.drift_rads.z()}}};
}

}  // namespace detail
}  // namespace fogrig::pipelines::orbital
