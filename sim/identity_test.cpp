// The emulated unit's identity (?ID, imu.serial / part_number / hardware_revision) and its
// power cycle (a new turn-on bias drawn with imu.bias_turn_on_sigma_dph), over the real pty
// through the real daq::FrameDecoder.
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
#include "sim/sim_config.hpp"
#include "sim/virtual_rig.hpp"

namespace fogrig::sim {
namespace {

using namespace std::chrono_literals;
using nlohmann::json;

std::string identity_error_of(const json& j) {
  try {
    parse_sim_config(j);
  } catch (const SimConfigError& e) {
    return e.what();
  }
  return "";
}

// A host on the pty: raw slave, the real decoder, identity and BIT replies collected.
class IdentityHost {
 public:
  explicit IdentityHost(const std::string& device) {
    fd_ = ::open(device.c_str(), O_RDWR | O_NOCTTY);
    if (fd_ < 0) throw std::runtime_error("open " + device);
    termios t{};
    ::tcgetattr(fd_, &t);
    ::cfmakeraw(&t);
    ::tcsetattr(fd_, TCSANOW, &t);
    dec_.set_identity_callback([this](const daq::IdentityReply& r) {
      ids.push_back(r);
      id_after_frame.push_back(frames.size());
    });
    dec_.set_bit_callback([this](const daq::BitReply& r) { bits.push_back(r); });
  }
  ~IdentityHost() { ::close(fd_); }
  void send(const std::string& line) {
    ASSERT_EQ(::write(fd_, line.data(), line.size()), static_cast<ssize_t>(line.size()));
  }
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
  std::vector<daq::IdentityReply> ids;
  std::vector<std::size_t> id_after_frame;
  std::vector<daq::BitReply> bits;

 private:
  int fd_ = -1;
  daq::FrameDecoder dec_;
};

TEST(Identity, ConfigDefaultsValidationAndRoundTrip) {
  const SimConfig d = parse_sim_config(json::object());
  EXPECT_EQ(d.imu.serial, "SIM-0001");
  EXPECT_EQ(d.imu.part_number, "FOG-S4-200");
  EXPECT_EQ(d.imu.hardware_revision, "A");
  EXPECT_EQ(d.imu.bias_turn_on_sigma_dph, 0.0);
  EXPECT_EQ(parse_sim_config({{"imu", {{"unit", "launch-vehicle"}}}}).imu.part_number, "FOG-LV6-800");
  const SimConfig c = parse_sim_config({{"imu",
                                         {{"serial", "SN-42"},
                                          {"part_number", "P.1_x"},
                                          {"hardware_revision", "C2"},
                                          {"bias_turn_on_sigma_dph", 0.3}}}});
  const SimConfig back = parse_sim_config(to_json(c));
  EXPECT_EQ(back.imu.serial, "SN-42");
  EXPECT_EQ(back.imu.part_number, "P.1_x");
  EXPECT_EQ(back.imu.hardware_revision, "C2");
  EXPECT_EQ(back.imu.bias_turn_on_sigma_dph, 0.3);
  EXPECT_EQ(parse_sim_config({{"imu", {{"serial", ""}}}}).imu.serial, "");  // a unit with no ?ID
  EXPECT_EQ(identity_error_of({{"imu", {{"serial", "SN-0000000001"}}}}).rfind("imu.serial: ", 0), 0u);  // 13
  EXPECT_EQ(identity_error_of({{"imu", {{"serial", "SN 1"}}}}).rfind("imu.serial: ", 0), 0u);
  EXPECT_EQ(identity_error_of({{"imu", {{"serial", "a/b"}}}}).rfind("imu.serial: ", 0), 0u);
  EXPECT_EQ(identity_error_of({{"imu", {{"serial", 7}}}}).rfind("imu.serial: must be a string", 0), 0u);
  EXPECT_EQ(identity_error_of({{"imu", {{"part_number", ""}}}}).rfind("imu.part_number: ", 0), 0u);
  EXPECT_EQ(
      identity_error_of({{"imu", {{"hardware_revision", "REV-A"}}}}).rfind("imu.hardware_revision: ", 0), 0u);
  EXPECT_EQ(
      identity_error_of({{"imu", {{"bias_turn_on_sigma_dph", -1}}}}).rfind("imu.bias_turn_on_sigma_dph: ", 0),
      0u);
}

// ?ID: one identity reply between two frames with the configured identity; the stream is not
// disturbed.
TEST(Identity, EmulatorAnswersIdBetweenFramesWithTheConfiguredIdentity) {
  SimConfig c = parse_sim_config(
      {{"imu", {{"serial", "FOG-000142"}, {"part_number", "IMU-4F"}, {"hardware_revision", "B"}}}});
  VirtualRigOptions o;
  o.free_ports = true;
  VirtualRig rig(c, o);
  rig.start(Speed::maximum());
  IdentityHost host(rig.imu().device());
  ASSERT_TRUE(host.read_until([&] { return host.frames.size() >= 100; }));
  host.send("?ID\r\n");
  ASSERT_TRUE(host.read_until(
      [&] { return !host.ids.empty() && host.frames.size() >= host.id_after_frame[0] + 50; }));
  EXPECT_EQ(host.ids[0].serial, "FOG-000142");
  EXPECT_EQ(host.ids[0].part_number, "IMU-4F");
  EXPECT_EQ(host.ids[0].hardware_revision, "B");
  EXPECT_EQ(host.ids[0].unit, daq::UnitType::space);
  EXPECT_EQ(host.ids[0].firmware, kImuFirmwareId);
  host.send("?id\n");  // case-insensitive
  ASSERT_TRUE(host.read_until([&] { return host.ids.size() >= 2; }));
  const auto st = host.stats();
  EXPECT_EQ(st.identity_replies, 2u);
  EXPECT_EQ(st.sync_losses + st.crc_errors + st.lost_samples + st.garbage_bytes + st.status_faults, 0u);
  EXPECT_EQ(rig.imu().stats().identity_replies, 2u);
  EXPECT_EQ(rig.state()["imu"]["serial"], "FOG-000142");
  rig.stop();
}

// A unit configured with no serial does not know ?ID: no reply, a command error.
TEST(Identity, UnitWithoutSerialDoesNotAnswer) {
  VirtualRigOptions o;
  o.free_ports = true;
  VirtualRig rig(parse_sim_config({{"imu", {{"serial", ""}}}}), o);
  rig.start(Speed::maximum());
  IdentityHost host(rig.imu().device());
  ASSERT_TRUE(host.read_until([&] { return host.frames.size() >= 100; }));
  host.send("?ID\r\n");
  ASSERT_TRUE(host.read_until([&] { return rig.imu().stats().command_errors >= 1; }));
  const std::size_t n = host.frames.size();
  ASSERT_TRUE(host.read_until([&] { return host.frames.size() >= n + 200; }));
  EXPECT_TRUE(host.ids.empty());
  EXPECT_EQ(host.stats().identity_replies, 0u);
  EXPECT_TRUE(host.frames.back().unit_status & daq::kUnitCommandLinkError);
  rig.stop();
}

// Power cycle: the stream pauses (the counter restarts after a gap), the BIT counter restarts,
// and every gyro reads a new turn-on bias. Noise and deterministic errors off: each frame reads
// exactly the Earth-rate projection + the turn-on bias, so the change is seen to the LSB.
TEST(Identity, PowerCycleDrawsANewTurnOnBias) {
  SimConfig c =
      parse_sim_config({{"imu", {{"noise", false}, {"errors", false}, {"bias_turn_on_sigma_dph", 2.0}}}});
  VirtualRigOptions o;
  o.free_ports = true;
  VirtualRig rig(c, o);
  const auto before_dph = rig.world().turn_on_bias_dph();
  for (double b : before_dph) EXPECT_LT(std::abs(b), 5 * 2.0);
  EXPECT_NE(before_dph[0], 0.0);
  rig.start(Speed::maximum());
  IdentityHost host(rig.imu().device());
  ASSERT_TRUE(host.read_until([&] { return host.frames.size() >= 200; }));
  host.send("?BIT\r\n");
  ASSERT_TRUE(host.read_until([&] { return host.bits.size() >= 1; }));
  const daq::FogFrame old_frame = host.frames.back();

  rig.control({{"op", "power_cycle"}, {"device", "imu"}});
  ASSERT_TRUE(host.read_until([&] { return rig.imu().power_cycles() >= 1; }));
  // The first frame after the cycle: the counter restarted from 0.
  std::size_t restart = 0;
  ASSERT_TRUE(host.read_until([&] {
    for (std::size_t i = 1; i < host.frames.size(); ++i)
      if (host.frames[i].counter == 0 && host.frames[i - 1].counter != 65535) restart = i;
    return restart > 0 && host.frames.size() >= restart + 100;
  }));
  const auto after_dph = rig.world().turn_on_bias_dph();
  EXPECT_EQ(rig.world().power_ups(), 1);
  EXPECT_EQ(rig.state()["imu"]["power_cycles"], 1);
  const daq::FogFrame new_frame = host.frames[restart + 50];
  for (int g = 0; g < 4; ++g) {
    SCOPED_TRACE(g + 1);
    const double change_dph = (new_frame.rate[g] - old_frame.rate[g]) * daq::kRateLsbDps * 3600.0;
    EXPECT_NEAR(change_dph, after_dph[g] - before_dph[g], 2 * daq::kRateLsbDps * 3600.0);
    EXPECT_GT(std::abs(after_dph[g] - before_dph[g]), 0.01);  // a new draw, not the same bias
  }
  // The BIT counter restarted with the unit.
  host.send("?BIT\r\n");
  ASSERT_TRUE(host.read_until([&] { return host.bits.size() >= 2; }));
  EXPECT_EQ(host.bits[0].counter, 1);
  EXPECT_EQ(host.bits[1].counter, 1);
  // The boot pause: the world ran 0.5 s (100 samples at 200 Hz) with nothing sent.
  EXPECT_GE(host.stats().lost_samples, 1u);
  rig.stop();

  // Sigma 0 (the default): no turn-on bias at all, before or after a cycle.
  World w(parse_sim_config(json::object()));
  w.power_up();
  for (double b : w.turn_on_bias_dph()) EXPECT_EQ(b, 0.0);
}

}  // namespace
}  // namespace fogrig::sim
