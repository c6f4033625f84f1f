// The procedure engine's view of one IMU stream: record it into a run and use its sample
// counter as the rig clock (so a plan runs the same in real time on hardware and at maximum
// speed on the virtual rig). Implemented by StreamRecorder over daq + storage.
#pragma once

#include <chrono>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "daq/link_counters.hpp"

namespace fogrig::procedures {

// A sample of the rig clock: the run's index of a received sample and the unit's time tag of it
// (µs as on the wire, wrapping at 2³²: the rig's common clock, which a tagged table reading
// counts too, rig::TaggedPosition).
struct ClockPoint {
  std::int64_t index = -1;
  std::uint32_t time_us = 0;
};

class ImuRecorder {
 public:
  virtual ~ImuRecorder() = default;
  // Starts recording into `run` as stream 0; the run's sample indices start at `first_index`
  // (0 for a new run; after the last stored sample for a resumed one) with the first sample
  // received after this call (lost samples keep their index slots).
  virtual void start_recording(std::int64_t run, std::int64_t first_index) = 0;
  // Stops recording and waits until every recorded sample is committed. Rethrows a storage
  // error of the recording (storage::StorageError).
  virtual void stop_recording() = 0;
  // Index of the last sample received in the current recording; -1 before the first.
  virtual std::int64_t last_index() const = 0;
  // Waits until last_index() >= index; false when `timeout` (wall time) passes with no new
  // sample at all — the stream is lost — or the recorder was stopped.
  virtual bool wait_for_index(std::int64_t index, std::chrono::milliseconds stall_timeout) = 0;
  virtual double rate_hz() const = 0;
  // The last received sample of the current recording and its time tag (the two read together),
  // or none before the first sample or for a stream without time tags: the engine maps a table
  // reading's time onto the run's sample clock with it.
  virtual std::optional<ClockPoint> last_clock_point() const { return std::nullopt; }
  // The link's counters (the engine's link-error suspender watches frames, crc_errors and
  // lost_samples), or none for a stream without a link (the suspender is off then).
  virtual std::optional<daq::LinkCounters> link_counters() const { return std::nullopt; }
  // The unit's temperature (mean of its temperature channels in the last sample received,
  // °C), or none when the stream carries no temperature or no sample came yet. The chamber's
  // wait_temp steps with source "imu" wait on it.
  virtual std::optional<double> temperature_c() const { return std::nullopt; }

  // Several units (a daemon with a `units` list): their names, the first the primary; empty
  // for a recorder of one unnamed unit. The plan parameter `unit` (Engine) names one of them.
  virtual std::vector<std::string> units() const { return {}; }
  // Makes unit `name` the recording's stream 0 and the rig clock ("" = the primary) for the
  // recordings that follow; the other units are recorded beside it as streams 1.. . Called by
  // the engine between runs only. Throws std::invalid_argument naming the known units.
  virtual void select_unit(const std::string& name) {
    if (!name.empty()) throw std::invalid_argument("this rig has one IMU unit (no unit '" + name + "')");
  }
  // The data rate of unit `name` ("" = the primary), for expanding a plan on it.
  virtual double unit_rate_hz(const std::string& /*name*/) const { return rate_hz(); }
};

}  // namespace fogrig::procedures
