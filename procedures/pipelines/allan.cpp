#include "procedures/pipelines/allan.hpp"

#include <algorithm>
#include <boost/math/distributions/chi_squared.hpp>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "core/huge_buffer.hpp"

namespace fogrig::pipelines {

// ---------------------------------------------------------------------------------- τ sets

TauSpec TauSpec::parse(std::string_view text) {
  TauSpec s;
  if (text == "octave") return s;
  if (text == "decade") {
    s.kind = Kind::decade;
    return s;
  }
  if (text == "all") {
    s.kind = Kind::all;
    return s;
  }
  s.kind = Kind::list;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t comma = text.find(',', start);
    if (comma == std::string_view::npos) comma = text.size();
    std::string_view item = text.substr(start, comma - start);
    while (!item.empty() && item.front() == ' ') item.remove_prefix(1);
    while (!item.empty() && item.back() == ' ') item.remove_suffix(1);
    double v = 0.0;
    auto [ptr, ec] = std::from_chars(item.data(), item.data() + item.size(), v);
    if (item.empty() || ec != std::errc{} || ptr != item.data() + item.size() || !(v > 0.0) ||
        !std::isfinite(v))
      throw std::invalid_argument(
          "taus: '" + std::string(item) +
          "' is not a positive number of seconds (use octave, decade, all or a list like 1,10,100)");
    s.taus_s.push_back(v);
    start = comma + 1;
  }
  return s;
}

std::vector<std::int64_t> averaging_factors(const TauSpec& spec, std::size_t n_rate, double rate_hz) {
  if (!(rate_hz > 0.0)) throw std::invalid_argument("allan: rate_hz must be > 0");
  const auto n_phase = static_cast<std::int64_t>(n_rate) + 1;
  const std::int64_t m_max = (n_phase - 2) / 2;  // n = N_x − 2m ≥ 2
  std::vector<std::int64_t> ms;
  switch (spec.kind) {
    case TauSpec::Kind::octave:
      for (std::int64_t m = 1; m <= m_max; m *= 2) ms.push_back(m);
      break;
    case TauSpec::Kind::decade:
      for (std::int64_t p = 1; p <= m_max; p *= 10)
        for (std::int64_t k : {1, 2, 4})
          if (k * p <= m_max) ms.push_back(k * p);
      break;
    case TauSpec::Kind::all:
      for (std::int64_t m = 1; m <= m_max; ++m) ms.push_back(m);
      break;
    case TauSpec::Kind::list:
      for (double tau : spec.taus_s) {
        const auto m = static_cast<std::int64_t>(std::llround(tau * rate_hz));
        if (m >= 1 && m <= m_max) ms.push_back(m);
      }
      break;
  }
  std::sort(ms.begin(), ms.end());
  ms.erase(std::unique(ms.begin(), ms.end()), ms.end());
  return ms;
}

// ----------------------------------------------------------------------- phase and kernel

namespace {

// Threads pay off only on long series (a thread start costs ~20 µs): shorter work runs on the
// calling thread whatever executor was given.
bool worth_splitting(std::size_t work) { return work >= (1u << 20); }

// Writes the n + 1 phase points into out (no zero-fill pass: the caller's buffer may be raw).
// Blocked sums: a short double chain inside each block of 1024, everything across blocks in
// long double — ~1e-16 relative over 7 M samples at a fraction of the cost of a long double loop.
// Both passes run over fixed blocks, as tasks on the executor: the result does not depend on it.
// `rate(i)` is sample i (a double), i < n.
template <class Rate>
void build_phase(std::size_t n, const Rate& rate, double rate_hz, double* out, core::Executor* executor) {
  if (!(rate_hz > 0.0)) throw std::invalid_argument("allan: rate_hz must be > 0");
  constexpr std::size_t kBlock = 1024;
  constexpr std::size_t kBlocksPerTask = 128;
  const std::size_t blocks = (n + kBlock - 1) / kBlock;
  const std::size_t tasks = (blocks + kBlocksPerTask - 1) / kBlocksPerTask;
  const bool split = worth_splitting(n);
  // Pass 1: the raw sum of every block (4 chains of doubles).
  std::vector<double> block_sum(blocks);
  core::for_each_task(executor, tasks, split, [&](std::size_t t) {
    for (std::size_t blk = t * kBlocksPerTask; blk < std::min(blocks, (t + 1) * kBlocksPerTask); ++blk) {
      const std::size_t b = blk * kBlock, e = std::min(n, b + kBlock);
      double acc[4] = {0, 0, 0, 0};
      std::size_t i = b;
      for (; i + 4 <= e; i += 4)
        for (std::size_t k = 0; k < 4; ++k) acc[k] += rate(i + k);
      for (; i < e; ++i) acc[0] += rate(i);
      block_sum[blk] = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    }
  });
  long double sum = 0.0L;
  for (double s : block_sum) sum += static_cast<long double>(s);
  const double mean = n == 0 ? 0.0 : static_cast<double>(sum / static_cast<long double>(n));
  const double tau0 = 1.0 / rate_hz;
  // Phase at the start of every block: τ0·(Σ earlier raw sums − (samples before)·mean), in long
  // double (the two terms are ~N·mean each; 64 bits keep their difference to ~1e-19·N·mean).
  std::vector<double> base(blocks);
  long double raw = 0.0L;
  for (std::size_t blk = 0; blk < blocks; ++blk) {
    base[blk] =
        static_cast<double>(static_cast<long double>(tau0) *
                            (raw - static_cast<long double>(blk * kBlock) * static_cast<long double>(mean)));
    raw += static_cast<long double>(block_sum[blk]);
  }
  // Pass 2: the phase inside each block from its base.
  out[0] = 0.0;
  core::for_each_task(executor, tasks, split, [&](std::size_t t) {
    for (std::size_t blk = t * kBlocksPerTask; blk < std::min(blocks, (t + 1) * kBlocksPerTask); ++blk) {
      const std::size_t b = blk * kBlock, e = std::min(n, b + kBlock);
      const double start = base[blk];
      double local = 0.0;
      for (std::size_t i = b; i < e; ++i) {
        local += (rate(i) - mean) * tau0;
        out[i + 1] = start + local;
      }
    }
  });
}
}  // namespace

std::vector<double> phase_from_rate(std::span<const double> rate, double rate_hz) {
  std::vector<double> x(rate.size() + 1);
  build_phase(
      rate.size(), [rate](std::size_t i) { return rate[i]; }, rate_hz, x.data(), nullptr);
  return x;
}

// Kernels: GCC vector extensions, 4-wide doubles (two SSE2 ops on the x86-64 baseline), compiled
// for the baseline, AVX2+FMA and (the chain kernel, 8-wide) AVX-512F, chosen at run time from
// the CPU's feature bits — the binary stays portable. (An `arch=haswell` target_clones resolver
// picks its body only on a CPU that *is* a Haswell, so on this Xeon the old kernel ran the SSE2
// body, 2–3× slower.) The variants round differently in the last bits (FMA, lane counts); on one
// machine the result is fixed. Only used inside this file, so the ABI note about passing wide
// vectors without AVX does not apply.
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__)
#define FOGRIG_ALLAN_X86 1
#define FOGRIG_ALLAN_AVX2 __attribute__((target("avx2,fma")))
#define FOGRIG_ALLAN_AVX512 __attribute__((target("avx512f")))
#else
#define FOGRIG_ALLAN_X86 0
#endif

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"
namespace {
using v4d = double __attribute__((vector_size(32)));
using v8d = double __attribute__((vector_size(64)));

[[gnu::always_inline]] inline v4d load4(const double* p) {
  v4d v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

// Σ (x2 − 2x1 + x0)² over [b, e) in 16 lanes (four 4-wide vectors: enough independent chains to
// hide the add latency).
[[gnu::always_inline]] inline double block_sum_body(const double* x0, const double* x1, const double* x2,
                                                    std::size_t b, std::size_t e) {
  v4d a0 = {0, 0, 0, 0}, a1 = a0, a2 = a0, a3 = a0;
  std::size_t i = b;
  for (; i + 16 <= e; i += 16) {
    const v4d d0 = load4(x2 + i) - 2.0 * load4(x1 + i) + load4(x0 + i);
    const v4d d1 = load4(x2 + i + 4) - 2.0 * load4(x1 + i + 4) + load4(x0 + i + 4);
    const v4d d2 = load4(x2 + i + 8) - 2.0 * load4(x1 + i + 8) + load4(x0 + i + 8);
    const v4d d3 = load4(x2 + i + 12) - 2.0 * load4(x1 + i + 12) + load4(x0 + i + 12);
    a0 += d0 * d0;
    a1 += d1 * d1;
    a2 += d2 * d2;
    a3 += d3 * d3;
  }
  const v4d a = (a0 + a1) + (a2 + a3);
  double tail = 0.0;
  for (; i < e; ++i) {
    const double d = x2[i] - 2.0 * x1[i] + x0[i];
    tail += d * d;
  }
  return ((a[0] + a[1]) + (a[2] + a[3])) + tail;
}

// A doubling chain m_j = m_0·2^j (the octave set): x_{i+2m_j} = x_{i+m_{j+1}}, so G averaging
// factors need only G + 2 loads per 4 terms (the base x_i, and cursors c_j = x + m_j, j ≤ G,
// c_G = x + 2m_{G−1}) instead of 3G, and the cursor blocks stay hot between consecutive m.
// out[j] += Σ_{i∈[b,e)} (c_{j+1}[i] − 2c_j[i] + x[i])².
template <class V>
[[gnu::always_inline]] inline V loadv(const double* p) {
  V v;
  std::memcpy(&v, p, sizeof v);
  return v;
}

template <int G, class V = v4d>
[[gnu::always_inline]] inline void chain_body(const double* x, const double* const* c, std::size_t b,
                                              std::size_t e, double* out) {
  constexpr std::size_t W = sizeof(V) / sizeof(double);
  V acc[G];
  for (int j = 0; j < G; ++j) acc[j] = V{};
  std::size_t i = b;
  for (; i + W <= e; i += W) {
    const V x0 = loadv<V>(x + i);
    V prev = loadv<V>(c[0] + i);
#pragma GCC unroll 8
    for (int j = 0; j < G; ++j) {
      const V next = loadv<V>(c[j + 1] + i);
      const V d = (next + x0) - 2.0 * prev;
      acc[j] += d * d;
      prev = next;
    }
  }
  for (int j = 0; j < G; ++j) {
    double tail = 0.0;
    for (std::size_t k = i; k < e; ++k) {
      const double d = (c[j + 1][k] + x[k]) - 2.0 * c[j][k];
      tail += d * d;
    }
    double lanes = 0.0;
    for (std::size_t l = 0; l < W; ++l) lanes += acc[j][l];
    out[j] += lanes + tail;
  }
}

constexpr int kChainMax = 8;  // 8 accumulators + 4 working vectors fit the 16 vector registers

template <class V = v4d>
[[gnu::always_inline]] inline void chain_dispatch(int g, const double* x, const double* const* c,
                                                  std::size_t b, std::size_t e, double* out) {
  switch (g) {
    case 1:
      return chain_body<1, V>(x, c, b, e, out);
    case 2:
      return chain_body<2, V>(x, c, b, e, out);
    case 3:
      return chain_body<3, V>(x, c, b, e, out);
    case 4:
      return chain_body<4, V>(x, c, b, e, out);
    case 5:
      return chain_body<5, V>(x, c, b, e, out);
    case 6:
      return chain_body<6, V>(x, c, b, e, out);
    case 7:
      return chain_body<7, V>(x, c, b, e, out);
    default:
      return chain_body<8, V>(x, c, b, e, out);
  }
}

double block_sum_base(const double* x0, const double* x1, const double* x2, std::size_t b, std::size_t e) {
  return block_sum_body(x0, x1, x2, b, e);
}
void chain_base(int g, const double* x, const double* const* c, std::size_t b, std::size_t e, double* out) {
  chain_dispatch(g, x, c, b, e, out);
}
#if FOGRIG_ALLAN_X86
FOGRIG_ALLAN_AVX2 double block_sum_avx2(const double* x0, const double* x1, const double* x2, std::size_t b,
                                        std::size_t e) {
  return block_sum_body(x0, x1, x2, b, e);
}
FOGRIG_ALLAN_AVX2 void chain_avx2(int g, const double* x, const double* const* c, std::size_t b,
                                  std::size_t e, double* out) {
  chain_dispatch(g, x, c, b, e, out);
}
FOGRIG_ALLAN_AVX512 void chain_avx512(int g, const double* x, const double* const* c, std::size_t b,
                                      std::size_t e, double* out) {
  chain_dispatch<v8d>(g, x, c, b, e, out);
}
bool use_avx512() {
  static const bool yes = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") != 0;
  }();
  return yes;
}
bool use_avx2() {
  static const bool yes = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  }();
  return yes;
}
#endif

double block_sum(const double* x0, const double* x1, const double* x2, std::size_t b, std::size_t e) {
#if FOGRIG_ALLAN_X86
  if (use_avx2()) return block_sum_avx2(x0, x1, x2, b, e);
#endif
  return block_sum_base(x0, x1, x2, b, e);
}

void chain_sums(int g, const double* x, const double* const* c, std::size_t b, std::size_t e, double* out) {
#if FOGRIG_ALLAN_X86
  if (use_avx512()) return chain_avx512(g, x, c, b, e, out);
  if (use_avx2()) return chain_avx2(g, x, c, b, e, out);
#endif
  chain_base(g, x, c, b, e, out);
}
}  // namespace
#pragma GCC diagnostic pop

long double second_difference_sum(std::span<const double> phase, std::int64_t m) {
  const auto n_phase = static_cast<std::int64_t>(phase.size());
  if (m < 1 || n_phase < 2 * m + 1)
    throw std::invalid_argument("allan: too few phase points for the averaging factor");
  const std::size_t n = static_cast<std::size_t>(n_phase - 2 * m);
  const double* x0 = phase.data();
  const double* x1 = x0 + m;
  const double* x2 = x0 + 2 * m;
  // Blocks of 4096 terms are summed in 16 double lanes (vectorised, short rounding chains); the
  // block sums go into a long double, so the error stays ~1e-16 relative for 7 M terms.
  constexpr std::size_t kBlock = 4096;
  long double total = 0.0L;
  for (std::size_t b = 0; b < n; b += kBlock) total += block_sum(x0, x1, x2, b, std::min(n, b + kBlock));
  return total;
}

std::vector<long double> second_difference_sums(std::span<const double> phase,
                                                std::span<const std::int64_t> ms, core::Executor* executor) {
  const auto n_phase = static_cast<std::int64_t>(phase.size());
  for (std::int64_t m : ms)
    if (m < 1 || n_phase < 2 * m + 1)
      throw std::invalid_argument("allan: too few phase points for the averaging factor");
  std::vector<long double> out(ms.size(), 0.0L);
  if (ms.empty()) return out;
  // One sweep over the terms i in blocks: for each block, every m adds its terms while the
  // neighbourhood x[b … b + 2m + kBlock] is hot, so consecutive m share their cursor blocks and x
  // streams from memory about once per cursor beyond the L2 window instead of three times per m.
  // Runs of doubling m (m, 2m, 4m, … — the whole octave set) use the chain kernel (G + 2 loads
  // per 4 terms for G factors); other m the three-stream kernel. Each m stops at its own
  // n = N_x − 2m. The range is cut into fixed chunks (independent of the thread count), each
  // chunk's per-m sums are kept apart and added in chunk order, so the result is bit-identical
  // for any number of threads.
  constexpr std::size_t kBlock = 4096;
  constexpr std::size_t kChunk = 32 * kBlock;
  std::vector<std::size_t> order(ms.size());
  for (std::size_t k = 0; k < order.size(); ++k) order[k] = k;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return ms[a] < ms[b]; });
  std::vector<std::size_t> sm(ms.size()), sn(ms.size());  // sorted m and their term counts
  for (std::size_t k = 0; k < order.size(); ++k) {
    sm[k] = static_cast<std::size_t>(ms[order[k]]);
    sn[k] = phase.size() - 2 * sm[k];
  }
  // Runs: maximal stretches of at most kChainMax factors, each twice the one before.
  struct Run {
    std::size_t first, count;
  };
  std::vector<Run> runs;
  for (std::size_t k = 0; k < sm.size();) {
    std::size_t len = 1;
    while (k + len < sm.size() && len < static_cast<std::size_t>(kChainMax) &&
           sm[k + len] == 2 * sm[k + len - 1])
      ++len;
    runs.push_back({k, len});
    k += len;
  }
  const double* x = phase.data();
  const std::size_t kn = sm.size();
  const std::size_t n_max = sn[0];  // smallest m
  const std::size_t chunks = (n_max + kChunk - 1) / kChunk;
  std::vector<long double> partial(chunks * kn, 0.0L);
  auto work = [&](std::size_t ci) {
    const std::size_t c0 = ci * kChunk, c1 = std::min(n_max, c0 + kChunk);
    long double* acc = partial.data() + ci * kn;
    const double* cur[kChainMax + 1];
    double sums[kChainMax];
    for (std::size_t b = c0; b < c1; b += kBlock) {
      const std::size_t e = std::min(c1, b + kBlock);
      for (const Run& r : runs) {
        if (sn[r.first] <= b) break;  // sorted: every later m is shorter still
        if (r.count == 1) {
          const std::size_t m = sm[r.first];
          acc[r.first] += block_sum(x, x + m, x + 2 * m, b, std::min(e, sn[r.first]));
          continue;
        }
        for (std::size_t j = 0; j < r.count; ++j) cur[j] = x + sm[r.first + j];
        cur[r.count] = x + 2 * sm[r.first + r.count - 1];
        // Factors of the run still active in [b, e): the longest prefix, clipped at its last n.
        std::size_t lo = b;
        std::size_t active = r.count;
        while (lo < e) {
          while (active > 0 && sn[r.first + active - 1] <= lo) --active;
          if (active == 0) break;
          const std::size_t hi = std::min(e, sn[r.first + active - 1]);
          for (std::size_t j = 0; j < active; ++j) sums[j] = 0.0;
          chain_sums(static_cast<int>(active), x, cur, lo, hi, sums);
          for (std::size_t j = 0; j < active; ++j) acc[r.first + j] += sums[j];
          lo = hi;
        }
      }
    }
  };
  core::for_each_task(executor, chunks, worth_splitting(n_max * kn), work);
  for (std::size_t c = 0; c < chunks; ++c)
    for (std::size_t j = 0; j < kn; ++j) out[order[j]] += partial[c * kn + j];
  return out;
}

// ------------------------------------------------------------------------- noise identification

namespace {

// Removes the least-squares quadratic from v in place (t scaled to [−1, 1] for conditioning).
void detrend_quadratic(std::vector<double>& v) {
  const std::size_t n = v.size();
  if (n < 3) return;
  const double half = static_cast<double>(n - 1) / 2.0;
  double s[5] = {0, 0, 0, 0, 0}, r[3] = {0, 0, 0};
  for (std::size_t i = 0; i < n; ++i) {
    const double t = (static_cast<double>(i) - half) / half, t2 = t * t;
    s[0] += 1.0;
    s[1] += t;
    s[2] += t2;
    s[3] += t2 * t;
    s[4] += t2 * t2;
    r[0] += v[i];
    r[1] += t * v[i];
    r[2] += t2 * v[i];
  }
  // Solve the 3×3 normal equations [s0 s1 s2; s1 s2 s3; s2 s3 s4] c = r (Cramer).
  const double a[3][3] = {{s[0], s[1], s[2]}, {s[1], s[2], s[3]}, {s[2], s[3], s[4]}};
  auto det3 = [](const double m[3][3]) {
    return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
           m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
           m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  };
  const double d = det3(a);
  if (d == 0.0) return;
  double c[3];
  for (int col = 0; col < 3; ++col) {
    double b[3][3];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j) b[i][j] = (j == col) ? r[i] : a[i][j];
    c[col] = det3(b) / d;
  }
  for (std::size_t i = 0; i < n; ++i) {
    const double t = (static_cast<double>(i) - half) / half;
    v[i] -= c[0] + t * (c[1] + t * c[2]);
  }
}

double lag1_acf(const std::vector<double>& v) {
  double mu = 0.0;
  for (double e : v) mu += e;
  mu /= static_cast<double>(v.size());
  double num = 0.0, den = 0.0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const double d = v[i] - mu;
    den += d * d;
    if (i + 1 < v.size()) num += d * (v[i + 1] - mu);
  }
  return den > 0.0 ? num / den : 0.0;
}

}  // namespace

bool identify_alpha_lag1(std::span<const double> phase, std::int64_t m, int& alpha) {
  if (m < 1) return false;
  // The lag-1 ACF of 2^17 points is good to ~±0.003, far finer than the α boundaries (±0.25 in
  // ρ): longer series are identified on their first 2^17 decimated points.
  constexpr std::size_t kMaxPoints = 1u << 17;
  std::vector<double> v;
  v.reserve(std::min(kMaxPoints, phase.size() / static_cast<std::size_t>(m) + 1));
  // A strided gather (one cache line per point once m ≥ 8): prefetched 16 points ahead, the
  // hardware prefetcher does not follow strides across pages.
  const auto step = static_cast<std::size_t>(m);
  for (std::size_t i = 0; i < phase.size() && v.size() < kMaxPoints; i += step) {
    if (step >= 8 && i + 16 * step < phase.size()) __builtin_prefetch(phase.data() + i + 16 * step);
    v.push_back(phase[i]);
  }
  if (v.size() < 30) return false;
  detrend_quadratic(v);
  constexpr int kMaxDifferences = 2;  // ADEV: d_max = 2
  for (int d = 0;; ++d) {
    const double r1 = lag1_acf(v);
    const double rho = r1 / (1.0 + r1);
    if (rho < 0.25 || d >= kMaxDifferences) {
      // Phase data: α = −2(ρ + d) + 2, rounded as Riley & Greenhall.
      const int a = static_cast<int>(-std::lround(2.0 * rho)) - 2 * d + 2;
      alpha = std::clamp(a, -2, 2);
      return true;
    }
    for (std::size_t i = 0; i + 1 < v.size(); ++i) v[i] = v[i + 1] - v[i];
    v.pop_back();
  }
}

namespace {
double b1_theory(double n, int mu) {
  switch (mu) {
    case 1:
      return n / 2.0;
    case 0:
      return n * std::log(n) / (2.0 * (n - 1.0) * std::log(2.0));
    case -1:
      return 1.0;
    case -2:
      return (n * n - 1.0) / (1.5 * n * (n - 1.0));
    default:
      return n * (1.0 - std::pow(n, mu)) / (2.0 * (n - 1.0) * (1.0 - std::pow(2.0, mu)));
  }
}
}  // namespace

bool identify_alpha_b1(std::span<const double> phase, std::int64_t m, double avar_phase, int& alpha) {
  if (m < 1 || !(avar_phase > 0.0)) return false;
  const std::size_t step = static_cast<std::size_t>(m);
  const std::size_t count = (phase.size() - 1) / step;
  if (count < 2) return false;
  long double sum = 0.0L, sum2 = 0.0L;
  for (std::size_t k = 0; k < count; ++k) {
    const long double d = static_cast<long double>(phase[(k + 1) * step]) - phase[k * step];
    sum += d;
    sum2 += d * d;
  }
  const long double nn = static_cast<long double>(count);
  const double var = static_cast<double>((sum2 - sum * sum / nn) / (nn - 1.0L));
  const double b1 = var / avar_phase;
  const double n = static_cast<double>(count);
  // Walk from μ = 1 (RW FM) down: the first μ whose lower boundary lies below the measured B1.
  int mu = 1;
  while (mu > -2) {
    const double boundary = std::sqrt(b1_theory(n, mu) * b1_theory(n, mu - 1));
    if (b1 >= boundary) break;
    --mu;
  }
  alpha = mu == -2 ? 2 : -mu - 1;  // μ = −1 ↔ α = 0, μ = 0 ↔ α = −1, μ = 1 ↔ α = −2
  return true;
}

// --------------------------------------------------------------------------- EDF and CI

double edf_simple(int alpha, std::int64_t m_i, std::int64_t n_i) {
  const double n = static_cast<double>(n_i), m = static_cast<double>(m_i);
  switch (alpha) {
    case 2:
      return (n + 1.0) * (n - 2.0 * m) / (2.0 * (n - m));
    case 1: {
      const double a = (n - 1.0) / (2.0 * m), b = (2.0 * m + 1.0) * (n - 1.0) / 4.0;
      return std::exp(std::sqrt(std::log(a) * std::log(b)));
    }
    case 0:
      return (3.0 * (n - 1.0) / (2.0 * m) - 2.0 * (n - 2.0) / n) * (4.0 * m * m / (4.0 * m * m + 5.0));
    case -1:
      return m_i == 1 ? 2.0 * (n - 2.0) / (2.3 * n - 4.9) : 5.0 * n * n / (4.0 * m * (n + 3.0 * m));
    case -2:
      return (n - 2.0) / (m * (n - 3.0) * (n - 3.0)) *
             ((n - 1.0) * (n - 1.0) - 3.0 * m * (n - 1.0) + 4.0 * m * m);
    default:
      return n - 1.0;
  }
}

namespace {

// Greenhall & Riley, "Uncertainty of stability variances based on finite differences" (PTTI
// 2004), eqs. (7)–(10), specialised to the Allan variance (d = 2).
constexpr double kInf = std::numeric_limits<double>::infinity();

double gh_sw(double t, int alpha) {
  const double at = std::abs(t);
  switch (alpha) {
    case 2:
      return -at;
    case 1:
      return t == 0.0 ? 0.0 : t * t * std::log(at);
    case 0:
      return at * at * at;
    case -1:
      return t == 0.0 ? 0.0 : t * t * t * t * std::log(at);
    case -2:
      return at * at * at * at * at;
    case -3:
      return t == 0.0 ? 0.0 : std::pow(t, 6) * std::log(at);
    default:
      return std::pow(at, 7);  // −4
  }
}

double gh_sx(double t, double f, int alpha) {
  if (std::isinf(f)) return gh_sw(t, alpha + 2);
  return f * f * (2.0 * gh_sw(t, alpha) - gh_sw(t - 1.0 / f, alpha) - gh_sw(t + 1.0 / f, alpha));
}

double gh_sz(double t, double f, int alpha) {
  return 6.0 * gh_sx(t, f, alpha) - 4.0 * gh_sx(t - 1.0, f, alpha) - 4.0 * gh_sx(t + 1.0, f, alpha) +
         gh_sx(t - 2.0, f, alpha) + gh_sx(t + 2.0, f, alpha);
}

double gh_basic_sum(double j, double mm, double s, double f, int alpha) {
  const double z0 = gh_sz(0.0, f, alpha);
  double sum = z0 * z0;
  const double zj = gh_sz(j / s, f, alpha);
  sum += (1.0 - j / mm) * zj * zj;
  for (int k = 1; k < static_cast<int>(j); ++k) {
    const double z = gh_sz(k / s, f, alpha);
    sum += 2.0 * (1.0 - k / mm) * z * z;
  }
  return sum;
}

}  // namespace

double edf_oadev_greenhall(int alpha, std::int64_t m_i, std::int64_t n_i) {
  constexpr int d = 2;
  constexpr double kJMax = 100.0;
  const double m = static_cast<double>(m_i), n = static_cast<double>(n_i);
  const double f = m, s = m;  // unmodified variance (F = m), overlapping (S = m)
  const double l = m / f + m * d;
  const double mm = 1.0 + std::floor(s * (n - l) / m);
  const double j = std::min(mm, (d + 1) * s);
  const double r = mm / s;
  if (mm < 1.0) return 1.0;
  if (alpha <= 0) {
    // Table 2 (α ≤ 0, d = 2) of Greenhall & Riley.
    static constexpr double a0s[3] = {2.0 / 3.0, 0.852, 1.079}, a1s[3] = {1.0 / 3.0, 0.375, 0.368};
    if (j <= kJMax) {
      const double mp = (m * (d + 1) <= kJMax) ? m : kInf;
      const double z0 = gh_sz(0.0, mp, alpha);
      return 1.0 / (gh_basic_sum(j, mm, s, mp, alpha) / (z0 * z0 * mm));
    }
    if (r > d + 1) {
      const int row = -alpha;  // 0, 1, 2
      return 1.0 / ((1.0 / r) * (a0s[row] - a1s[row] / r));
    }
    const double mp = kJMax / r;
    const double z0 = gh_sz(0.0, kInf, alpha);
    return 1.0 / (gh_basic_sum(kJMax, kJMax, mp, kInf, alpha) / (z0 * z0 * kJMax));
  }
  if (alpha == 1) {
    constexpr double a0 = 790.0, a1 = 410.0, b0 = 15.23, b1 = 12.0;
    if (j <= kJMax) {
      const double z0 = gh_sz(0.0, m, 1);
      return 1.0 / (gh_basic_sum(j, mm, s, m, 1) / (z0 * z0 * mm));
    }
    const double b = b0 + b1 * std::log(m);
    if (r > d + 1) return 1.0 / ((a0 - a1 / r) / (b * b * r));
    const double mp = kJMax / r;
    return 1.0 / (gh_basic_sum(kJMax, kJMax, mp, mp, 1) / (b * b * kJMax));
  }
  // α = +2.
  if (std::ceil(r) <= d) return edf_simple(alpha, m_i, n_i);  // not covered by the paper's shortcut
  const double a0 = 35.0 / 18.0, a1 = d / 2.0;                // C(8,4)/C(4,2)², d/2
  return 1.0 / ((1.0 / mm) * (a0 - a1 / r));
}

Interval chi2_interval(double deviation, double edf, double confidence) {
  if (!(edf > 0.0) || !std::isfinite(edf)) return {deviation, deviation};
  const double p = std::min(std::abs(confidence), std::abs(confidence - 1.0)) / 2.0;
  const boost::math::chi_squared_distribution<double> chi2(edf);
  const double chi_lo = boost::math::quantile(chi2, p);
  const double chi_hi = boost::math::quantile(chi2, 1.0 - p);
  const double var = deviation * deviation;
  return {std::sqrt(edf * var / chi_hi), std::sqrt(edf * var / chi_lo)};
}

// ------------------------------------------------------------------------------- driver

namespace {

// The overlapping ADEV of the n samples rate(i).
template <class Rate>
AllanCurve adev_of(std::size_t n_rate, const Rate& rate, double rate_hz, const AllanOptions& options) {
  if (!(rate_hz > 0.0) || !std::isfinite(rate_hz))
    throw std::invalid_argument("allan: rate_hz must be a positive number");
  if (n_rate < 3)
    throw std::invalid_argument("allan: need at least 3 rate samples, got " + std::to_string(n_rate));
  if (!options.identify_noise && (options.assume_alpha < -2 || options.assume_alpha > 2))
    throw std::invalid_argument("allan: assume_alpha must be in [-2, 2]");
  AllanCurve curve;
  curve.rate_hz = rate_hz;
  curve.n_samples = n_rate;
  core::HugeBuffer phase(n_rate + 1);
  build_phase(n_rate, rate, rate_hz, phase.data(), options.executor);
  const std::span<const double> x = phase.span();
  const auto n_phase = static_cast<std::int64_t>(x.size());
  const double tau0 = 1.0 / rate_hz;
  int last_alpha = options.assume_alpha;
  bool have_alpha = !options.identify_noise;
  std::vector<std::int64_t> ms = averaging_factors(options.taus, n_rate, rate_hz);
  curve.points.reserve(ms.size());
  const std::vector<long double> sums = second_difference_sums(x, ms, options.executor);
  // The lag-1 noise identification of every τ is independent of the others (the sequential pass
  // below only caps it): computed up front, in parallel.
  std::vector<int> lag1_alpha(ms.size(), 0);
  std::vector<char> lag1_ok(ms.size(), 0);
  if (options.confidence_intervals && options.identify_noise)
    core::for_each_task(options.executor, ms.size(), n_phase >= (1 << 16), [&](std::size_t k) {
      lag1_ok[k] = identify_alpha_lag1(x, ms[k], lag1_alpha[k]) ? 1 : 0;
    });
  for (std::size_t k = 0; k < ms.size(); ++k) {
    const std::int64_t m = ms[k];
    AllanPoint p;
    p.m = m;
    p.tau_s = static_cast<double>(m) * tau0;
    p.n = n_phase - 2 * m;
    const long double s = sums[k];
    const long double md = static_cast<long double>(m) * tau0;
    p.adev = static_cast<double>(std::sqrt(s / (2.0L * md * md * static_cast<long double>(p.n))));
    p.ci_lo = p.ci_hi = p.adev;
    if (options.confidence_intervals) {
      int a = last_alpha;
      const double avar_phase = static_cast<double>(s / (2.0L * static_cast<long double>(p.n)));
      int b1_alpha = 0;
      // Where few decimated points remain (< 100), a noise ID is a guess (r1 ± 0.1…0.2) and a
      // wrong PM guess is costly (EDF ~n instead of ~N/m): there α may not rise above
      // max(previous α, 0) — for a sum of power laws the dominant α never rises with τ; moves
      // among the FM types (EDFs within ~2× of each other) are left to the data, as Stable32.
      const bool few = static_cast<double>(n_phase) / static_cast<double>(m) < 100.0;
      if (options.identify_noise && lag1_ok[k] != 0) {
        a = lag1_alpha[k];
        if (few && have_alpha) a = std::min(a, std::max(last_alpha, 0));
        last_alpha = a;
        have_alpha = true;
      } else if (options.identify_noise && identify_alpha_b1(x, m, avar_phase, b1_alpha)) {
        a = std::min(b1_alpha, have_alpha ? std::max(last_alpha, 0) : 0);
        last_alpha = a;
        have_alpha = true;
      } else if (!have_alpha) {
        a = 0;  // fewer than 30 decimated points from the start: assume white FM
      }
      p.alpha = a;
      p.edf = options.edf == EdfMethod::greenhall ? edf_oadev_greenhall(a, m, n_phase)
                                                  : edf_simple(a, m, n_phase);
      const Interval ci = chi2_interval(p.adev, p.edf, options.confidence);
      p.ci_lo = ci.lo;
      p.ci_hi = ci.hi;
    }
    curve.points.push_back(p);
  }
  return curve;
}

}  // namespace

AllanCurve overlapping_adev(std::span<const double> rate, double rate_hz, const AllanOptions& options) {
  return adev_of(
      rate.size(), [rate](std::size_t i) { return rate[i]; }, rate_hz, options);
}

AllanCurve overlapping_adev(std::span<const std::int32_t> counts, double scale, double rate_hz,
                            const AllanOptions& options) {
  return adev_of(
      counts.size(), [counts, scale](std::size_t i) { return static_cast<double>(counts[i]) * scale; },
      rate_hz, options);
}

}  // namespace fogrig::pipelines
