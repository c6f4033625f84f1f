// Acquisition: turns a unit's FogFrames into the run's RawSample stream and is the rig clock.
//
// Sample index (the run's time axis): the first frame after construction is index 0; each
// further frame advances the index by 1 + the samples lost before it, (counter − previous − 1)
// mod 2¹⁶, so a gap in the stream is a gap in the index. After a link discontinuity (a
// reconnect: the counter baseline is unknown) the advance comes from the unit's time tag,
// round(Δtime_us / period), or 1 when the time tag went backwards (the unit restarted).
//
// Threads: on_frame()/on_link_event() are called from one thread at a time (the link's strand)
// and call the sink there, in index order. wait_for_*(), status() and stop() are thread-safe.
// The sink must not call back into the Acquisition.
//
// Errors: an exception thrown by the sink (e.g. a storage error) stops the acquisition; the
// waiters wake and rethrow it, so a storage failure fails the run loudly.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <mutex>

#include "core/raw_sample.hpp"
#include "daq/fog_frame.hpp"
#include "daq/serial_link.hpp"

namespace fogrig::daq {

// Where samples go (the storage writer, a CSV file, live subscribers). Called on the link strand.
class SampleSink {
 public:
  virtual ~SampleSink() = default;
  virtual void on_sample(const core::RawSample& sample) = 0;
  // The unit type of the samples that follow: called before the first sample and again when
  // the type on the line changes (then the index continues; a sink that cannot mix types, like
  // the CSV, throws). Default: ignored.
  virtual void on_unit(UnitType /*unit*/) {}
};

struct AcquisitionOptions {
  // Nominal data rate: converts time-tag gaps to samples after a reconnect; 0 = the nominal rate
  // of the frame's unit type (daq/unit_driver.hpp: 200 Hz space, 800 Hz launch vehicle).
  double rate_hz = 200.0;
  std::uint64_t max_samples = 0;  // stop by itself after delivering this many (0: no limit)
};

struct AcquisitionStatus {
  std::uint64_t samples = 0;          // delivered to the sink
  std::int64_t last_index = -1;       // index of the last delivered sample, -1 before the first
  std::uint64_t index_gaps = 0;       // indices skipped (lost samples, incl. across reconnects)
  std::uint64_t discontinuities = 0;  // reconnects seen
  bool stopped = false;
};

class Acquisition {
 public:
  explicit Acquisition(SampleSink& sink, AcquisitionOptions options = {});
  Acquisition(const Acquisition&) = delete;
  Acquisition& operator=(const Acquisition&) = delete;

  // One decoded frame. Ignored after stop().
  void on_frame(const FogFrame& frame);
  // Link events: `reconnected` marks a discontinuity; the others are not acquisition's business.
  void on_link_event(const LinkEvent& event);
  void mark_discontinuity();

  // No sample is delivered after stop() returns (unless on_frame is concurrently mid-delivery
  // of one); waiters wake. Idempotent.
  void stop();

  // Block until `n` samples were delivered (or index >= k). True when reached; false on timeout
  // or when stopped before reaching it. Rethrows the sink's exception if it threw.
  bool wait_for_samples(std::uint64_t n, std::chrono::milliseconds timeout);
  bool wait_for_index(std::int64_t k, std::chrono::milliseconds timeout);

  AcquisitionStatus status() const;

  static core::RawSample to_raw_sample(const FogFrame& frame, std::int64_t index);

 private:
  template <typename Pred>
  bool wait_until(Pred reached, std::chrono::milliseconds timeout);

  SampleSink& sink_;
  AcquisitionOptions options_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  AcquisitionStatus status_;
  std::exception_ptr sink_error_;
  bool have_prev_ = false;
  bool have_unit_ = false;
  UnitType unit_ = UnitType::space;
  bool discontinuity_ = false;
  std::uint16_t prev_counter_ = 0;
  std::uint32_t prev_time_us_ = 0;
};

}  // namespace fogrig::daq
