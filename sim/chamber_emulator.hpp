// The thermal chamber's controller on the wire: a Modbus TCP server (libmodbus) with the Watlow F4
// register subset of architecture.md, backed by a ChamberModel advanced by the owner's sim clock.
// Register map, scaling and exceptions: docs/protocols/chamber.md.
//
// Threads: one server thread (started by the constructor, joined by the destructor) serves any
// number of clients with select(). Every public method is thread-safe; the model sits behind
// one mutex, and each Modbus request first advances it to sim_time_s().
// Errors: the constructor throws std::runtime_error when it cannot bind the port (the message
// names the address); bad requests become Modbus exception replies, never exceptions here.
#pragma once

#include <atomic>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "sim/chamber_model.hpp"
#include "sim/sim_config.hpp"

namespace fogrig::sim {

// What the world reads per sim instant (thermal drift of docs/methods/conventions.md).
struct ChamberThermalState {
  double t_s = 0;                    // the model's time
  double air_c = 0;                  // chamber air
  double imu_temp_c = 0;             // IMU internal temperature T
  double imu_temp_rate_c_per_s = 0;  // its rate dT/dt
};

// Fault injection (for the sim control endpoint).
enum class ChamberCommFault {
  none,
  no_reply,    // requests are read and dropped: clients time out
  disconnect,  // every connection is closed, and new ones are closed on accept
};

class ChamberEmulator {
 public:
  // Binds 127.0.0.1:config.port (0 = a free port, see port()). sim_time_s is called from the
  // server thread and from advance_to() callers; it must be thread-safe and non-decreasing.
  ChamberEmulator(const ChamberConfig& config, std::function<double()> sim_time_s);
  ChamberEmulator(const ChamberModelParams& params, int port, std::function<double()> sim_time_s);
  ~ChamberEmulator();
  ChamberEmulator(const ChamberEmulator&) = delete;
  ChamberEmulator& operator=(const ChamberEmulator&) = delete;

  int port() const { return port_; }

  // Advances the model to t_s (if later than its time) and returns its state there. A t_s
  // earlier than the model's time (a Modbus request already advanced it) returns the state at
  // the model's time: the error is ≤ |dT/dt|·Δt, e.g. 0.004 °C for 1 s at 0.25 °C/min.
  ChamberThermalState advance_to(double t_s);

  // Runs fn on the model under the lock (control endpoint, tests). fn must not block.
  void with_model(const std::function<void(ChamberModel&)>& fn);

  void set_comm_fault(ChamberCommFault f);
  ChamberCommFault comm_fault() const { return static_cast<ChamberCommFault>(fault_.load()); }
  // Wall-clock delay before each reply (slow replies); 0 = none.
  void set_reply_delay_s(double s);
  double reply_delay_s() const { return reply_delay_s_.load(); }
  // Closes every client connection once (clients reconnect; a power cycle, a dropped link).
  void drop_connections();

  // Requests answered (normal replies + exception replies), for tests and status.
  long requests_served() const { return served_.load(); }

 private:
  void serve();
  void handle(int fd, const std::uint8_t* req, int len);
  void close_clients();

  std::mutex mutex_;  // guards model_
  ChamberModel model_;
  std::function<double()> sim_time_s_;
  int listen_fd_ = -1;
  int wake_pipe_[2] = {-1, -1};
  int port_ = 0;
  void* ctx_ = nullptr;       // modbus_t* (server thread only)
  void* map_ = nullptr;       // modbus_mapping_t* (server thread only)
  std::vector<int> clients_;  // server thread only
  std::atomic<bool> stop_{false};
  std::atomic<int> fault_{0};
  std::atomic<bool> drop_{false};
  std::atomic<double> reply_delay_s_{0.0};
  std::atomic<long> served_{0};
  std::thread thread_;
};

}  // namespace fogrig::sim
