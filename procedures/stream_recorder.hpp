// StreamRecorder: the ImuRecorder over a real stream. It receives every sample of a unit (from
// the daq acquisition, on the link's strand), and while a run records, renumbers it to the run
// (index 0 = first sample after start_recording) and pushes it to the storage SampleWriter.
// push() blocks when the writer's queue is full: back-pressure reaches the serial link, so at
// maximum speed on the virtual rig nothing is dropped. Thread-safe.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <optional>

#include "core/raw_sample.hpp"
#include "daq/acquisition.hpp"
#include "procedures/imu_recorder.hpp"
#include "storage/sample_store.hpp"

namespace fogrig::procedures {

class StreamRecorder : public ImuRecorder, public daq::SampleSink {
 public:
  // `stats_source` gives the link/decoder statistics (may be empty).
  StreamRecorder(storage::SampleWriter& writer, storage::StreamLayout layout,
                 std::function<nlohmann::json()> stats_source = {});

  // daq::SampleSink: one sample of the unit, index = the acquisition's unwrapped counter.
  void on_sample(const core::RawSample& sample) override;

  // Every `decimation`-th sample (any run or none) goes to `tap`, for the live view.
  void set_live_tap(std::function<void(const core::RawSample&)> tap, int decimation);

  void start_recording(std::int64_t run, std::int64_t first_index) override;
  void stop_recording() override;
  std::int64_t last_index() const override;
  bool wait_for_index(std::int64_t index, std::chrono::milliseconds stall_timeout) override;
  double rate_hz() const override { return layout_.rate_hz; }
  nlohmann::json stats() const override;
  std::optional<double> temperature_c() const override;

  std::uint64_t samples_seen() const;

 private:
  storage::SampleWriter& writer_;
  storage::StreamLayout layout_;
  std::function<nlohmann::json()> stats_source_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  bool recording_ = false;
  std::int64_t run_ = 0;
  std::optional<std::int64_t> base_;  // acquisition index of the run's sample first_index_
  std::int64_t first_index_ = 0;
  std::optional<double> temp_c_;  // of the last sample seen
  std::int64_t last_ = -1;
  std::uint64_t seen_ = 0;
  std::exception_ptr error_;
  std::function<void(const core::RawSample&)> tap_;
  int decimation_ = 20;
};

}  // namespace fogrig::procedures
