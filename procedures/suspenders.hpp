// The suspenders (SuspenderOptions, docs/procedures.md): conditions watched during waits and
// acquisitions that pause the run (the step is redone once they have cleared) or abort it.
//
// The decisions are pure functions of what was read (table status and interlock, chamber
// temperatures, link counters over a rig-time window); Suspenders reads the devices and the
// link on the run thread and applies them. A device that does not answer while it is checked
// is a step failure (StepFailed naming "turntable" or "chamber").
#pragma once

#include <cstdint>
#include <deque>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "daq/link_counters.hpp"
#include "procedures/engine.hpp"
#include "procedures/run_control.hpp"
#include "rig/turntable.hpp"

namespace fogrig::procedures::detail {

enum class SuspenderKind { stream, chamber, table, link };
// "stream", "chamber", "table", "link": the `kind` of the run's suspension events.
const char* to_string(SuspenderKind k);
// "pause", "abort".
const char* to_string(SuspendPolicy p);

// A suspender tripped: `what` is the event's text.
struct Suspended {
  SuspenderKind kind;
  std::string what;
  SuspendPolicy policy;
};

// An axis the plan uses reports a fault.
std::optional<Suspended> table_status_trip(int axis, const rig::TableAxisStatus& st, SuspendPolicy p);
// Its interlock is not closed.
std::optional<Suspended> table_interlock_trip(int axis, rig::TableInterlock il, SuspendPolicy p);
// |air − set point| > band_c (band_c ≤ 0: off).
std::optional<Suspended> chamber_band_trip(double air_c, double set_point_c, double band_c, SuspendPolicy p);

// One reading of the link counters at a rig-time sample.
struct LinkSnapshot {
  std::int64_t index;  // rig clock (sample index) of the reading
  std::int64_t frames, crc_errors, lost_samples;
};
// The counters the window watches, read at sample `index`.
LinkSnapshot link_snapshot(const daq::LinkCounters& counters, std::int64_t index);

// The link-error suspender's window: the fraction of the unit's frames lost over the last
// link_window_s of rig time (SuspenderOptions::link_errors for the rule).
class LinkErrorWindow {
 public:
  void clear() { window_.clear(); }
  // Adds a reading; the trip when the window's loss is above the limit.
  std::optional<Suspended> add(const LinkSnapshot& now, const SuspenderOptions& so, double rate_hz);

 private:
  std::deque<LinkSnapshot> window_;  // readings over the last window (oldest first)
};

// The probes of one run (run thread only): they read the options' devices and the IMU's link
// counters for the axes and the chamber state of `state`.
class Suspenders {
 public:
  Suspenders(const EngineOptions& opt, ImuRecorder& imu, const RunState& state)
      : opt_(opt), imu_(imu), state_(state) {}
  // A new run (or a resumed one) whose clock starts at `first_index`.
  void start(std::int64_t first_index);
  // The tripped condition of `kind` (not stream: its trip is the waits' own), or none.
  std::optional<Suspended> probe(SuspenderKind kind);
  // Every check_interval_s of rig time: the table and the link, and the chamber band when
  // `acquiring` (a set-point change between acquisitions is meant to leave the air far from the
  // set point). Throws the first Suspended.
  void check(bool acquiring);

 private:
  const EngineOptions& opt_;
  ImuRecorder& imu_;
  const RunState& state_;
  std::int64_t next_check_ = 0;  // sample index of the next check
  LinkErrorWindow link_;
};

}  // namespace fogrig::procedures::detail
