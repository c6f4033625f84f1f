// StreamRecorder: the ImuRecorder over a real stream. It receives every sample of a unit (from
// the daq acquisition, on the link's strand), and while a run records, renumbers it to the run
// (index 0 = first sample after start_recording) and pushes it to the storage SampleWriter.
// push() blocks when the writer's queue is full: back-pressure reaches the serial link, so at
// maximum speed on the virtual rig nothing is dropped. Thread-safe.
//
// Unit type: with follow_unit_type() the layout follows the type the line carries (the
// acquisition's on_unit, before its first sample): the driver table's layout of that type
// (daq::stream_layout_json) at the configured rate, or at the type's nominal rate when that is 0.
// A type change after samples of the recording were stored fails the recording (a stream holds
// one layout); between recordings the next recording takes the new layout.
//
// MultiStreamRecorder: the ImuRecorder of a daemon with several units. Each unit has its own
// StreamRecorder; a recording records every unit into the same run, the selected unit (the
// primary unless the plan names one) as stream 0 — the rig clock, the stream the pipelines read
// — and the others as streams 1.. in config order (a resumed run keeps the numbers it had, found
// by the streams' unit_name).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "core/raw_sample.hpp"
#include "daq/acquisition.hpp"
#include "procedures/imu_recorder.hpp"
#include "storage/sample_store.hpp"

namespace fogrig::procedures {

class StreamRecorder : public ImuRecorder, public daq::SampleSink {
 public:
  // `link_counters` gives the unit's link counters (may be empty: no link).
  StreamRecorder(storage::SampleWriter& writer, storage::StreamLayout layout,
                 std::function<daq::LinkCounters()> link_counters = {});

  // daq::SampleSink: one sample of the unit, index = the acquisition's unwrapped counter.
  void on_sample(const core::RawSample& sample) override;

  // Every `decimation`-th sample (any run or none) goes to `tap`, for the live view.
  void set_live_tap(std::function<void(const core::RawSample&)> tap, int decimation);

  void on_unit(daq::UnitType unit) override;
  // Adapt the layout to the unit type on the line (see above); rate_hz 0 = the type's nominal.
  void follow_unit_type(double rate_hz);
  // The unit type last announced by the acquisition (none before the first frame).
  std::optional<daq::UnitType> unit_seen() const;
  storage::StreamLayout layout() const;

  void start_recording(std::int64_t run, std::int64_t first_index) override;
  // The same into stream `stream` of the run.
  void start_recording_stream(std::int64_t run, int stream, std::int64_t first_index);
  void stop_recording() override;
  std::int64_t last_index() const override;
  bool wait_for_index(std::int64_t index, std::chrono::milliseconds stall_timeout) override;
  double rate_hz() const override;
  std::optional<ClockPoint> last_clock_point() const override;
  std::optional<daq::LinkCounters> link_counters() const override;
  std::optional<double> temperature_c() const override;

  std::uint64_t samples_seen() const;

 private:
  storage::SampleWriter& writer_;
  storage::StreamLayout layout_;  // guarded by mu_
  std::function<daq::LinkCounters()> link_counters_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool recording_ = false;
  std::int64_t run_ = 0;
  int stream_ = 0;
  bool follow_type_ = false;
  double follow_rate_hz_ = 0.0;
  std::optional<daq::UnitType> unit_seen_;
  std::optional<std::int64_t> base_;  // acquisition index of the run's sample first_index_
  std::int64_t first_index_ = 0;
  std::optional<double> temp_c_;  // of the last sample seen
  std::int64_t last_ = -1;
  std::uint32_t last_time_us_ = 0;  // time tag of sample last_
  std::uint64_t seen_ = 0;
  std::exception_ptr error_;
  std::function<void(const core::RawSample&)> tap_;
  int decimation_ = 20;
};

class MultiStreamRecorder : public ImuRecorder {
 public:
  struct Unit {
    std::string name;
    StreamRecorder* recorder;  // not owned
  };
  // `units` in config order, the first the primary (at least one); `db_path` to find the
  // streams of a resumed run.
  MultiStreamRecorder(std::vector<Unit> units, std::string db_path);

  std::vector<std::string> units() const override;
  void select_unit(const std::string& name) override;
  double unit_rate_hz(const std::string& name) const override;
  // The selected unit's name.
  std::string selected() const;

  // Opens every unit's stream of `run` (stream numbers above); `first_index` is stream 0's,
  // the others continue after their own last stored sample.
  void start_recording(std::int64_t run, std::int64_t first_index) override;
  // Stops every unit's recording; rethrows the first storage error after stopping them all.
  void stop_recording() override;
  std::int64_t last_index() const override;
  bool wait_for_index(std::int64_t index, std::chrono::milliseconds stall_timeout) override;
  double rate_hz() const override;
  // The selected unit's.
  std::optional<ClockPoint> last_clock_point() const override;
  std::optional<daq::LinkCounters> link_counters() const override;
  std::optional<double> temperature_c() const override;

 private:
  const Unit& find(const std::string& name) const;  // "" = the primary
  std::vector<Unit> units_;
  std::string db_path_;
  mutable std::mutex mu_;
  std::size_t selected_ = 0;
  std::vector<int> streams_;  // stream number of each unit in the current (last) recording
};

}  // namespace fogrig::procedures
