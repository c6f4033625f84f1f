// Allan-deviation benchmark (docs/methods/noise.md): overlapping ADEV at octave τ on 10 h of 200 Hz
// data (7.2 M samples), against allantools' oadev (~0.9 s for the same job, numpy), and the
// whole `fogrig analyze allan` job (CSV of 7.2 M rows × 5 columns → 4 channels of ADEV with CIs
// and coefficients; and the same for one rate column) against the same 0.9 s. Aims: ADEV ≤ 90 ms
// (10× allantools), the CLI job < 0.9 s. Every figure is the median of several runs, CPU and wall time both
// (on a shared machine the CPU time is the steadier one; run at load < 1.5).
//
// Usage: allan_bench [path/to/fogrig]   (with a fogrig binary, its end-to-end run is timed too)
#include <sys/resource.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <random>
#include <string>
#include <vector>

#include "daq/csv_table.hpp"
#include "procedures/pipelines/allan.hpp"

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

double children_cpu_seconds() {
  rusage ru{};
  getrusage(RUSAGE_CHILDREN, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
}

// Median wall and CPU time of `runs` runs (each median taken on its own).
struct Timing {
  double wall = 0, cpu = 0;
};
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
template <class F>
Timing median_of(int runs, F&& f) {
  std::vector<double> wall, cpu;
  for (int i = 0; i < runs; ++i) {
    const auto t0 = Clock::now();
    const double c0 = cpu_seconds();
    f();
    cpu.push_back(cpu_seconds() - c0);
    wall.push_back(seconds_since(t0));
  }
  return {median(wall), median(cpu)};
}

void append_number(std::string& buf, double v, int decimals) {
  char tmp[32];
  const auto r = std::to_chars(tmp, tmp + sizeof tmp, v, std::chars_format::fixed, decimals);
  buf.append(tmp, r.ptr);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace fogrig::pipelines;
  using fogrig::daq::CsvReadOptions;
  using fogrig::daq::read_csv_file;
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
  // One thread (its CPU time: what the kernel costs), then every core (wall time: what a user
  // waits; numpy's oadev uses one core).
  // The library starts no threads: the cores come as an executor (core/parallel.hpp).
  fogrig::core::ThreadExecutor cores;
  AllanOptions fast;
  fast.confidence_intervals = false;
  std::size_t points = 0;
  const Timing t_adev1 = median_of(9, [&] { points = overlapping_adev(ch[0], 200.0, fast).points.size(); });
  fast.executor = &cores;
  const Timing t_adev = median_of(9, [&] { overlapping_adev(ch[0], 200.0, fast); });
  AllanOptions ci1;
  const Timing t_ci1 = median_of(5, [&] { overlapping_adev(ch[0], 200.0, ci1); });
  AllanOptions ci;
  ci.executor = &cores;
  const Timing t_ci = median_of(5, [&] { overlapping_adev(ch[0], 200.0, ci); });
  constexpr double kLimit = 0.09;
  std::printf(
      "oadev octave, %zu samples, %zu taus, 1 thread: %.1f ms CPU (%.1f ms wall)  (allantools ~%.0f ms: "
      "%.1fx; "
      "%.2f of the 90 ms limit: %s)\n",
      n, points, 1e3 * t_adev1.cpu, 1e3 * t_adev1.wall, 1e3 * kAllantoolsS, kAllantoolsS / t_adev1.cpu,
      t_adev1.cpu / kLimit, t_adev1.cpu <= kLimit ? "met" : "MISSED");
  std::printf(
      "oadev octave, %d threads: %.1f ms wall (%.1f ms CPU)  (%.1fx allantools; %.2f of the limit: %s)\n",
      cores.concurrency(), 1e3 * t_adev.wall, 1e3 * t_adev.cpu, kAllantoolsS / t_adev.wall,
      t_adev.wall / kLimit, t_adev.wall <= kLimit ? "met" : "MISSED");
  std::printf(
      "oadev octave with noise ID, Greenhall EDF and chi2 CIs: 1 thread %.1f ms CPU (%.1f ms wall); %d "
      "threads "
      "%.1f ms wall (%.1f ms CPU)\n",
      1e3 * t_ci1.cpu, 1e3 * t_ci1.wall, cores.concurrency(), 1e3 * t_ci.wall, 1e3 * t_ci.cpu);

  // The CLI job on two CSVs of 7.2 M rows: one rate column (the like-for-like job: allantools'
  // 0.9 s is one channel's oadev, without reading any file) and four (a whole IMU).
  int failures = 0;
  for (const int channels : {1, 4}) {
    const std::string path = "/tmp/fogrig_allan_bench_" + std::to_string(channels) + ".csv";
    {
      const auto t0 = Clock::now();
      std::ofstream out(path, std::ios::binary);
      std::string buf = "t_s";
      for (int c = 0; c < channels; ++c) buf += ",g" + std::to_string(c + 1);
      buf.push_back('\n');
      for (std::size_t i = 0; i < n; ++i) {
        append_number(buf, static_cast<double>(i) * 0.005, 3);
        for (int c = 0; c < channels; ++c) {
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
      std::printf("wrote %s (%zu rows × %d columns) in %.2f s\n", path.c_str(), n, channels + 1,
                  seconds_since(t0));
    }
    const Timing t_read = median_of(5, [&] { read_csv_file(path, CsvReadOptions{0, {"t_s"}}); });
    std::printf(
        "CSV read as the CLI reads it (t_s checked, not kept; %d threads): %.2f s wall (%.2f s CPU)\n",
        cores.concurrency(), t_read.wall, t_read.cpu);
    if (argc > 1) {
      const std::string cmd = std::string(argv[1]) + " analyze allan --input " + path +
                              " --rate-hz 200 --unit dph --json > /dev/null";
      int rc = 0;
      std::vector<double> wall, cpu;
      for (int i = 0; i < 5; ++i) {
        const double c0 = children_cpu_seconds();
        const auto t0 = Clock::now();
        rc |= std::system(cmd.c_str());
        wall.push_back(seconds_since(t0));
        cpu.push_back(children_cpu_seconds() - c0);
      }
      const double w = median(wall), c = median(cpu);
      std::printf(
          "`fogrig analyze allan --json` end to end, %d channel%s: %.2f s wall median of 5 (best %.2f; %.2f "
          "s "
          "CPU), rc %d  (allantools %.1f s for one channel's oadev alone: %.1fx; %.2f of the 0.9 s limit: "
          "%s)\n",
          channels, channels == 1 ? "" : "s", w, *std::min_element(wall.begin(), wall.end()), c, rc,
          kAllantoolsS, kAllantoolsS / w, w / kAllantoolsS,
          rc == 0 && w < kAllantoolsS ? "met" : (rc != 0 ? "FAILED (the command failed)" : "MISSED"));
      failures += rc != 0;
    } else if (channels == 1) {
      std::printf("(pass the fogrig binary to time `fogrig analyze allan` end to end)\n");
    }
    if (std::getenv("FOGRIG_KEEP_CSV") == nullptr)
      std::remove(path.c_str());  // keep them to profile the reader
  }
  return failures == 0 ? 0 : 1;
}
