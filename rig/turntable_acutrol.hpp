// Turntable driver for an ACUTROL-style ASCII controller (architecture.md "Turntable"), over
// TCP or a serial port (rig/line_client.hpp). Every call is one request/reply with
// request_timeout; `ERR <code> <text>` → DeviceError(code, text); a reply that is not what the
// command returns → DeviceError code -1. Calls are serialised by a mutex (thread-safe).
#pragma once

#include <array>
#include <chrono>
#include <mutex>
#include <string>

#include "rig/line_client.hpp"
#include "rig/turntable.hpp"

namespace fogrig::rig {

struct AcutrolOptions {
  LineEndpoint endpoint;
  std::chrono::milliseconds request_timeout{1000};
};

class AcutrolTurntable : public Turntable {
 public:
  explicit AcutrolTurntable(AcutrolOptions options);

  std::string identify() override;
  void set_mode(int axis, TableMode mode) override;
  TableMode mode(int axis) override;
  void set_rate_limit(TableMode mode, int axis, double rate_dps) override;
  void set_acc_limit(TableMode mode, int axis, double acc_dps2) override;
  void move_to(int axis, double position_deg) override;
  void set_rate(int axis, double rate_dps) override;
  double position_deg(int axis) override;
  TaggedPosition position_tagged(int axis) override;  // `:read:pos:tag? <axis>` → "<deg>,<t_s>"
  double rate_dps(int axis) override;
  TableAxisStatus status(int axis) override;
  TableInterlock interlock(int axis) override;
  void open_interlock(int axis) override;
  void close_interlock(int axis) override;
  void reset_interlock(int axis) override;
  int status_byte() override;
  nlohmann::json status_json() const override;

  // One raw command → its reply (ERR replies throw DeviceError). For tools and tests.
  std::string command(const std::string& line);

 private:
  void command_ok(const std::string& line);
  double command_number(const std::string& line);

  AcutrolOptions opt_;
  mutable std::mutex mu_;
  LineClient link_;
  std::string idn_;
  std::array<double, 3> last_pos_deg_{};
  std::array<TableAxisStatus, 3> last_status_{};
  std::string last_device_error_;
};

}  // namespace fogrig::rig
