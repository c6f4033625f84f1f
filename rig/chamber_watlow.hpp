// WatlowChamber: the Chamber over Modbus TCP (libmodbus), registers of docs/protocols/chamber.md.
//
// Connects lazily on the first call and again on the first call after a loss. Each request has
// response_timeout_s. A timeout closes the connection too (a late reply must not be taken for
// the next request's), so the call after a DeviceTimeout reconnects. A Modbus exception reply
// is a DeviceError (code = the Modbus exception code) and the connection stays.
// Thread-safe: one mutex serialises the requests.
#pragma once

#include <mutex>
#include <string>

#include "rig/chamber.hpp"

namespace fogrig::rig {

struct WatlowOptions {
  std::string host = "127.0.0.1";
  int port = 1502;
  int unit_id = 1;
  double response_timeout_s = 1.0;
};

class WatlowChamber final : public Chamber {
 public:
  explicit WatlowChamber(WatlowOptions options);
  ~WatlowChamber() override;
  WatlowChamber(const WatlowChamber&) = delete;
  WatlowChamber& operator=(const WatlowChamber&) = delete;

  double air_temperature_c() override;
  double set_point_c() override;
  void set_set_point_c(double c) override;
  void start_ramp(double target_c, double rate_c_per_min) override;
  void pause_profile() override;
  void resume_profile() override;
  void terminate_profile() override;
  ChamberProfileState profile_state() override;
  ChamberLimits limits() override;
  void set_limits(const ChamberLimits& l) override;
  nlohmann::json status() const override;

  // Heat / cool power in % (registers 103 / 107).
  double heat_power_pct();
  double cool_power_pct();

 private:
  int read(int reg);             // caller holds mutex_
  void write(int reg, int raw);  // caller holds mutex_
  void write_many(int reg, const int* raw, int n);
  void connect();  // caller holds mutex_
  void disconnect();
  [[noreturn]] void fail(const std::string& request);  // maps errno to the typed error

  WatlowOptions opt_;
  std::string device_;
  mutable std::mutex mutex_;
  void* ctx_ = nullptr;  // modbus_t*, null when not connected
  // Link statistics and last values (under mutex_).
  long requests_ = 0, errors_ = 0, timeouts_ = 0, lost_ = 0, connects_ = 0;
  std::string last_error_;
  double last_air_c_ = 0, last_sp_c_ = 0;
  int last_state_ = -1;
  bool have_air_ = false, have_sp_ = false;
};

}  // namespace fogrig::rig
