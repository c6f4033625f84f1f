// The ACUTROL driver against the turntable emulator over real TCP sockets and a real pty.
#include "rig/turntable_acutrol.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>

#include "rig/rig_error.hpp"
#include "sim/turntable_emulator.hpp"

namespace fogrig::rig {
namespace {

using namespace std::chrono_literals;

// The emulator on its own io_context thread, with a sim clock that runs `speed` × wall time.
class TableRig {
 public:
  explicit TableRig(double speed = 20.0, sim::TurntableConfig cfg = quiet())
      : t0_(std::chrono::steady_clock::now()),
        speed_(speed),
        emu_(io_, with_port0(cfg), 42, [this] { return now(); }) {
    emu_.start();
    thread_ = std::thread([this] { io_.run(); });
  }
  ~TableRig() {
    emu_.stop();
    work_.reset();
    io_.stop();
    thread_.join();
  }
  double now() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count() * speed_;
  }
  sim::TurntableEmulator& emu() { return emu_; }
  AcutrolOptions tcp(std::chrono::milliseconds timeout = 1000ms) const {
    AcutrolOptions o;
    o.endpoint.port = emu_.port();
    o.request_timeout = timeout;
    return o;
  }
  static sim::TurntableConfig quiet() {
    sim::TurntableConfig c;
    c.position_noise_arcsec = 0;
    return c;
  }

 private:
  static sim::TurntableConfig with_port0(sim::TurntableConfig c) {
    c.port = 0;
    return c;
  }
  boost::asio::io_context io_;
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type> work_ =
      boost::asio::make_work_guard(io_);
  std::chrono::steady_clock::time_point t0_;
  double speed_;
  sim::TurntableEmulator emu_;
  std::thread thread_;
};

WaitSettledOptions quick_settle() {
  WaitSettledOptions w;
  w.poll_interval = 5ms;
  w.wall_timeout = 10s;
  return w;
}

TEST(AcutrolTurntable, IdentifyLimitsAndPositionMoveSettles) {
  TableRig rig;
  AcutrolTurntable t(rig.tcp());
  EXPECT_EQ(t.identify(), "fogrig,ACUTROL-emulator,2-axis,1.0");
  t.set_rate_limit(TableMode::position, 1, 30);
  t.set_acc_limit(TableMode::position, 1, 60);
  t.set_mode(1, TableMode::position);
  EXPECT_EQ(t.mode(1), TableMode::position);
  t.move_to(1, 90);
  EXPECT_EQ(t.status(1).state, TableAxisState::moving);
  t.wait_settled(1, quick_settle());
  // Settled (3.6″ band, 0.5 s dwell) and quantised to 0.36″: within 1.8″.
  EXPECT_NEAR(t.position_deg(1), 90.0, 5e-4);
  const double truth = rig.emu().truth().position_deg[0];
  EXPECT_NEAR(truth, 90.0, 1e-3);
  t.move_and_settle(2, -30, quick_settle());
  EXPECT_NEAR(t.position_deg(2), -30.0, 5e-4);
  const auto j = t.status_json();
  EXPECT_EQ(j["link"]["connected"], true);
  EXPECT_EQ(j["axes"][1]["state"], "settled");
}

TEST(AcutrolTurntable, RateModeMeasuredRate) {
  TableRig rig;
  AcutrolTurntable t(rig.tcp());
  t.set_mode(1, TableMode::rate);
  t.set_rate(1, 15);
  t.wait_settled(1, quick_settle());
  EXPECT_NEAR(t.rate_dps(1), 15.0, 15 * 50e-6);
  // Measured over sim time from the true angle: the mean rate is within a few ppm.
  const auto a = rig.emu().advance_to(rig.now());
  std::this_thread::sleep_for(200ms);
  const auto b = rig.emu().advance_to(rig.now());
  const double measured = (b.position_deg[0] - a.position_deg[0]) / (b.t_s - a.t_s);
  EXPECT_NEAR(measured, 15.0, 15 * 20e-6);
  EXPECT_THROW(t.set_rate(1, 1000), DeviceError);
}

// A tagged reading carries the controller's clock: two readings in rate mode give the rate the
// table turned between them (the model's truth), however long the replies took in wall time.
TEST(AcutrolTurntable, TaggedPositionCarriesTheControllersClock) {
  TableRig rig;
  AcutrolTurntable t(rig.tcp());
  t.set_mode(1, TableMode::rate);
  t.set_rate(1, 7);
  t.wait_settled(1, quick_settle());
  const TaggedPosition a = t.position_tagged(1);
  std::this_thread::sleep_for(150ms);
  const TaggedPosition b = t.position_tagged(1);
  const double after = rig.emu().truth().t_s;
  EXPECT_GT(b.time_s, a.time_s + 1.0);  // 20× wall time
  EXPECT_LE(b.time_s, after + 1e-9) << "the tag is the model's time of the reading";
  double turned = b.position_deg - a.position_deg;
  turned += 360.0 * std::round((7.0 * (b.time_s - a.time_s) - turned) / 360.0);
  // Quantised to 0.36″ and the rate stable to 5 ppm (τ 1 s): the tagged rate is the table's.
  EXPECT_NEAR(turned / (b.time_s - a.time_s), 7.0, 7.0 * 50e-6 + 2 * 0.36 / 3600 / (b.time_s - a.time_s));
  EXPECT_NEAR(t.status_json()["axes"][0]["position_deg"].get<double>(), b.position_deg, 1e-12);
  EXPECT_THROW(t.position_tagged(9), DeviceError);  // no such axis: the device's ERR 3
}

TEST(AcutrolTurntable, OpenInterlockStopsAndRefusesMotion) {
  TableRig rig;
  AcutrolTurntable t(rig.tcp());
  t.set_mode(1, TableMode::rate);
  t.set_rate(1, 20);
  t.wait_settled(1, quick_settle());
  rig.emu().trip_interlock(1);
  EXPECT_EQ(t.interlock(1), TableInterlock::open);
  EXPECT_EQ(t.status_byte() & 0x40, 0x40);
  EXPECT_EQ(t.mode(1), TableMode::off);
  t.wait_settled(1, quick_settle());  // braked to rest
  EXPECT_NEAR(t.rate_dps(1), 0.0, 1e-4);
  try {
    t.set_mode(1, TableMode::position);
    FAIL() << "motion accepted with the interlock open";
  } catch (const DeviceError& e) {
    EXPECT_EQ(e.code(), 6);
    EXPECT_NE(std::string(e.what()).find("interlock open"), std::string::npos) << e.what();
  }
  t.close_interlock(1);
  t.set_mode(1, TableMode::position);
}

TEST(AcutrolTurntable, FaultMidMoveIsATypedError) {
  TableRig rig;
  AcutrolTurntable t(rig.tcp());
  t.set_mode(1, TableMode::position);
  t.set_rate_limit(TableMode::position, 1, 10);
  rig.emu().arm_fault(1, 17, 1.0);
  t.move_to(1, 180);
  try {
    t.wait_settled(1, quick_settle());
    FAIL() << "no fault";
  } catch (const DeviceError& e) {
    EXPECT_EQ(e.code(), 17);
  }
  EXPECT_EQ(t.interlock(1), TableInterlock::fault);
  EXPECT_EQ(t.status_byte() & 1, 1);
  const double stopped_at = rig.emu().truth().position_deg[0];
  EXPECT_GT(stopped_at, 1.0);
  EXPECT_LT(stopped_at, 179.0);
  EXPECT_THROW(t.move_to(1, 10), DeviceError);
  t.reset_interlock(1);
  t.close_interlock(1);
  EXPECT_EQ(t.status_byte(), 0);
}

TEST(AcutrolTurntable, MalformedCommandsGetErrAndChangeNothing) {
  TableRig rig;
  AcutrolTurntable t(rig.tcp());
  t.set_mode(1, TableMode::position);
  t.move_and_settle(1, 45, quick_settle());
  struct Case {
    const char* line;
    int code;
  };
  for (const Case& c : {Case{":frobnicate 1", 1}, Case{":dem:pos 1", 2}, Case{":dem:pos 1,abc", 2},
                        Case{":dem:pos 1,12x", 2}, Case{":dem:pos 9,10", 3}, Case{":dem:pos 1,1e6", 4},
                        Case{":mode 1,spin", 2}, Case{":lim:rate pos,1,-5", 4}, Case{":lim:acc fast,1,5", 2},
                        Case{":dem:rate 1,5", 5}, Case{":dem:pos 1,nan", 2}}) {
    try {
      t.command(c.line);
      ADD_FAILURE() << c.line << " accepted";
    } catch (const DeviceError& e) {
      EXPECT_EQ(e.code(), c.code) << c.line << ": " << e.what();
    }
  }
  EXPECT_THROW(t.command(std::string(400, 'x')), DeviceError);
  EXPECT_EQ(t.mode(1), TableMode::position);
  EXPECT_EQ(t.status(1).state, TableAxisState::settled);
  EXPECT_NEAR(t.position_deg(1), 45.0, 5e-4);
}

TEST(AcutrolTurntable, SlowRepliesTimeOutAndDroppedLinksAreLost) {
  TableRig rig;
  AcutrolTurntable t(rig.tcp(150ms));
  t.identify();
  rig.emu().set_reply_delay(1.0);
  const auto start = std::chrono::steady_clock::now();
  EXPECT_THROW(t.identify(), DeviceTimeout);
  EXPECT_LT(std::chrono::steady_clock::now() - start, 600ms);
  rig.emu().set_reply_delay(0);
  EXPECT_EQ(t.identify(), "fogrig,ACUTROL-emulator,2-axis,1.0");  // reconnects
  rig.emu().drop_connections();
  std::this_thread::sleep_for(50ms);
  EXPECT_THROW(t.identify(), DeviceLost);
  EXPECT_NO_THROW(t.identify());
  const auto j = t.status_json();
  EXPECT_EQ(j["link"]["timeouts"], 1);
  EXPECT_EQ(j["link"]["losses"], 1);
  rig.emu().stop();
  EXPECT_THROW(t.identify(), RigError);  // refused or lost: typed, and nothing hangs
}

TEST(AcutrolTurntable, OverAPty) {
  TableRig rig;
  AcutrolOptions o;
  o.endpoint.serial_path = rig.emu().serve_pty();
  AcutrolTurntable t(o);
  EXPECT_EQ(t.identify(), "fogrig,ACUTROL-emulator,2-axis,1.0");
  t.set_mode(2, TableMode::position);
  t.move_and_settle(2, 12.5, quick_settle());
  EXPECT_NEAR(t.position_deg(2), 12.5, 5e-4);
  EXPECT_THROW(t.command(":mode? 5"), DeviceError);
}

TEST(AcutrolTurntable, WaitSettledRigClockTimeout) {
  TableRig rig(1.0);
  AcutrolTurntable t(rig.tcp());
  t.set_mode(1, TableMode::position);
  t.set_rate_limit(TableMode::position, 1, 1);
  t.move_to(1, 100);
  WaitSettledOptions w = quick_settle();
  w.rig_time_s = [&] { return rig.now(); };
  w.rig_timeout_s = 0.2;
  const auto start = std::chrono::steady_clock::now();
  EXPECT_THROW(t.wait_settled(1, w), DeviceTimeout);
  EXPECT_LT(std::chrono::steady_clock::now() - start, 2s);
}

}  // namespace
}  // namespace fogrig::rig
