// The emulated current source of the Helmholtz coil: a CoilModel behind SCPI on a raw TCP socket
// (docs/protocols/coil.md), on an io_context of the owner's (Boost.Asio, one strand for every
// session, so commands run one at a time in arrival order). Lines end "\n" (a "\r" before it is
// dropped); each line that holds a query gets one reply line ending "\n"; a line of set
// commands gets none, as on a real instrument (hence the drivers' "…;*OPC?").
//
// Clock: sim_time_s() is the owner's world clock; the model is advanced to it before every
// command and by advance_to() (the world's pre-sample hook). Thread-safe: a mutex guards the model.
// Fault hooks (the sim's control endpoint): a reply delay (a source that hangs), the cable (pulled:
// connections are closed and new ones closed on accept), dropping every connection.
// Lifetime: the io_context must outlive the emulator; call stop() (or destroy) before it ends.
#pragma once

// clang-format off
#include <utility>  // before Asio: Boost 1.74 awaitable.hpp uses std::exchange
// clang-format on
#include <atomic>
#include <boost/asio.hpp>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "sim/coil_model.hpp"
#include "sim/sim_config.hpp"

namespace fogrig::sim {

// What the world needs of the coil at a moment.
struct CoilTruth {
  double current_a = 0.0;
  core::Vec3 field_L_tesla = core::Vec3::Zero();
};

class CoilEmulator {
 public:
  CoilEmulator(boost::asio::io_context& io, const CoilConfig& config, std::function<double()> sim_time_s);
  ~CoilEmulator();
  CoilEmulator(const CoilEmulator&) = delete;
  CoilEmulator& operator=(const CoilEmulator&) = delete;

  // Binds host:config.port (0 = a free port) and starts accepting. Throws boost::system::system_error.
  void start(const std::string& host = "127.0.0.1");
  void stop();  // closes the listener and every connection
  unsigned short port() const { return port_; }

  // One line → its reply (no line end; "" = none), at the current sim time.
  std::string handle_line(const std::string& line);
  // Advances the model to t (s; never back) and returns its state there.
  CoilTruth advance_to(double t_s);
  CoilTruth truth() const;
  // The model's state for the control endpoint's "state": {current_a, set_point_a, output}.
  nlohmann::json state() const;
  std::uint64_t requests_served() const { return requests_.load(); }

  // Fault hooks.
  void set_reply_delay(double wall_s);  // 0 = none
  double reply_delay() const { return reply_delay_s_.load(); }
  void set_cable_connected(bool connected);
  bool cable_connected() const { return cable_.load(); }
  void drop_connections();
  void power_cycle();  // the source's power-on state (output off, set point 0), connections dropped

 private:
  class Session;
  void accept();
  std::string too_long();  // a line beyond the input buffer (error −112)

  boost::asio::io_context& io_;
  boost::asio::strand<boost::asio::io_context::executor_type> strand_;
  boost::asio::ip::tcp::acceptor acceptor_;
  std::function<double()> sim_time_s_;
  mutable std::mutex mu_;
  CoilModel model_;
  int wanted_port_;
  unsigned short port_ = 0;
  std::atomic<double> reply_delay_s_{0.0};
  std::atomic<bool> serving_{false};
  std::atomic<bool> cable_{true};
  std::atomic<std::uint64_t> requests_{0};
  std::vector<std::weak_ptr<Session>> sessions_;  // on the strand
  friend class Session;
};

}  // namespace fogrig::sim
