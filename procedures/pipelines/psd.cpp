#include "procedures/pipelines/psd.hpp"

#include <fftw3.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <mutex>
#include <numbers>
#include <stdexcept>
#include <string>

namespace fogrig::pipelines {

namespace {

// One-sided Welch estimate of the series value(i), i < n (a double for each sample).
template <class Value>
Spectrum welch(std::size_t n, const Value& value, double rate_hz, const WelchOptions& options) {
  if (!(rate_hz > 0.0)) throw std::invalid_argument("psd: rate_hz must be > 0");
  if (!(options.overlap >= 0.0 && options.overlap < 1.0))
    throw std::invalid_argument("psd: overlap must be in [0, 1)");
  std::size_t len = options.segment;
  if (len == 0) {
    len = 16;
    while (len * 2 <= n / 8 && len < 65536) len *= 2;
  }
  if (len < 4 || n < len)
    throw std::invalid_argument("psd: " + std::to_string(n) + " samples are too few for segments of " +
                                std::to_string(len));
  const auto step = std::max<std::size_t>(
      1, static_cast<std::size_t>(std::lround(static_cast<double>(len) * (1.0 - options.overlap))));
  std::vector<double> w(len);
  double w2 = 0.0;
  for (std::size_t i = 0; i < len; ++i) {
    w[i] = 0.5 * (1.0 - std::cos(2.0 * std::numbers::pi * static_cast<double>(i) / static_cast<double>(len)));
    w2 += w[i] * w[i];
  }
  // FFTW's real-to-complex transform of one segment, planned once per call (FFTW_ESTIMATE: no
  // trial runs); planning is not thread-safe in FFTW, executing a plan on other arrays of the
  // same alignment (fftw_execute_dft_r2c) is, so each task transforms in buffers of its own.
  const std::size_t nbins = len / 2 + 1;
  using RealBuf = std::unique_ptr<double, decltype(&fftw_free)>;
  using ComplexBuf = std::unique_ptr<fftw_complex, decltype(&fftw_free)>;
  static std::mutex planner;
  fftw_plan plan = nullptr;
  {
    const RealBuf seg(fftw_alloc_real(len), &fftw_free);
    const ComplexBuf spec(fftw_alloc_complex(nbins), &fftw_free);
    if (!seg || !spec) throw std::bad_alloc();
    std::lock_guard lk(planner);
    plan = fftw_plan_dft_r2c_1d(static_cast<int>(len), seg.get(), spec.get(), FFTW_ESTIMATE);
  }
  if (plan == nullptr)
    throw std::runtime_error("psd: FFTW could not plan a transform of " + std::to_string(len));
  const std::unique_ptr<std::remove_pointer_t<fftw_plan>, void (*)(fftw_plan)> owned(plan, [](fftw_plan p) {
    std::lock_guard lk(planner);
    fftw_destroy_plan(p);
  });
  const std::size_t segments = (n - len) / step + 1;
  // Fixed tasks of kPerTask segments, each summing its segments' power into its own row; the
  // rows are added in task order.
  constexpr std::size_t kPerTask = 16;
  const std::size_t tasks = (segments + kPerTask - 1) / kPerTask;
  std::vector<double> rows(tasks * nbins, 0.0);
  core::for_each_task(options.executor, tasks, tasks > 1 && n >= (1u << 20), [&](std::size_t t) {
    const RealBuf seg(fftw_alloc_real(len), &fftw_free);
    const ComplexBuf spec(fftw_alloc_complex(nbins), &fftw_free);
    if (!seg || !spec) throw std::bad_alloc();
    double* const sp = seg.get();
    const fftw_complex* const cp = spec.get();
    double* const row = rows.data() + t * nbins;
    for (std::size_t s = t * kPerTask; s < std::min(segments, (t + 1) * kPerTask); ++s) {
      const std::size_t start = s * step;
      // The mean in 4 chains (a single chain is bound by the add latency).
      double acc[4] = {0, 0, 0, 0};
      std::size_t i = 0;
      for (; i + 4 <= len; i += 4)
        for (std::size_t k = 0; k < 4; ++k) acc[k] += value(start + i + k);
      for (; i < len; ++i) acc[0] += value(start + i);
      const double mean = ((acc[0] + acc[1]) + (acc[2] + acc[3])) / static_cast<double>(len);
      for (i = 0; i < len; ++i) sp[i] = (value(start + i) - mean) * w[i];
      fftw_execute_dft_r2c(plan, sp, spec.get());
      for (std::size_t k = 0; k < nbins; ++k) row[k] += cp[k][0] * cp[k][0] + cp[k][1] * cp[k][1];
    }
  });
  Spectrum out;
  out.psd.assign(rows.begin(), rows.begin() + static_cast<std::ptrdiff_t>(nbins));
  for (std::size_t t = 1; t < tasks; ++t)
    for (std::size_t k = 0; k < nbins; ++k) out.psd[k] += rows[t * nbins + k];
  out.segments = segments;
  const double scale = 1.0 / (rate_hz * w2 * static_cast<double>(out.segments));
  out.f_hz.resize(nbins);
  for (std::size_t k = 0; k < nbins; ++k) {
    const bool edge = (k == 0) || (len % 2 == 0 && k == nbins - 1);
    out.psd[k] *= scale * (edge ? 1.0 : 2.0);
    out.f_hz[k] = static_cast<double>(k) * rate_hz / static_cast<double>(len);
  }
  return out;
}

}  // namespace

Spectrum welch_psd(std::span<const double> x, double rate_hz, const WelchOptions& options) {
  return welch(
      x.size(), [x](std::size_t i) { return x[i]; }, rate_hz, options);
}

Spectrum welch_psd(std::span<const std::int32_t> counts, double scale, double rate_hz,
                   const WelchOptions& options) {
  return welch(
      counts.size(), [counts, scale](std::size_t i) { return static_cast<double>(counts[i]) * scale; },
      rate_hz, options);
}

Spectrum log_decimate(const Spectrum& s, int per_decade) {
  if (per_decade < 1) throw std::invalid_argument("psd: per_decade must be ≥ 1");
  Spectrum out;
  std::size_t k = 0;
  while (k < s.f_hz.size() && s.f_hz[k] <= 0.0) ++k;
  while (k < s.f_hz.size()) {
    const int band = static_cast<int>(std::floor(std::log10(s.f_hz[k]) * per_decade + 1e-9));
    const double f_end = std::pow(10.0, static_cast<double>(band + 1) / per_decade);
    double sf = 0.0, sp = 0.0;
    std::size_t n = 0;
    for (; k < s.f_hz.size() && s.f_hz[k] < f_end; ++k, ++n) {
      sf += s.f_hz[k];
      sp += s.psd[k];
    }
    if (n == 0) {  // guard against rounding at a band edge
      sf = s.f_hz[k];
      sp = s.psd[k];
      n = 1;
      ++k;
    }
    out.f_hz.push_back(sf / static_cast<double>(n));
    out.psd.push_back(sp / static_cast<double>(n));
  }
  return out;
}

double band_median(const Spectrum& s, double f_lo_hz, double f_hi_hz) {
  std::vector<double> v;
  for (std::size_t k = 0; k < s.f_hz.size(); ++k)
    if (s.f_hz[k] >= f_lo_hz && s.f_hz[k] <= f_hi_hz) v.push_back(s.psd[k]);
  if (v.empty())
    throw std::invalid_argument("psd: no bins between " + std::to_string(f_lo_hz) + " and " +
                                std::to_string(f_hi_hz) + " Hz");
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

double band_mean(const Spectrum& s, double f_lo_hz, double f_hi_hz) {
  double sum = 0.0;
  std::size_t n = 0;
  for (std::size_t k = 0; k < s.f_hz.size(); ++k)
    if (s.f_hz[k] >= f_lo_hz && s.f_hz[k] <= f_hi_hz) {
      sum += s.psd[k];
      ++n;
    }
  if (n == 0)
    throw std::invalid_argument("psd: no bins between " + std::to_string(f_lo_hz) + " and " +
                                std::to_string(f_hi_hz) + " Hz");
  return sum / static_cast<double>(n);
}

double noise_density_deg_rth(double white_psd_dph2_per_hz) {
  return std::sqrt(white_psd_dph2_per_hz / 2.0) / 60.0;
}

}  // namespace fogrig::pipelines
