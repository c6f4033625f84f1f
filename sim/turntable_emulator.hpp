// The emulated turntable controller: a TurntableModel behind the ACUTROL-style ASCII protocol
// (sim/turntable_protocol.hpp) on TCP (Boost.Asio, one strand for all sessions) and optionally
// on a pty (serial). Lines end "\r\n" (a bare "\n" is accepted); replies end "\r\n".
//
// Clock: sim_time_s() is the owner's world clock (s). Before every command the model is
// advanced to it; the owner may also advance it (advance_to) per IMU sample and read the true
// geometry the world needs. The model is guarded by a mutex: every public call is thread-safe.
// Lifetime: the io_context must outlive the emulator; call stop() (or destroy) before it ends.
// Fault hooks (for the sim control endpoint): trip an interlock, fault an axis now or mid-move,
// delay every reply by a wall-clock time, drop every connection.
#pragma once

// clang-format off
#include <utility>  // before Asio: Boost 1.74 awaitable.hpp uses std::exchange
// clang-format on
#include <array>
#include <atomic>
#include <boost/asio.hpp>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "core/frames.hpp"
#include "sim/sim_config.hpp"
#include "sim/turntable_model.hpp"

namespace fogrig::sim {

struct TurntableTruth {
  double t_s = 0;  // the model's time
  core::Mat3 R_L_T = core::Mat3::Identity();
  core::Vec3 omega_T = core::Vec3::Zero();  // rad/s, T relative to L, in T axes
  std::array<double, 3> position_deg{};     // true, unwrapped
  std::array<double, 3> rate_dps{};
};

class TurntableEmulator {
 public:
  TurntableEmulator(boost::asio::io_context& io, const TurntableConfig& config, std::uint64_t seed,
                    std::function<double()> sim_time_s, TurntableModelOptions options = {});
  ~TurntableEmulator();
  TurntableEmulator(const TurntableEmulator&) = delete;
  TurntableEmulator& operator=(const TurntableEmulator&) = delete;

  // Binds host:config.port (0 = a free port) and starts accepting. Throws boost::system::system_error.
  void start(const std::string& host = "127.0.0.1");
  // Also serves the protocol on a new pty; returns its slave path (open it as a serial port).
  std::string serve_pty();
  // Closes the listener, every connection and the pty.
  void stop();
  unsigned short port() const { return port_; }

  // One command line → one reply (no line ends), at the current sim time. Thread-safe.
  std::string handle_line(const std::string& line);

  // Advances the model to t (s; never back) and returns the truth there. Thread-safe.
  TurntableTruth advance_to(double t_s);
  TurntableTruth truth() const;
  // Runs f(model) under the lock (for the owner's inspection / fault injection).
  template <class F>
  auto with_model(F&& f) {
    std::lock_guard lock(mu_);
    return f(model_);
  }

  // Fault hooks.
  void trip_interlock(int axis);
  void fault_axis(int axis, int code);
  void arm_fault(int axis, int code, double delay_s);  // delay_s of sim time into the next move
  void set_reply_delay(double wall_s);                 // 0 = none
  double reply_delay() const { return reply_delay_s_.load(); }
  void drop_connections();
  void disarm_faults();
  // The cable: pulled → every connection is closed, new ones are closed on accept, and the
  // serial line swallows commands unanswered; plugged in again → normal service.
  void set_cable_connected(bool connected);
  bool cable_connected() const { return cable_.load(); }
  // Power cycle: the controller's power-on state (TurntableModel::power_cycle) and every
  // connection dropped.
  void power_cycle();

 private:
  class Session;
  class PtyServer;
  void accept();
  TurntableTruth truth_locked() const;

  boost::asio::io_context& io_;
  boost::asio::strand<boost::asio::io_context::executor_type> strand_;
  boost::asio::ip::tcp::acceptor acceptor_;
  std::function<double()> sim_time_s_;
  mutable std::mutex mu_;
  TurntableModel model_;
  unsigned short port_ = 0;
  int wanted_port_;
  std::atomic<double> reply_delay_s_{0.0};
  std::atomic<bool> serving_{false};
  std::atomic<bool> cable_{true};
  std::vector<std::weak_ptr<Session>> sessions_;  // on the strand
  std::shared_ptr<PtyServer> pty_;
  friend class Session;
};

}  // namespace fogrig::sim
