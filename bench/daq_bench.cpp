// DAQ benchmark: FrameDecoder throughput on one core, on a clean stream and on a torture stream
// (garbage, corruption, truncation, fake syncs), against the stated limit and against the
// CRC-only floor (computing the frame CRCs of the same bytes and nothing else); and the same
// clean figure for the launch-vehicle unit's 42-byte frames (800 Hz: the limit is 4× the rate).
//
//   daq_bench [--frames N] [--chunk BYTES] [--reps R]   (default 1 M frames, 4096-byte reads, best of 5)
//
// Load matters: under other work the figures drop by 2× and more, the CRC-only floor with them
// (session 4's 7.5 M frames/s against 12.6 M before was load, not the driver-table decoder:
// built side by side and run interleaved, pinned to one core at load 1.2–1.5, the decoder
// before the LV unit (6388713) gives 23.5 M and this one 21.1 M frames/s, 0.47 and 0.46 of their
// floors; daq/README.md). Each figure is the best of R repetitions, the output
// prints the load average, `taskset -c 1 daq_bench` pins one core; compare the ratio to the
// CRC-only floor of the same run rather than figures across runs.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "daq/crc32.hpp"
#include "daq/frame_decoder.hpp"
#include "daq/testing/synthetic_stream.hpp"

using namespace fogrig::daq;
using fogrig::daq::testing::make_synthetic_stream;
using fogrig::daq::testing::SyntheticStreamOptions;
using Clock = std::chrono::steady_clock;

namespace {

constexpr double kLimitFps = 1e6;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

struct Figure {
  double fps = 0;
  double mbps = 0;
  std::uint64_t frames = 0;
};

Figure decode(const std::vector<std::uint8_t>& bytes, std::size_t chunk, int reps) {
  Figure best;
  for (int r = 0; r < reps; ++r) {
    FrameDecoder d;
    std::uint64_t sink = 0;
    const auto t0 = Clock::now();
    for (std::size_t p = 0; p < bytes.size(); p += chunk) {
      const std::size_t n = std::min(chunk, bytes.size() - p);
      d.feed(std::span(bytes).subspan(p, n), [&sink](const FogFrame& f) { sink += f.counter; });
    }
    const double s = seconds_since(t0);
    if (sink == 42) std::puts("");  // keep the work observable
    const double fps = static_cast<double>(d.stats().frames) / s;
    if (fps > best.fps) best = {fps, static_cast<double>(bytes.size()) / s / 1e6, d.stats().frames};
  }
  return best;
}

double crc_floor_fps(const std::vector<std::uint8_t>& bytes, int reps) {
  double best = 0;
  const std::size_t frames = bytes.size() / kFogFrameSize;
  for (int r = 0; r < reps; ++r) {
    std::uint32_t acc = 0;
    const auto t0 = Clock::now();
    for (std::size_t i = 0; i < frames; ++i)
      acc ^= crc32_mpeg2(std::span(bytes).subspan(i * kFogFrameSize, 40));
    const double s = seconds_since(t0);
    if (acc == 42) std::puts("");
    best = std::max(best, static_cast<double>(frames) / s);
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  int frames = 1'000'000;
  std::size_t chunk = 4096;
  int reps = 5;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (std::strcmp(argv[i], "--frames") == 0)
      frames = std::atoi(argv[i + 1]);
    else if (std::strcmp(argv[i], "--chunk") == 0)
      chunk = static_cast<std::size_t>(std::atoll(argv[i + 1]));
    else if (std::strcmp(argv[i], "--reps") == 0)
      reps = std::atoi(argv[i + 1]);
  }
  if (frames < 1 || chunk < 1 || reps < 1) {
    std::fprintf(stderr, "usage: daq_bench [--frames N>=1] [--chunk BYTES>=1] [--reps R>=1]\n");
    return 2;
  }
  SyntheticStreamOptions clean{.seed = 1, .frames = frames};
  SyntheticStreamOptions torture = clean;
  torture.garbage_prob = 0.03;
  torture.drop_prob = 0.03;
  torture.corrupt_payload_prob = 0.03;
  torture.corrupt_sync_prob = 0.02;
  torture.truncate_prob = 0.02;
  torture.fake_sync_prob = 0.2;
  const auto c = make_synthetic_stream(clean);
  const auto t = make_synthetic_stream(torture);
  const Figure fc = decode(c.bytes, chunk, reps);
  const Figure ft = decode(t.bytes, chunk, reps);
  const double floor = crc_floor_fps(c.bytes, reps);
  SyntheticStreamOptions lv_clean = clean;
  lv_clean.unit = UnitType::launch_vehicle;
  lv_clean.period_us = 1250;
  const auto lv = make_synthetic_stream(lv_clean);
  const Figure fl = decode(lv.bytes, chunk, reps);
  std::string load = "?";
  if (std::ifstream la("/proc/loadavg"); la) la >> load;
  std::printf("daq_bench: %d frames, %zu-byte reads, best of %d, one core; load average %s\n", frames, chunk,
              reps, load.c_str());
  std::printf(
      "decode clean   : %10.3g frames/s  %7.1f MB/s  ratio to limit %.1f  ratio to CRC-only floor %.2f\n",
      fc.fps, fc.mbps, fc.fps / kLimitFps, fc.fps / floor);
  std::printf("decode torture : %10.3g frames/s  %7.1f MB/s  ratio to limit %.1f  (%llu frames kept)\n",
              ft.fps, ft.mbps, ft.fps / kLimitFps, static_cast<unsigned long long>(ft.frames));
  std::printf(
      "decode LV clean: %10.3g frames/s  %7.1f MB/s  ratio to limit %.1f  (42-byte frames, auto-detect)\n",
      fl.fps, fl.mbps, fl.fps / kLimitFps);
  std::printf("CRC-only floor : %10.3g frames/s\n", floor);
  std::printf("limit          : %10.3g frames/s (10 h at 200 Hz replays in < 8 s)\n", kLimitFps);
  return fc.fps >= kLimitFps && ft.fps >= kLimitFps && fl.fps >= kLimitFps ? 0 : 1;
}
