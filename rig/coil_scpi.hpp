// The Helmholtz coil's current source over SCPI on a raw TCP socket (docs/protocols/coil.md),
// through rig::LineClient. A set command is sent as "<command>;*OPC?" (the source answers 1 when
// it has executed it) and followed by SYST:ERR?: an error in the queue is a DeviceError with the
// SCPI code and text; a query's reply that is not a number where one is due is DeviceError code
// −1. Calls are serialised by a mutex (thread-safe).
#pragma once

#include <chrono>
#include <mutex>
#include <string>

#include "rig/coil.hpp"
#include "rig/line_client.hpp"

namespace fogrig::rig {

struct ScpiCoilOptions {
  LineEndpoint endpoint;
  std::chrono::milliseconds request_timeout{1000};
};

class ScpiCoilSupply : public CoilSupply {
 public:
  explicit ScpiCoilSupply(ScpiCoilOptions options);

  std::string identify() override;
  void set_current_a(double a) override;
  double set_point_a() override;
  double max_current_a() override;
  void set_output(bool on) override;
  bool output() override;
  double measured_current_a() override;
  nlohmann::json status_json() const override;

  // One raw line → its reply (no error check). For tools and tests.
  std::string command(const std::string& line);

 private:
  std::string query(const std::string& line);  // a reply is due
  double query_number(const std::string& line);
  void set(const std::string& line);  // "<line>;*OPC?" then SYST:ERR?

  ScpiCoilOptions opt_;
  mutable std::mutex mu_;
  LineClient link_;
  std::string idn_;
  std::string last_device_error_;
  double last_set_point_a_ = 0.0;
  double last_measured_a_ = 0.0;
  bool last_output_ = false;
};

}  // namespace fogrig::rig
