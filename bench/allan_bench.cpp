// Allan-deviation benchmark (methods.md §8): overlapping ADEV at octave τ on 10 h of 200 Hz
// data (7.2 M samples), against allantools' oadev (~0.9 s for the same job, numpy), and the
// whole `fogrig analyze allan` path (CSV of 7.2 M rows × 4 channels → ADEV with CIs and
// coefficients) against the same 0.9 s. Aim: ≥ 10× faster than allantools for the ADEV.
//
// Usage: allan_bench [path/to/fogrig]   (with a fogrig binary, its end-to-end run is timed too)
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "procedures/pipelines/allan.hpp"
#include "procedures/pipelines/csv_table.hpp"
#include "procedures/pipelines/noise.hpp"

namespace {

using Clock = std::chrono::steady_clock;
constexpr double kAllantoolsS = 0.9;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Best wall and CPU time of `runs` runs (CPU time is the honest figure on a shared machine).
struct Timing {
  double wall = 1e9, cpu = 1e9;
};
template <class F>
Timing best_of(int runs, F&& f) {
  Timing best;
  for (int i = 0; i < runs; ++i) {
    const auto t0 = Clock::now();
    const double c0 = cpu_seconds();
    f();
    best.cpu = std::min(best.cpu, cpu_seconds() - c0);
    best.wall = std::min(best.wall, seconds_since(t0));
  }
  return best;
}

void append_number(std::string& buf, double v, int decimals) {
  char tmp[32];
  const auto r = std::to_chars(tmp, tmp + sizeof tmp, v, std::chars_format::fixed, decimals);
  buf.append(tmp, r.ptr);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace fogrig::pipelines;
  const std::size_t n = 7200000;  // 10 h at 200 Hz
  std::mt19937_64 rng(1);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<std::vector<double>> ch(4, std::vector<double>(n));
  for (auto& c : ch) {
    double walk = 0.0;
    for (double& v : c) {
      walk += 1e-4 * g(rng);
      v = 15.0 + 4.2 * g(rng) + walk;  // °/h: Earth-rate-like offset, ARW, a little RRW
    }
  }
  // One thread (CPU time = the honest figure on a shared machine), then every core (wall time:
  // what a user waits; numpy's oadev uses one core).
  AllanOptions fast;
  fast.confidence_intervals = false;
  fast.threads = 1;
  std::size_t points = 0;
  const Timing t_adev1 = best_of(5, [&] { points = overlapping_adev(ch[0], 200.0, fast).points.size(); });
  fast.threads = 0;
  const Timing t_adev = best_of(5, [&] { overlapping_adev(ch[0], 200.0, fast); });
  AllanOptions ci1;
  ci1.threads = 1;
  const Timing t_ci1 = best_of(3, [&] { overlapping_adev(ch[0], 200.0, ci1); });
  const Timing t_ci = best_of(3, [&] { overlapping_adev(ch[0], 200.0, AllanOptions{}); });
  std::printf(
      "oadev octave, %zu samples, %zu taus, 1 thread: %.1f ms CPU (%.1f ms wall)  (allantools ~%.0f ms: "
      "%.1fx "
      "faster; limit 90 ms: %s)\n",
      n, points, 1e3 * t_adev1.cpu, 1e3 * t_adev1.wall, 1e3 * kAllantoolsS, kAllantoolsS / t_adev1.cpu,
      t_adev1.cpu <= 0.09 ? "met" : "MISSED");
  std::printf("oadev octave, %d threads: %.1f ms wall (%.1f ms CPU)  (%.1fx allantools; limit 90 ms: %s)\n",
              allan_threads(0), 1e3 * t_adev.wall, 1e3 * t_adev.cpu, kAllantoolsS / t_adev.wall,
              t_adev.wall <= 0.09 ? "met" : "MISSED");
  std::printf(
      "oadev octave with noise ID, Greenhall EDF and chi2 CIs: 1 thread %.1f ms CPU; %d threads %.1f ms wall "
      " "
      "(%.1fx allantools' bare oadev)\n",
      1e3 * t_ci1.cpu, allan_threads(0), 1e3 * t_ci.wall, kAllantoolsS / t_ci.wall);

  const std::string path = "/tmp/fogrig_allan_bench.csv";
  {
    const auto t0 = Clock::now();
    std::ofstream out(path, std::ios::binary);
    std::string buf = "t_s,g1,g2,g3,g4\n";
    for (std::size_t i = 0; i < n; ++i) {
      append_number(buf, static_cast<double>(i) * 0.005, 3);
      for (int c = 0; c < 4; ++c) {
        buf.push_back(',');
        append_number(buf, ch[static_cast<std::size_t>(c)][i], 6);
      }
      buf.push_back('\n');
      if (buf.size() > (8u << 20)) {
        out << buf;
        buf.clear();
      }
    }
    out << buf;
    std::printf("wrote %s (%zu rows × 5 columns) in %.2f s\n", path.c_str(), n, seconds_since(t0));
  }
  double t_read = 0.0;
  const Timing t_total = best_of(2, [&] {
    const auto r0 = Clock::now();
    const CsvTable t = read_csv_file(path);
    t_read = seconds_since(r0);
    for (std::size_t c = 1; c < t.names.size(); ++c) {
      const AllanCurve curve = overlapping_adev(t.columns[c], 200.0, AllanOptions{});
      fit_allan_model(curve);
    }
  });
  std::printf(
      "analyze allan in-process (CSV read %.2f s wall + 4 channels ADEV/CI/fit): %.2f s wall (%.2f s CPU)  "
      "(vs allantools' %.1f s for one channel's oadev alone: %.1fx; limit 0.9 s: %s)\n",
      t_read, t_total.wall, t_total.cpu, kAllantoolsS, kAllantoolsS / t_total.wall,
      t_total.wall <= kAllantoolsS ? "met" : "MISSED");
  if (argc > 1) {
    const std::string cmd = std::string(argv[1]) + " analyze allan --input " + path +
                            " --rate-hz 200 --unit dph --json > /dev/null";
    const auto t0 = Clock::now();
    const int rc = std::system(cmd.c_str());
    const double t_cli = seconds_since(t0);
    std::printf(
        "`fogrig analyze allan` end to end: %.2f s wall (rc %d; %.1fx allantools' one-channel oadev)\n",
        t_cli, rc, kAllantoolsS / t_cli);
  }
  std::remove(path.c_str());
  return 0;
}
