// Integration tests of the emulated IMU over a real pty: the test opens the slave like a serial
// port (raw), decodes with the real daq::FrameDecoder and checks counters, CRCs, pacing,
// commands and the injected truth.
#include "sim/imu_emulator.hpp"

#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/resource.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <thread>

#include "core/units.hpp"
#include "daq/frame_decoder.hpp"
#include "sim/testing/rig_helpers.hpp"
#include "sim/virtual_rig.hpp"

namespace {

using namespace std::chrono_literals;
using fogrig::sim::parse_sim_config;
using fogrig::sim::Speed;
using fogrig::sim::VirtualRig;
using nlohmann::json;
namespace daq = fogrig::daq;
namespace units = fogrig::units;
using Clock = std::chrono::steady_clock;
using fogrig::sim::testing::free_ports;
const fogrig::sim::VirtualRigOptions kFreePorts = free_ports();

// The host side: the slave opened like a serial port, raw.
class Reader {
 public:
  explicit Reader(const std::string& device) {
    fd_ = ::open(device.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK);
    if (fd_ < 0) throw std::runtime_error("open " + device);
    termios t{};
    ::tcgetattr(fd_, &t);
    ::cfmakeraw(&t);
    ::tcsetattr(fd_, TCSANOW, &t);
  }
  ~Reader() { close(); }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  void send(const std::string& line) {
    ASSERT_EQ(::write(fd_, line.data(), line.size()), static_cast<ssize_t>(line.size()));
  }

  // The next `count` frames (fewer if `timeout` passes first); surplus decoded frames are kept
  // for the next call.
  std::vector<daq::FogFrame> frames(std::size_t count, std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (backlog_.size() < count && Clock::now() < deadline) read_once(backlog_, 20);
    const std::size_t n = std::min(count, backlog_.size());
    std::vector<daq::FogFrame> out(backlog_.begin(), backlog_.begin() + static_cast<std::ptrdiff_t>(n));
    backlog_.erase(backlog_.begin(), backlog_.begin() + static_cast<std::ptrdiff_t>(n));
    return out;
  }
  // Everything that arrives during `window` (plus any backlog).
  std::vector<daq::FogFrame> frames_during(std::chrono::milliseconds window) {
    std::vector<daq::FogFrame> out;
    out.swap(backlog_);
    const auto deadline = Clock::now() + window;
    while (Clock::now() < deadline) read_once(out, 5);
    return out;
  }
  const daq::DecoderStats& stats() const { return decoder_.stats(); }
  std::vector<std::uint8_t> raw;  // every byte read

 private:
  void read_once(std::vector<daq::FogFrame>& out, int timeout_ms) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return;
    std::uint8_t buf[8192];
    const ssize_t n = ::read(fd_, buf, sizeof buf);
    if (n <= 0) return;
    raw.insert(raw.end(), buf, buf + n);
    decoder_.feed(std::span<const std::uint8_t>(buf, static_cast<std::size_t>(n)), out);
  }
  int fd_ = -1;
  daq::FrameDecoder decoder_;
  std::vector<daq::FogFrame> backlog_;
};

void expect_consecutive(const std::vector<daq::FogFrame>& f) {
  for (std::size_t i = 1; i < f.size(); ++i) {
    ASSERT_EQ(static_cast<std::uint16_t>(f[i].counter - f[i - 1].counter), 1) << "frame " << i;
  }
}

double cpu_seconds() {
  rusage u{};
  ::getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

const double kBiasDph[4] = {3.0, -2.0, 1.0, -4.0};

// Known truth: level at azimuth 0, biases above, ARW only (no other error or noise term).
fogrig::sim::SimConfig truth_config() {
  json j = {{"imu", {{"errors", false}}}};
  for (int g = 0; g < 4; ++g) {
    j["imu"]["gyros"][g] = {{"arw_deg_rth", 0.005}, {"bias_instability_dph", 0.0}, {"rrw_dph_rth", 0.0}};
  }
  fogrig::sim::SimConfig c = parse_sim_config(j);
  for (int g = 0; g < 4; ++g) c.imu.gyros[g].error.bias_dph = kBiasDph[g];  // errors:false zeroed them
  return c;
}

}  // namespace

TEST(ImuEmulator, MaxSpeedStreamsConsecutiveCrcCheckedFramesWithTheInjectedTruth) {
  VirtualRig rig(truth_config(), kFreePorts);
  rig.start(Speed::maximum());
  Reader reader(rig.imu().device());
  const auto frames = reader.frames(2000, 10s);
  ASSERT_EQ(frames.size(), 2000u);
  EXPECT_EQ(reader.stats().crc_errors, 0u);
  EXPECT_EQ(reader.stats().sync_losses, 0u);
  EXPECT_EQ(reader.stats().garbage_bytes, 0u);  // the first byte read is a frame's first byte
  EXPECT_EQ(reader.stats().lost_samples, 0u);
  EXPECT_EQ(reader.stats().status_faults, 0u);
  expect_consecutive(frames);
  for (std::size_t i = 1; i < frames.size(); ++i) ASSERT_EQ(frames[i].time_us - frames[i - 1].time_us, 5000u);

  const auto& world = rig.world();
  const fogrig::core::Vec3 omega_P = fogrig::core::earth_rate_P_level(world.config().site_si(), 0.0);
  const double sigma = units::deg_rth_to_rad_rts(0.005) / std::sqrt(0.005);  // N/√T0 per sample
  const double n = static_cast<double>(frames.size());
  for (int g = 0; g < 4; ++g) {
    double sum = 0.0, sum2 = 0.0;
    for (const auto& f : frames) {
      const double r = daq::rate_counts_to_rads(f.rate[g]);
      sum += r;
      sum2 += r * r;
    }
    const double mean = sum / n;
    const double sd = std::sqrt((sum2 - n * mean * mean) / (n - 1.0));
    const double truth = world.axis(g + 1).dot(omega_P) + units::dph_to_rads(kBiasDph[g]);
    EXPECT_NEAR(mean, truth, 5.0 * sigma / std::sqrt(n)) << "gyro " << g + 1;  // 5 standard errors
    EXPECT_NEAR(sd / sigma, 1.0, 0.10) << "gyro " << g + 1;  // σ̂ has 1.6 % standard error here
  }
  // The unit starts warmed up in the closed chamber: ambient + its self-heating (3 °C).
  EXPECT_NEAR(daq::temp_counts_to_c(frames.back().temp[0]),
              world.config().chamber.ambient_c + 3.0 + world.config().imu.gyros[0].temp_offset_c, 1.0 / 256);
}

// `--speed max` must reach 100× real time (20 000 frames/s) in the release build; under a
// sanitizer's instrumentation (TSan measured 19 000–19 700 frames/s on 2 cores) only the
// stream's correctness is this test's, with a floor of 10× real time.
#if defined(__SANITIZE_THREAD__) || defined(__SANITIZE_ADDRESS__)
constexpr double kMinMaxSpeedFramesPerS = 2000.0;
#else
constexpr double kMinMaxSpeedFramesPerS = 20000.0;
#endif

TEST(ImuEmulator, MaxSpeedThroughput) {
  VirtualRig rig(parse_sim_config(json::object()), kFreePorts);  // full default noise model
  rig.start(Speed::maximum());
  Reader reader(rig.imu().device());
  reader.frames(500, 5s);  // warm up
  const auto t0 = Clock::now();
  const auto frames = reader.frames(40000, 20s);
  const double s = std::chrono::duration<double>(Clock::now() - t0).count();
  const double rate = static_cast<double>(frames.size()) / s;
  std::printf("max-speed throughput through the pty: %.0f frames/s (%.0f x real time at 200 Hz)\n", rate,
              rate / 200.0);
  ASSERT_EQ(frames.size(), 40000u);
  expect_consecutive(frames);
  EXPECT_EQ(reader.stats().lost_samples, 0u);
  EXPECT_GT(rate,
            kMinMaxSpeedFramesPerS);  // release: ≥ 100× real time, or `--speed max` is not worth its name
}

TEST(ImuEmulator, RealTimeAndFactorTenPacing) {
  for (double factor : {1.0, 10.0}) {
    VirtualRig rig(parse_sim_config(json::object()), kFreePorts);
    rig.start(Speed{false, factor});
    Reader reader(rig.imu().device());
    reader.frames_during(200ms);  // settle
    const auto n0 = rig.samples_emitted();
    const auto t0 = Clock::now();
    const auto frames = reader.frames_during(1000ms);
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    const double expected = 200.0 * factor * s;
    EXPECT_NEAR(static_cast<double>(frames.size()) / expected, 1.0, 0.08) << "speed " << factor;
    EXPECT_NEAR(static_cast<double>(rig.samples_emitted() - n0) / expected, 1.0, 0.08) << "speed " << factor;
    expect_consecutive(frames);
    EXPECT_EQ(rig.imu().stats().frames_dropped_overrun, 0u);
  }
}

TEST(ImuEmulator, MaxSpeedWithoutReaderNeitherRunsAheadNorSpins) {
  VirtualRig rig(parse_sim_config(json::object()), kFreePorts);
  rig.start(Speed::maximum());
  const double cpu0 = cpu_seconds();
  std::this_thread::sleep_for(400ms);
  EXPECT_EQ(rig.samples_emitted(), 0);
  EXPECT_LT(cpu_seconds() - cpu0, 0.05);  // idle, not 100 % of a core
  {
    Reader reader(rig.imu().device());
    ASSERT_EQ(reader.frames(300, 5s).size(), 300u);
  }
  std::this_thread::sleep_for(100ms);  // the emulator notices the reader left
  const auto paused_at = rig.samples_emitted();
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(rig.samples_emitted(), paused_at);
  // A new reader gets fresh frames from a frame boundary: no stale tail of the last reader.
  Reader again(rig.imu().device());
  const auto frames = again.frames(100, 5s);
  ASSERT_EQ(frames.size(), 100u);
  EXPECT_EQ(again.stats().garbage_bytes, 0u);
  EXPECT_GE(static_cast<std::int64_t>(frames.front().counter), 300);
  EXPECT_EQ(rig.imu().stats().reader_connects, 2u);
}

TEST(ImuEmulator, PacedLineDropsFramesWhileNobodyListens) {
  VirtualRig rig(parse_sim_config(json::object()), kFreePorts);
  rig.start(Speed{false, 10.0});
  std::this_thread::sleep_for(300ms);
  EXPECT_GT(rig.samples_emitted(), 400);  // the clock runs on
  EXPECT_GT(rig.imu().stats().frames_dropped_no_reader, 400u);
  Reader reader(rig.imu().device());
  const auto frames = reader.frames(50, 3s);
  ASSERT_EQ(frames.size(), 50u);
  EXPECT_EQ(reader.stats().garbage_bytes, 0u);
  EXPECT_GT(frames.front().counter, 400);  // nothing buffered from before the reader came
}

TEST(ImuEmulator, StreamAndDataRateCommands) {
  VirtualRig rig(parse_sim_config(json::parse(R"({"imu": {"start_streaming": false}})")), kFreePorts);
  rig.start(Speed::maximum());
  Reader reader(rig.imu().device());
  EXPECT_TRUE(reader.frames_during(200ms).empty());
  EXPECT_EQ(rig.samples_emitted(), 0);  // silent unit at max speed: the clock waits
  reader.send("=stream,1\r\n");
  auto f = reader.frames(100, 5s);
  ASSERT_EQ(f.size(), 100u);
  // =DR,50: each frame is the mean of 4 world samples; time tags 20 ms apart.
  reader.send("=DR,50\r\n");
  reader.frames_during(200ms);
  f = reader.frames(400, 5s);
  ASSERT_EQ(f.size(), 400u);
  expect_consecutive(f);
  for (std::size_t i = 1; i < f.size(); ++i) ASSERT_EQ(f[i].time_us - f[i - 1].time_us, 20000u);
  // The mean of 4 samples has half the white noise: σ = N/√(4·T0) (gyro 1: N = 0.005 °/√h; σ̂
  // from 400 frames has a 3.5 % standard error, its bias-instability part adds < 1 %).
  double sum = 0.0, sum2 = 0.0;
  for (const auto& fr : f) {
    const double r = daq::rate_counts_to_rads(fr.rate[0]);
    sum += r;
    sum2 += r * r;
  }
  const double sd = std::sqrt((sum2 - sum * sum / 400.0) / 399.0);
  EXPECT_NEAR(sd / (units::deg_rth_to_rad_rts(0.005) / std::sqrt(0.020)), 1.0, 0.15);
  // An invalid command flags the command link until the next valid one.
  reader.send("=DR,7\n");
  reader.frames_during(100ms);
  f = reader.frames(10, 5s);
  ASSERT_FALSE(f.empty());
  EXPECT_TRUE(f.back().unit_status & daq::kUnitCommandLinkError);
  reader.send("?BIT\n");
  reader.frames_during(100ms);
  f = reader.frames(10, 5s);
  ASSERT_FALSE(f.empty());
  EXPECT_FALSE(f.back().unit_status & daq::kUnitCommandLinkError);
  reader.send("=STREAM,0\n");
  reader.frames_during(200ms);
  const auto stopped_at = rig.samples_emitted();
  EXPECT_TRUE(reader.frames_during(200ms).empty());
  EXPECT_EQ(rig.samples_emitted(), stopped_at);
  const auto st = rig.imu().stats();
  EXPECT_EQ(st.commands, 4u);
  EXPECT_EQ(st.command_errors, 1u);
  EXPECT_FALSE(st.streaming);
  EXPECT_DOUBLE_EQ(st.output_rate_hz, 50.0);
}

TEST(ImuEmulator, RecordCapturesEveryByteWrittenToThePty) {
  const std::string path = std::string(FOGRIG_BINARY_DIR) + "/imu_emulator_test_capture.bin";
  std::remove(path.c_str());
  std::vector<std::uint8_t> seen;
  std::uint64_t written = 0;
  {
    VirtualRig rig(parse_sim_config(json::object()), free_ports(path));
    rig.start(Speed::maximum());
    Reader reader(rig.imu().device());
    ASSERT_EQ(reader.frames(1000, 5s).size(), 1000u);
    rig.stop();
    seen = reader.raw;
    const auto more = reader.frames_during(100ms);  // what was still in the pty
    seen = reader.raw;
    written = rig.imu().stats().bytes_written;
  }
  std::ifstream in(path, std::ios::binary);
  const std::vector<std::uint8_t> file((std::istreambuf_iterator<char>(in)),
                                       std::istreambuf_iterator<char>());
  EXPECT_EQ(file.size(), written);
  EXPECT_EQ(file, seen);
}

// Line noise (imu.line_noise / the control op fault imu line_noise): the same world seen
// through a clean and a noisy line differs in exactly the flipped bits, at the configured bit
// error rate; the same seed corrupts the same bits.
TEST(ImuEmulator, LineNoiseFlipsBitsAtTheConfiguredRateFromTheSeed) {
  constexpr double kBer = 1e-4;
  constexpr std::size_t kBytes = 44 * 20000;
  auto raw_of = [&](double ber, fogrig::sim::ImuEmulatorStats* st) {
    json j = {{"seed", 7u}};
    if (ber > 0) j["imu"]["line_noise"] = {{"ber", ber}};
    VirtualRig rig(parse_sim_config(j), kFreePorts);
    rig.start(Speed::maximum());
    Reader reader(rig.imu().device());
    const auto deadline = Clock::now() + 30s;
    while (reader.raw.size() < kBytes && Clock::now() < deadline) reader.frames(1000, 1s);
    if (st) *st = rig.imu().stats();
    return std::vector<std::uint8_t>(
        reader.raw.begin(),
        reader.raw.begin() + static_cast<std::ptrdiff_t>(std::min(kBytes, reader.raw.size())));
  };
  fogrig::sim::ImuEmulatorStats noisy_stats;
  const auto clean = raw_of(0.0, nullptr);
  const auto noisy = raw_of(kBer, &noisy_stats);
  const auto again = raw_of(kBer, nullptr);
  ASSERT_EQ(clean.size(), kBytes);
  ASSERT_EQ(noisy.size(), kBytes);
  EXPECT_EQ(noisy, again) << "the same seed flips the same bits";
  std::uint64_t flipped = 0;
  std::size_t frames_hit = 0;
  for (std::size_t f = 0; f < kBytes / 44; ++f) {
    int bits = 0;
    for (std::size_t i = f * 44; i < f * 44 + 44; ++i)
      bits += __builtin_popcount(static_cast<unsigned>(clean[i] ^ noisy[i]));
    flipped += static_cast<std::uint64_t>(bits);
    frames_hit += bits > 0;
  }
  // Poisson: 8·44·20000·1e-4 = 704 expected, σ ≈ 26.5.
  const double expected = 8.0 * kBytes * kBer;
  EXPECT_NEAR(static_cast<double>(flipped), expected, 5.0 * std::sqrt(expected));
  const double p_frame = 1.0 - std::pow(1.0 - kBer, 8.0 * 44);  // 3.46 %
  EXPECT_NEAR(static_cast<double>(frames_hit), p_frame * 20000, 5.0 * std::sqrt(p_frame * 20000));
  // The emulator counted at least those (it had queued more frames by then).
  EXPECT_GE(noisy_stats.line_bits_flipped, flipped);
  EXPECT_GE(noisy_stats.line_frames_hit, frames_hit);
  EXPECT_EQ(noisy_stats.line_bytes_dropped, 0u);
}

// Dropped bytes through the control op: the decoder loses exactly the frames the emulator hit
// (a frame short of a byte fails its CRC or its sync; the next one is found again), and `state`
// reports the counters.
TEST(ImuEmulator, LineNoiseDroppedBytesCostExactlyTheHitFramesAndResync) {
  VirtualRig rig(parse_sim_config(json{{"seed", 3u}}), kFreePorts);
  rig.start(Speed::maximum());
  Reader reader(rig.imu().device());
  ASSERT_EQ(reader.frames(500, 10s).size(), 500u);
  const json on =
      rig.control({{"op", "fault"}, {"device", "imu"}, {"kind", "line_noise"}, {"drop_byte_rate", 1e-3}});
  EXPECT_EQ(on["drop_byte_rate"], 1e-3);
  EXPECT_EQ(on["ber"], 0.0);
  ASSERT_GT(reader.frames(20000, 30s).size(), 18000u);
  rig.control({{"op", "fault"}, {"device", "imu"}, {"kind", "clear"}});
  // A clean tail: every noisy frame has reached the pty and been followed by a good one.
  ASSERT_EQ(reader.frames(3000, 10s).size(), 3000u);
  const auto st = rig.imu().stats();
  ASSERT_GT(st.line_frames_hit, 200u);  // ≈ 44·20000·1e-3 = 880
  EXPECT_EQ(reader.stats().lost_samples, st.line_frames_hit) << "one frame lost per hit frame";
  const double rate = static_cast<double>(st.line_bytes_dropped) / static_cast<double>(st.bytes_written);
  EXPECT_NEAR(rate, 1e-3, 2e-4);
  const json state = rig.control({{"op", "state"}});
  EXPECT_EQ(state["imu"]["line_noise"]["bytes_dropped"], st.line_bytes_dropped);
  EXPECT_EQ(state["imu"]["line_noise"]["frames_hit"], st.line_frames_hit);
  EXPECT_EQ(state["imu"]["line_noise"]["drop_byte_rate"], 0.0) << "clear ended it";
  // Refused requests name the field.
  EXPECT_THROW(rig.control({{"op", "fault"}, {"device", "imu"}, {"kind", "line_noise"}}),
               fogrig::sim::ControlError);
  EXPECT_THROW(rig.control({{"op", "fault"}, {"device", "imu"}, {"kind", "line_noise"}, {"ber", 0.9}}),
               fogrig::sim::ControlError);
}
