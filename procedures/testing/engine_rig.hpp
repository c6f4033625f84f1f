// Test helper (procedures_tests only): the emulated turntable, chamber and coil source on one rig clock —
// a clock-only IMU whose sample counter is the emulators' sim clock, advancing `per_ms` samples
// per wall millisecond, with the chamber model's IMU temperature — and the real drivers
// (rig::AcutrolTurntable, rig::WatlowChamber, rig::ScpiCoilSupply) talking to them over TCP.
#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>

#include "procedures/imu_recorder.hpp"
#include "rig/chamber_watlow.hpp"
#include "rig/coil_scpi.hpp"
#include "rig/turntable_acutrol.hpp"
#include "sim/chamber_emulator.hpp"
#include "sim/coil_emulator.hpp"
#include "sim/turntable_emulator.hpp"

namespace fogrig::procedures::test {

using nlohmann::json;
using namespace std::chrono_literals;

class SimClockImu : public ImuRecorder {
 public:
  explicit SimClockImu(int per_ms) : per_ms_(per_ms) {
    thread_ = std::thread([this] {
      while (!quit_) {
        std::this_thread::sleep_for(1ms);
        double t = 0;
        {
          std::lock_guard lk(mu_);
          if (!stalled_) {
            world_ += per_ms_;
            frames_ += per_ms_;
            if (lose_every_ > 0)  // one frame in lose_every_ is lost as the real decoder counts it
              for (loss_acc_ += per_ms_; loss_acc_ >= lose_every_; loss_acc_ -= lose_every_) {
                --frames_;
                ++crc_errors_;
                ++sync_losses_;
                ++lost_samples_;
              }
          }
          t = static_cast<double>(world_) / 200.0;
        }
        {
          // Outside mu_ (the emulators call sim_time_s()), under tick_mu_: once on_tick() has
          // returned, no call of the previous function is still running (~Rig then frees it).
          std::lock_guard tk(tick_mu_);
          if (on_tick_) on_tick_(t);
        }
        cv_.notify_all();
      }
    });
  }
  ~SimClockImu() override {
    quit_ = true;
    thread_.join();
  }
  void start_recording(std::int64_t, std::int64_t first_index) override {
    std::lock_guard lk(mu_);
    recording_ = true;
    base_ = world_ + 1;
    first_ = first_index;
  }
  void stop_recording() override {
    std::lock_guard lk(mu_);
    recording_ = false;
  }
  std::int64_t last_index() const override {
    std::lock_guard lk(mu_);
    return recording_ ? world_ - base_ + first_ : first_ - 1;
  }
  bool wait_for_index(std::int64_t index, std::chrono::milliseconds timeout) override {
    std::unique_lock lk(mu_);
    return cv_.wait_for(lk, timeout, [&] { return recording_ && world_ - base_ + first_ >= index; });
  }
  double rate_hz() const override { return 200.0; }
  // The time tag of the last sample: the sim clock the emulators run on (t = world / 200 s).
  std::optional<ClockPoint> last_clock_point() const override {
    std::lock_guard lk(mu_);
    if (!recording_ || world_ < base_) return std::nullopt;
    return ClockPoint{world_ - base_ + first_, static_cast<std::uint32_t>((world_ * 5000) & 0xFFFFFFFF)};
  }
  std::optional<daq::LinkCounters> link_counters() const override {
    std::lock_guard lk(mu_);
    daq::LinkCounters c;
    c.frames = static_cast<std::uint64_t>(frames_);
    c.crc_errors = static_cast<std::uint64_t>(crc_errors_);
    c.sync_losses = static_cast<std::uint64_t>(sync_losses_);
    c.lost_samples = static_cast<std::uint64_t>(lost_samples_);
    return c;
  }
  std::optional<double> temperature_c() const override {
    std::lock_guard ck(chamber_mu_);
    if (chamber_ == nullptr) return std::nullopt;
    return chamber_->advance_to(sim_time_s()).imu_temp_c;
  }
  double sim_time_s() const {
    std::lock_guard lk(mu_);
    return static_cast<double>(world_) / 200.0;
  }
  void stall(bool s) {
    std::lock_guard lk(mu_);
    stalled_ = s;
  }
  void add_crc_errors(std::int64_t n) {
    std::lock_guard lk(mu_);
    crc_errors_ += n;
  }
  // From now on one frame in `n` (0 = none) is lost on the line: it does not arrive (frames)
  // and is a CRC error, a sync loss and a counter gap, as daq::FrameDecoder counts a corrupted frame.
  void lose_one_frame_in(std::int64_t n) {
    std::lock_guard lk(mu_);
    lose_every_ = n;
    loss_acc_ = 0;
  }
  // The chamber whose model gives temperature_c(); once attach() returns, the previous one is
  // no longer used.
  void attach(sim::ChamberEmulator* c) {
    std::lock_guard ck(chamber_mu_);
    chamber_ = c;
  }
  // Called on the clock thread with the sim time after every advance (set before recording);
  // once on_tick() returns, the previous function is no longer called.
  void on_tick(std::function<void(double)> f) {
    std::lock_guard tk(tick_mu_);
    on_tick_ = std::move(f);
  }

 private:
  int per_ms_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::int64_t world_ = 0, base_ = 0, first_ = 0, frames_ = 0, crc_errors_ = 0;
  std::int64_t sync_losses_ = 0, lost_samples_ = 0, lose_every_ = 0, loss_acc_ = 0;
  bool recording_ = false, stalled_ = false;
  mutable std::mutex chamber_mu_;  // guards chamber_ and holds it while it is used
  sim::ChamberEmulator* chamber_ = nullptr;
  std::mutex tick_mu_;  // guards on_tick_ and holds it during each call
  std::function<void(double)> on_tick_;
  std::atomic<bool> quit_{false};
  std::thread thread_;
};

// The emulated table and chamber on the IMU's clock, and the daemon's drivers talking to them.
struct Rig {
  explicit Rig(int per_ms, sim::ChamberConfig cc = {}) : imu(per_ms) {
    sim::TurntableConfig tc;
    tc.port = 0;
    sim::TurntableModelOptions mo;
    mo.step_s = 2e-3;
    table = std::make_unique<sim::TurntableEmulator>(
        io, tc, 7, [this] { return imu.sim_time_s(); }, mo);
    table->start();
    sim::CoilConfig co;
    co.port = 0;
    coil_emu = std::make_unique<sim::CoilEmulator>(io, co, [this] { return imu.sim_time_s(); });
    coil_emu->start();
    // As the virtual rig does: the table's and coil's models follow the clock (a long idle
    // stretch is not integrated at the next command).
    imu.on_tick([t = table.get(), c = coil_emu.get()](double s) {
      t->advance_to(s);
      c->advance_to(s);
    });
    io_thread = std::thread([this] { io.run(); });
    cc.port = 0;
    chamber_emu = std::make_unique<sim::ChamberEmulator>(cc, [this] { return imu.sim_time_s(); });
    imu.attach(chamber_emu.get());
    rig::AcutrolOptions ao;
    ao.endpoint.port = table->port();
    turntable = std::make_unique<rig::AcutrolTurntable>(ao);
    rig::WatlowOptions wo;
    wo.port = chamber_emu->port();
    chamber = std::make_unique<rig::WatlowChamber>(wo);
    rig::ScpiCoilOptions so;
    so.endpoint.port = coil_emu->port();
    so.request_timeout = 500ms;
    coil = std::make_unique<rig::ScpiCoilSupply>(so);
  }
  ~Rig() {
    imu.on_tick(nullptr);
    imu.attach(nullptr);
    coil.reset();
    chamber.reset();
    turntable.reset();
    chamber_emu.reset();
    coil_emu->stop();
    table->stop();
    work.reset();
    io.stop();
    io_thread.join();
  }
  rig::WatlowChamber operator_chamber() const {
    rig::WatlowOptions wo;
    wo.port = chamber_emu->port();
    return rig::WatlowChamber(wo);
  }

  SimClockImu imu;
  boost::asio::io_context io;
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type> work =
      boost::asio::make_work_guard(io);
  std::unique_ptr<sim::TurntableEmulator> table;
  std::thread io_thread;
  std::unique_ptr<sim::ChamberEmulator> chamber_emu;
  std::unique_ptr<sim::CoilEmulator> coil_emu;
  std::unique_ptr<rig::AcutrolTurntable> turntable;
  std::unique_ptr<rig::WatlowChamber> chamber;
  std::unique_ptr<rig::ScpiCoilSupply> coil;
};

}  // namespace fogrig::procedures::test
