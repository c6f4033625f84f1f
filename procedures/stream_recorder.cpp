#include "procedures/stream_recorder.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>

namespace fogrig::procedures {

StreamRecorder::StreamRecorder(storage::SampleWriter& writer, storage::StreamLayout layout,
                               std::function<nlohmann::json()> stats_source)
    : writer_(writer), layout_(std::move(layout)), stats_source_(std::move(stats_source)) {}

void StreamRecorder::on_sample(const core::RawSample& sample) {
  std::int64_t run = 0;
  core::RawSample s = sample;
  bool record = false;
  std::function<void(const core::RawSample&)> tap;
  {
    std::lock_guard lk(mu_);
    ++seen_;
    if (layout_.temp_channels > 0) {
      double sum = 0;
      const int n = std::min<int>(layout_.temp_channels, static_cast<int>(sample.temp.size()));
      for (int c = 0; c < n; ++c) sum += sample.temp[static_cast<std::size_t>(c)] * layout_.temp_lsb_c;
      if (n > 0) temp_c_ = sum / n;
    }
    if (tap_ && decimation_ > 0 && seen_ % static_cast<std::uint64_t>(decimation_) == 0) tap = tap_;
    if (recording_ && !error_) {
      if (!base_) base_ = sample.index;
      s.index = sample.index - *base_ + first_index_;
      run = run_;
      record = true;
    }
  }
  if (tap) tap(s);
  if (!record) return;
  try {
    writer_.push(run, 0, s);  // may block: back-pressure
  } catch (...) {
    std::lock_guard lk(mu_);
    error_ = std::current_exception();
    cv_.notify_all();
    return;
  }
  {
    std::lock_guard lk(mu_);
    if (recording_ && run_ == run) last_ = s.index;
  }
  cv_.notify_all();
}

void StreamRecorder::set_live_tap(std::function<void(const core::RawSample&)> tap, int decimation) {
  std::lock_guard lk(mu_);
  tap_ = std::move(tap);
  decimation_ = decimation;
}

void StreamRecorder::start_recording(std::int64_t run, std::int64_t first_index) {
  writer_.open_stream(run, 0, layout_);
  std::lock_guard lk(mu_);
  recording_ = true;
  run_ = run;
  base_.reset();
  first_index_ = first_index;
  last_ = first_index - 1;
  error_ = nullptr;
}

void StreamRecorder::stop_recording() {
  std::exception_ptr err;
  {
    std::lock_guard lk(mu_);
    recording_ = false;
    err = error_;
  }
  cv_.notify_all();
  if (err) std::rethrow_exception(err);
  writer_.flush();
}

std::int64_t StreamRecorder::last_index() const {
  std::lock_guard lk(mu_);
  return last_;
}

bool StreamRecorder::wait_for_index(std::int64_t index, std::chrono::milliseconds stall_timeout) {
  std::unique_lock lk(mu_);
  cv_.wait_for(lk, stall_timeout, [&] { return last_ >= index || error_ || !recording_; });
  if (error_) std::rethrow_exception(error_);
  return last_ >= index;
}

nlohmann::json StreamRecorder::stats() const {
  nlohmann::json j = stats_source_ ? stats_source_() : nlohmann::json::object();
  std::lock_guard lk(mu_);
  j["samples_seen"] = seen_;
  j["recording"] = recording_;
  if (recording_) {
    j["run"] = run_;
    j["last_index"] = last_;
  }
  return j;
}

std::optional<double> StreamRecorder::temperature_c() const {
  std::lock_guard lk(mu_);
  return temp_c_;
}

std::uint64_t StreamRecorder::samples_seen() const {
  std::lock_guard lk(mu_);
  return seen_;
}

}  // namespace fogrig::procedures
