// The launch-vehicle unit in the virtual rig (imu.unit "launch-vehicle"): config keys, the
// world's accelerometers (gravity in the body frame from the fixture attitude, bias, white
// noise) and the emulator streaming LV frames over a real pty, decoded by the real
// daq::FrameDecoder.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "core/units.hpp"
#include "daq/frame_decoder.hpp"
#include "sim/control_server.hpp"
#include "sim/sim_config.hpp"
#include "sim/virtual_rig.hpp"
#include "sim/world.hpp"

namespace fogrig::sim {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;

std::string lv_error_of(const json& j) {
  try {
    parse_sim_config(j);
  } catch (const SimConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(LvUnit, ConfigSelectsTheUnitAndNamesBadKeys) {
  const SimConfig space = parse_sim_config(json::object());
  EXPECT_EQ(space.imu.unit, daq::UnitType::space);
  EXPECT_EQ(to_json(space)["imu"]["unit"], "space");
  EXPECT_EQ(to_json(space)["imu"]["type"], "space4");
  EXPECT_EQ(space.imu.rate_hz, 200.0);
  const SimConfig lv = parse_sim_config({{"imu", {{"unit", "launch-vehicle"}}}});
  EXPECT_TRUE(lv.imu.launch_vehicle());
  EXPECT_EQ(to_json(lv)["imu"]["type"], "lv6");
  EXPECT_EQ(lv.imu.rate_hz, 800.0);  // the unit's nominal rate
  EXPECT_EQ(lv.imu.accels[0].bias_ug, 50.0);
  EXPECT_EQ(parse_sim_config({{"imu", {{"unit", "launch-vehicle"}, {"rate_hz", 400}}}}).imu.rate_hz, 400.0);
  EXPECT_EQ(parse_sim_config({{"imu", {{"type", "lv6"}}}}).imu.unit, daq::UnitType::launch_vehicle);
  // The resolved config parses back to itself.
  EXPECT_EQ(to_json(parse_sim_config(to_json(lv))), to_json(lv));

  EXPECT_EQ(lv_error_of({{"imu", {{"unit", "rocket"}}}}).rfind("imu.unit:", 0), 0u)
      << lv_error_of({{"imu", {{"unit", "rocket"}}}});
  EXPECT_EQ(lv_error_of({{"imu", {{"unit", "space"}, {"type", "lv6"}}}}).rfind("imu.type:", 0), 0u);
  EXPECT_EQ(lv_error_of({{"imu", {{"accels", json::array({json::object(), json::object()})}}}})
                .rfind("imu.accels:", 0),
            0u);
  EXPECT_EQ(
      lv_error_of({{"imu", {{"accels", json::array({json::object(), {{"bias_mg", 1}}, json::object()})}}}}),
      "imu.accels[1].bias_mg: unknown key");
  const SimConfig quiet =
      parse_sim_config({{"imu", {{"unit", "launch-vehicle"}, {"noise", false}, {"errors", false}}}});
  EXPECT_EQ(quiet.imu.accels[2].noise_ug_rthz, 0.0);
  EXPECT_EQ(quiet.imu.accels[2].bias_ug, 0.0);
}

TEST(LvUnit, AccelerometersReadGravityInTheBodyFrame) {
  World w(parse_sim_config({{"imu", {{"unit", "launch-vehicle"}, {"noise", false}, {"errors", false}}}}));
  const double g = normal_gravity_mps2(w.config().site_si());
  EXPECT_NEAR(g, 9.8110, 0.001);  // 50.05° N, 150 m
  const double lsb = daq::kAccelLsbMps2;
  WorldSample s = w.step();
  EXPECT_EQ(s.frame.unit, daq::UnitType::launch_vehicle);
  EXPECT_TRUE(s.frame.healthy());
  EXPECT_EQ(s.frame.time_us, 0u);
  EXPECT_EQ(daq::accel_counts_to_mps2(s.frame.rate[3]), 0.0);
  EXPECT_EQ(daq::accel_counts_to_mps2(s.frame.rate[4]), 0.0);
  EXPECT_NEAR(daq::accel_counts_to_mps2(s.frame.rate[5]), g, lsb / 2);  // level, Z_P up
  // The gyros are the space unit's gyros 1..3 (Earth-rate projections, to the LSB).
  for (int k = 0; k < 3; ++k) EXPECT_EQ(s.frame.rate[k], daq::rate_rads_to_counts(s.true_rads[k]));
  // Tilted: f_P = R_L_Pᵀ · (0, 0, g).
  const core::Mat3 R = core::Mat3(Eigen::AngleAxisd(0.3, core::Vec3(1, 2, 3).normalized()));
  w.set_attitude(R);
  s = w.step();
  const core::Vec3 f = R.transpose() * core::Vec3(0, 0, g);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(daq::accel_counts_to_mps2(s.frame.rate[3 + a]), f[a], lsb / 2) << a;
  EXPECT_EQ(s.frame.time_us, 1250u);
}

// Over the pty: LV frames at 800 Hz, consecutive; the mean of each accelerometer is the gravity
// component of the fixture attitude + its bias; the noise is density·√rate.
TEST(LvUnit, EmulatorStreamsLvFramesOverThePty) {
  SimConfig c = parse_sim_config({{"imu", {{"unit", "launch-vehicle"}}}});
  VirtualRigOptions o;
  o.free_ports = true;
  VirtualRig rig(c, o);
  rig.control({{"op", "mount"}, {"setup", "X"}});
  rig.start(Speed::maximum());
  const int fd = ::open(rig.imu().device().c_str(), O_RDWR | O_NOCTTY);
  ASSERT_GE(fd, 0);
  termios t{};
  ::tcgetattr(fd, &t);
  ::cfmakeraw(&t);
  ::tcsetattr(fd, TCSANOW, &t);
  daq::FrameDecoder dec(daq::DecoderOptions{.unit = daq::UnitType::launch_vehicle});
  std::vector<daq::FogFrame> frames;
  std::array<std::uint8_t, 4096> buf{};
  const auto deadline = std::chrono::steady_clock::now() + 10s;
  while (frames.size() < 4000 && std::chrono::steady_clock::now() < deadline) {
    const ssize_t n = ::read(fd, buf.data(), buf.size());
    if (n > 0) dec.feed(std::span<const std::uint8_t>(buf.data(), static_cast<std::size_t>(n)), frames);
  }
  ::close(fd);
  const core::Mat3 R = rig.world().state().R_L_P;
  rig.stop();
  ASSERT_GE(frames.size(), 4000u);
  frames.resize(4000);
  EXPECT_EQ(dec.stats().crc_errors + dec.stats().sync_losses + dec.stats().lost_samples, 0u);
  EXPECT_EQ(dec.stats().status_faults, 0u);
  for (std::size_t i = 1; i < frames.size(); ++i) {
    ASSERT_EQ(static_cast<std::uint16_t>(frames[i].counter - frames[i - 1].counter), 1);
    ASSERT_EQ(frames[i].time_us - frames[i - 1].time_us, 1250u);
  }
  const double g = normal_gravity_mps2(c.site_si());
  const core::Vec3 f = R.transpose() * core::Vec3(0, 0, g);
  EXPECT_GT(std::abs(f[0]), 0.99 * g);  // the X face: X_P up
  const double n = static_cast<double>(frames.size());
  for (int a = 0; a < 3; ++a) {
    double sum = 0, sum2 = 0;
    for (const auto& fr : frames) {
      const double v = daq::accel_counts_to_mps2(fr.rate[3 + a]);
      sum += v;
      sum2 += v * v;
    }
    const double mean = sum / n, sd = std::sqrt((sum2 - n * mean * mean) / (n - 1));
    const double sigma =
        c.imu.accels[static_cast<std::size_t>(a)].noise_ug_rthz * 9.80665e-6 * std::sqrt(800.0);
    const double bias = c.imu.accels[static_cast<std::size_t>(a)].bias_ug * 9.80665e-6;
    EXPECT_NEAR(mean, f[a] + bias, 5 * sigma / std::sqrt(n)) << "accel " << a + 1;
    EXPECT_NEAR(sd / sigma, 1.0, 0.1) << "accel " << a + 1;
  }
}

// A host on the pty: raw slave, the real decoder, BIT replies collected.
class BitHost {
 public:
  explicit BitHost(const std::string& device, daq::DecoderOptions o = {}) : dec_(o) {
    fd_ = ::open(device.c_str(), O_RDWR | O_NOCTTY);
    if (fd_ < 0) throw std::runtime_error("open " + device);
    termios t{};
    ::tcgetattr(fd_, &t);
    ::cfmakeraw(&t);
    ::tcsetattr(fd_, TCSANOW, &t);
    dec_.set_bit_callback([this](const daq::BitReply& r) {
      bits.push_back(r);
      bit_after_frame.push_back(frames.size());
    });
  }
  ~BitHost() { ::close(fd_); }
  void send(const std::string& line) {
    ASSERT_EQ(::write(fd_, line.data(), line.size()), static_cast<ssize_t>(line.size()));
  }
  // Reads until pred() or the timeout.
  template <typename Pred>
  bool read_until(Pred pred, std::chrono::milliseconds timeout = 10s) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    std::array<std::uint8_t, 4096> buf{};
    while (!pred()) {
      if (std::chrono::steady_clock::now() > deadline) return false;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 50) <= 0) continue;
      const ssize_t n = ::read(fd_, buf.data(), buf.size());
      if (n > 0) dec_.feed(std::span<const std::uint8_t>(buf.data(), static_cast<std::size_t>(n)), frames);
    }
    return true;
  }
  const daq::DecoderStats& stats() const { return dec_.stats(); }
  std::vector<daq::FogFrame> frames;
  std::vector<daq::BitReply> bits;
  std::vector<std::size_t> bit_after_frame;

 private:
  int fd_ = -1;
  daq::FrameDecoder dec_;
};

// ?BIT: one BIT reply between two frames, with the configured failure; the control endpoint
// changes what the next BIT reports; the stream is not disturbed (no sync loss, no lost sample).
TEST(Bit, EmulatorRepliesBetweenFramesWithTheInjectedFailure) {
  SimConfig c = parse_sim_config({{"imu", {{"bit_fail_sensors", {2}}}}});
  VirtualRigOptions o;
  o.free_ports = true;
  VirtualRig rig(c, o);
  rig.start(Speed::maximum());
  BitHost host(rig.imu().device());
  ASSERT_TRUE(host.read_until([&] { return host.frames.size() >= 100; }));
  host.send("?BIT\r\n");
  ASSERT_TRUE(host.read_until(
      [&] { return !host.bits.empty() && host.frames.size() >= host.bit_after_frame[0] + 50; }));
  EXPECT_EQ(host.bits[0].unit, daq::UnitType::space);
  EXPECT_EQ(host.bits[0].failed, 0x0002);
  EXPECT_EQ(host.bits[0].firmware, kImuFirmwareId);
  EXPECT_EQ(host.bits[0].counter, 1);
  EXPECT_NEAR(daq::temp_counts_to_c(host.bits[0].temp[0]), host.frames.back().temp[0] / 256.0, 0.5);
  rig.control({{"op", "fault"}, {"device", "imu"}, {"kind", "clear"}});
  host.send("?BIT\r\n");
  ASSERT_TRUE(host.read_until([&] { return host.bits.size() >= 2; }));
  EXPECT_TRUE(host.bits[1].passed());
  EXPECT_EQ(host.bits[1].counter, 2);
  rig.control(
      {{"op", "fault"}, {"device", "imu"}, {"kind", "bit_failure"}, {"sensors", {1, 4}}, {"unit", true}});
  host.send("?BIT\r\n");
  ASSERT_TRUE(host.read_until([&] { return host.bits.size() >= 3; }));
  EXPECT_EQ(host.bits[2].failed, 0x8009);
  EXPECT_THROW(rig.control({{"op", "fault"}, {"device", "imu"}, {"kind", "bit_failure"}, {"sensors", {5}}}),
               ControlError);
  const auto st = host.stats();
  EXPECT_EQ(st.bit_replies, 3u);
  EXPECT_EQ(st.sync_losses + st.crc_errors + st.lost_samples + st.garbage_bytes, 0u);
  EXPECT_EQ(rig.imu().stats().bit_replies, 3u);
  rig.stop();
}

TEST(Bit, LvUnitRepliesEvenWithStreamingOff) {
  SimConfig c = parse_sim_config(
      {{"imu", {{"unit", "launch-vehicle"}, {"start_streaming", false}, {"bit_fail_sensors", {6}}}}});
  VirtualRigOptions o;
  o.free_ports = true;
  VirtualRig rig(c, o);
  rig.start(Speed::maximum());
  BitHost host(rig.imu().device());
  std::this_thread::sleep_for(100ms);
  host.send("?BIT\r\n");
  ASSERT_TRUE(host.read_until([&] { return !host.bits.empty(); }));
  EXPECT_EQ(host.bits[0].unit, daq::UnitType::launch_vehicle);
  EXPECT_EQ(host.bits[0].failed, 1u << 5);  // accelerometer 3
  EXPECT_EQ(host.bits[0].describe().substr(0, 13), "BIT FAIL: a3 ");
  EXPECT_TRUE(host.frames.empty());
  EXPECT_EQ(parse_sim_config(to_json(c)).imu.bit_fail_sensors, std::vector<int>{6});
  EXPECT_EQ(lv_error_of({{"imu", {{"bit_fail_sensors", {5}}}}}).rfind("imu.bit_fail_sensors[0]:", 0), 0u);
  rig.stop();
}

}  // namespace
}  // namespace fogrig::sim
