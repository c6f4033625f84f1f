// The daemon's turntable interface (procedure engine side). Implementations: AcutrolTurntable
// (rig/turntable_acutrol.hpp, ASCII over TCP or serial); tests may fake it.
// Axes are 1-based (1 = outer azimuth about the local vertical, 2 = inner tilt). Angles in
// degrees, rates °/s, accelerations °/s² (the device's units, named by suffix).
// Errors: every call may throw a rig::RigError (rig/rig_error.hpp): DeviceError for a refused
// command or an axis fault (code and text of the device), DeviceTimeout, DeviceLost.
// Thread-safety: implementations serialise calls; one caller at a time is the normal use.
#pragma once

#include <chrono>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

namespace fogrig::rig {

enum class TableMode { off, position, rate };
enum class TableInterlock { closed, open, fault };
enum class TableAxisState { moving, settled, fault };

struct TableAxisStatus {
  TableAxisState state = TableAxisState::settled;
  int fault_code = 0;
};

struct WaitSettledOptions {
  std::chrono::milliseconds poll_interval{50};  // wall time between :status? polls
  std::chrono::milliseconds wall_timeout{60000};
  // Optional rig clock (e.g. the IMU sample clock, s) and a timeout on it: the wait fails when
  // rig_time_s() − its value at the start exceeds rig_timeout_s (whichever timeout comes first).
  std::function<double()> rig_time_s;
  double rig_timeout_s = 0;
};

// A position reading with the controller's time of it (s, the rig's common clock: on the
// virtual rig the IMU sample clock, t = n·T0, which the IMU frames' time tags count).
struct TaggedPosition {
  double position_deg = 0;  // wrapped to (−180, 180]
  double time_s = 0;
};

class Turntable {
 public:
  virtual ~Turntable() = default;

  virtual std::string identify() = 0;
  virtual void set_mode(int axis, TableMode mode) = 0;
  virtual TableMode mode(int axis) = 0;
  virtual void set_rate_limit(TableMode mode, int axis, double rate_dps) = 0;
  virtual void set_acc_limit(TableMode mode, int axis, double acc_dps2) = 0;
  // Position mode: absolute target (returns at once; see wait_settled).
  virtual void move_to(int axis, double position_deg) = 0;
  // Rate mode: rate demand.
  virtual void set_rate(int axis, double rate_dps) = 0;
  virtual double position_deg(int axis) = 0;
  // The position and the time the controller read it: the rate ladder's measured angle needs
  // both ends of a segment on the IMU's clock (a reading's wall time says nothing at --speed max).
  virtual TaggedPosition position_tagged(int axis) = 0;
  virtual double rate_dps(int axis) = 0;
  virtual TableAxisStatus status(int axis) = 0;
  virtual TableInterlock interlock(int axis) = 0;
  virtual void open_interlock(int axis) = 0;
  virtual void close_interlock(int axis) = 0;
  virtual void reset_interlock(int axis) = 0;
  virtual int status_byte() = 0;  // bit 0 any axis fault, bit 6 interlock open
  // Link health and last known device state for GET /api/v1/rig (never throws).
  virtual nlohmann::json status_json() const = 0;

  // Polls status(axis) until settled. An axis fault throws DeviceError (code = fault code);
  // a timeout (wall or rig clock) throws DeviceTimeout naming the axis and the wait.
  void wait_settled(int axis, const WaitSettledOptions& options = {});
  // Convenience: set position mode if needed, move_to, wait_settled.
  void move_and_settle(int axis, double position_deg, const WaitSettledOptions& options = {});
};

}  // namespace fogrig::rig
