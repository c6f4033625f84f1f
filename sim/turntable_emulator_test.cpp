// The turntable emulator on the wire: raw TCP bytes in, exact reply bytes out.
#include "sim/turntable_emulator.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <thread>

#include "sim/turntable_protocol.hpp"

namespace fogrig::sim {
namespace {

namespace asio = boost::asio;

TEST(TurntableEmulator, RawTcpLinesAndReplies) {
  asio::io_context io;
  auto work = asio::make_work_guard(io);
  double sim_t = 0;
  TurntableConfig cfg;
  cfg.port = 0;
  TurntableEmulator emu(io, cfg, 1, [&] { return sim_t; });
  emu.start();
  std::thread th([&] { io.run(); });
  asio::io_context cio;
  asio::ip::tcp::socket s(cio);
  s.connect({asio::ip::make_address("127.0.0.1"), emu.port()});
  // Two commands in one write, CRLF and bare LF, mixed case.
  const std::string out = "*IDN?\r\n:Mode? 1\n:mode 1,pos\r\n:dem:pos 1,400\r\n";
  asio::write(s, asio::buffer(out));
  std::string got;
  while (std::count(got.begin(), got.end(), '\n') < 4) {
    char buf[512];
    got.append(buf, s.read_some(asio::buffer(buf)));
  }
  EXPECT_EQ(got,
            "fogrig,ACUTROL-emulator,2-axis,1.0\r\nOff\r\nOK\r\nERR 4 position 400 deg is out of range "
            "[-360, 360]\r\n");
  emu.stop();
  work.reset();
  th.join();
}

TEST(TurntableEmulator, OwnerAdvancesTheModelAndReadsTruth) {
  asio::io_context io;
  double sim_t = 0;
  TurntableConfig cfg;
  cfg.wobble_arcsec = cfg.axis_nonorthogonality_arcsec = 0;
  cfg.level_error_arcsec = {0, 0};
  TurntableEmulator emu(io, cfg, 1, [&] { return sim_t; });
  EXPECT_EQ(emu.handle_line(":mode 1,rate"), "OK");
  EXPECT_EQ(emu.handle_line(":dem:rate 1,10"), "OK");
  const TurntableTruth a = emu.advance_to(10.0);
  EXPECT_NEAR(a.rate_dps[0], 10.0, 10 * 50e-6);
  EXPECT_NEAR(a.omega_T.z(), 10.0 * 3.14159265358979323846 / 180, 0.1745 * 50e-6);  // 5 ppm stability
  EXPECT_LT((a.R_L_T - core::rot_z(a.position_deg[0] * 3.14159265358979323846 / 180)).norm(), 1e-12);
  // Commands advance to the owner's clock; an earlier clock does not move it back.
  sim_t = 5;
  emu.handle_line("*stb?");
  EXPECT_NEAR(emu.truth().t_s, 10.0, 1e-3);
  emu.fault_axis(1, 3);
  EXPECT_EQ(emu.handle_line(":status? 1"), "fault,3");
  EXPECT_EQ(emu.handle_line("*stb?"), "65");
  EXPECT_EQ(emu.handle_line(":dem:rate 1,5").rfind("ERR 7 ", 0), 0u);
}

// `:read:pos:tag?` gives the reading and the model's time of it: the sim clock the command
// advanced the model to (1 ms steps), the IMU's clock on the virtual rig.
TEST(TurntableEmulator, TaggedPositionReadingIsOnTheSimClock) {
  asio::io_context io;
  double sim_t = 0;
  TurntableConfig cfg;
  cfg.position_noise_arcsec = 0;
  TurntableEmulator emu(io, cfg, 1, [&] { return sim_t; });
  EXPECT_EQ(emu.handle_line(":mode 1,rate"), "OK");
  EXPECT_EQ(emu.handle_line(":dem:rate 1,20"), "OK");
  sim_t = 12.0;
  const std::string r = emu.handle_line(":read:pos:tag? 1");
  const auto comma = r.find(',');
  ASSERT_NE(comma, std::string::npos) << r;
  const double deg = std::stod(r.substr(0, comma)), t = std::stod(r.substr(comma + 1));
  EXPECT_NEAR(t, 12.0, 1e-3);
  EXPECT_NEAR(t, emu.truth().t_s, 1e-6);
  // Wrapped like :read:pos?, the true angle at that time (0.36″ resolution).
  double w = std::fmod(emu.truth().position_deg[0], 360.0);
  if (w > 180) w -= 360;
  if (w <= -180) w += 360;
  EXPECT_NEAR(deg, w, 0.2 / 3600);
  EXPECT_EQ(emu.handle_line(":read:pos:tag? 3").rfind("ERR 3 ", 0), 0u);
  EXPECT_EQ(emu.handle_line(":read:pos:tag?").rfind("ERR 2 ", 0), 0u);
}

}  // namespace
}  // namespace fogrig::sim
