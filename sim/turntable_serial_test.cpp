// VirtualRig::endpoints() lists the turntable's serial pty ("turntable_serial"): the same
// controller as the TCP endpoint, driven here over the pty like an RS-232 port.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <chrono>
#include <string>

#include "sim/sim_config.hpp"
#include "sim/virtual_rig.hpp"

namespace fogrig::sim {
namespace {

using namespace std::chrono_literals;

std::string read_line(int fd, std::chrono::milliseconds timeout = 3s) {
  std::string line;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 50) <= 0) continue;
    char c = 0;
    if (::read(fd, &c, 1) != 1) continue;
    if (c == '\n') return line;
    if (c != '\r') line += c;
  }
  return "<timeout: " + line + ">";
}

TEST(TurntableSerial, EndpointIsAPtyServingTheSameController) {
  VirtualRigOptions o;
  o.free_ports = true;
  VirtualRig rig(parse_sim_config({{"imu", {{"noise", false}}}}), o);
  const auto e = rig.endpoints();
  ASSERT_TRUE(e.contains("turntable_serial")) << e.dump();
  const std::string dev = e["turntable_serial"]["device"].get<std::string>();
  EXPECT_TRUE(dev.starts_with("/dev/pts/")) << dev;
  EXPECT_NE(dev, e["imu"]["device"].get<std::string>());
  EXPECT_EQ(e["turntable_serial"]["baud"], 115200);

  const int fd = ::open(dev.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK);
  ASSERT_GE(fd, 0);
  termios t{};
  ::tcgetattr(fd, &t);
  ::cfmakeraw(&t);
  ::tcsetattr(fd, TCSANOW, &t);
  auto send = [fd](const std::string& s) {
    return ::write(fd, s.data(), s.size()) == static_cast<ssize_t>(s.size());
  };
  ASSERT_TRUE(send("*idn?\r\n"));
  EXPECT_FALSE(read_line(fd).empty());
  ASSERT_TRUE(send(":mode 1,rate\r\n"));
  EXPECT_EQ(read_line(fd), "OK");
  EXPECT_EQ(rig.turntable().handle_line(":mode? 1"), "Rate");  // one controller behind both ports
  ::close(fd);
}

}  // namespace
}  // namespace fogrig::sim
