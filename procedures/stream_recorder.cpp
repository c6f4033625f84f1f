#include "procedures/stream_recorder.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <stdexcept>

#include "daq/unit_driver.hpp"

namespace fogrig::procedures {

StreamRecorder::StreamRecorder(storage::SampleWriter& writer, storage::StreamLayout layout,
                               std::function<daq::LinkCounters()> link_counters)
    : writer_(writer), layout_(std::move(layout)), link_counters_(std::move(link_counters)) {}

void StreamRecorder::on_sample(const core::RawSample& sample) {
  std::int64_t run = 0;
  int stream = 0;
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
      stream = stream_;
      record = true;
    }
  }
  if (tap) tap(s);
  if (!record) return;
  try {
    writer_.push(run, stream, s);  // may block: back-pressure
  } catch (...) {
    std::lock_guard lk(mu_);
    error_ = std::current_exception();
    cv_.notify_all();
    return;
  }
  {
    std::lock_guard lk(mu_);
    if (recording_ && run_ == run) {
      last_ = s.index;
      last_time_us_ = s.time_us;
    }
  }
  cv_.notify_all();
}

void StreamRecorder::set_live_tap(std::function<void(const core::RawSample&)> tap, int decimation) {
  std::lock_guard lk(mu_);
  tap_ = std::move(tap);
  decimation_ = decimation;
}

void StreamRecorder::on_unit(daq::UnitType unit) {
  std::lock_guard lk(mu_);
  unit_seen_ = unit;
  if (!follow_type_) return;
  const auto& d = daq::unit_driver(unit);
  if (layout_.unit_type == d.storage_type) return;
  if (recording_ && base_) {
    error_ = std::make_exception_ptr(
        std::runtime_error("unit " + (layout_.unit_name.empty() ? std::string("imu") : layout_.unit_name) +
                           ": the line changed from a " + layout_.unit_type + " to a " + d.storage_type +
                           " unit during the recording"));
    cv_.notify_all();
    return;
  }
  auto l = storage::StreamLayout::from_json(daq::stream_layout_json(unit, follow_rate_hz_));
  l.unit_name = layout_.unit_name;
  spdlog::info("unit {}: {} unit on the line, {} Hz", l.unit_name, d.name, l.rate_hz);
  layout_ = std::move(l);
  if (recording_)  // opened with the assumed layout, nothing stored yet: the new one
    error_ = std::make_exception_ptr(
        std::runtime_error("unit " + layout_.unit_name +
                           ": the unit type on the line became known only after the recording "
                           "started (" +
                           d.storage_type + "); start the run again"));
}

void StreamRecorder::follow_unit_type(double rate_hz) {
  std::lock_guard lk(mu_);
  follow_type_ = true;
  follow_rate_hz_ = rate_hz;
}

std::optional<daq::UnitType> StreamRecorder::unit_seen() const {
  std::lock_guard lk(mu_);
  return unit_seen_;
}

storage::StreamLayout StreamRecorder::layout() const {
  std::lock_guard lk(mu_);
  return layout_;
}

double StreamRecorder::rate_hz() const {
  std::lock_guard lk(mu_);
  return layout_.rate_hz;
}

void StreamRecorder::start_recording(std::int64_t run, std::int64_t first_index) {
  start_recording_stream(run, 0, first_index);
}

void StreamRecorder::start_recording_stream(std::int64_t run, int stream, std::int64_t first_index) {
  writer_.open_stream(run, stream, layout());
  std::lock_guard lk(mu_);
  recording_ = true;
  run_ = run;
  stream_ = stream;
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

std::optional<ClockPoint> StreamRecorder::last_clock_point() const {
  std::lock_guard lk(mu_);
  if (!recording_ || last_ < first_index_) return std::nullopt;
  return ClockPoint{last_, last_time_us_};
}

bool StreamRecorder::wait_for_index(std::int64_t index, std::chrono::milliseconds stall_timeout) {
  std::unique_lock lk(mu_);
  cv_.wait_for(lk, stall_timeout, [&] { return last_ >= index || error_ || !recording_; });
  if (error_) std::rethrow_exception(error_);
  return last_ >= index;
}

std::optional<daq::LinkCounters> StreamRecorder::link_counters() const {
  if (!link_counters_) return std::nullopt;
  return link_counters_();
}

std::optional<double> StreamRecorder::temperature_c() const {
  std::lock_guard lk(mu_);
  return temp_c_;
}

std::uint64_t StreamRecorder::samples_seen() const {
  std::lock_guard lk(mu_);
  return seen_;
}

MultiStreamRecorder::MultiStreamRecorder(std::vector<Unit> units, std::string db_path)
    : units_(std::move(units)), db_path_(std::move(db_path)) {
  if (units_.empty()) throw std::invalid_argument("MultiStreamRecorder: no units");
  streams_.resize(units_.size());
  for (std::size_t i = 0; i < units_.size(); ++i) streams_[i] = static_cast<int>(i);
}

std::vector<std::string> MultiStreamRecorder::units() const {
  std::vector<std::string> n;
  for (const auto& u : units_) n.push_back(u.name);
  return n;
}

const MultiStreamRecorder::Unit& MultiStreamRecorder::find(const std::string& name) const {
  if (name.empty()) return units_.front();
  std::string known;
  for (const auto& u : units_) {
    if (u.name == name) return u;
    known += (known.empty() ? "" : ", ") + u.name;
  }
  throw std::invalid_argument("no unit '" + name + "' on this rig (units: " + known + ")");
}

void MultiStreamRecorder::select_unit(const std::string& name) {
  const Unit& u = find(name);
  std::lock_guard lk(mu_);
  selected_ = static_cast<std::size_t>(&u - units_.data());
}

double MultiStreamRecorder::unit_rate_hz(const std::string& name) const {
  return find(name).recorder->rate_hz();
}

std::string MultiStreamRecorder::selected() const {
  std::lock_guard lk(mu_);
  return units_[selected_].name;
}

void MultiStreamRecorder::start_recording(std::int64_t run, std::int64_t first_index) {
  std::size_t sel;
  {
    std::lock_guard lk(mu_);
    sel = selected_;
  }
  // Numbers: the selected unit 0, the others 1.. in config order; a resumed run keeps its own
  // (by the stored streams' unit_name), and continues each stream after its last stored sample.
  std::vector<int> stream(units_.size(), -1);
  std::vector<std::int64_t> first(units_.size(), 0);
  int next = 1;
  if (units_.size() > 1) {
    storage::SampleReader reader(db_path_);
    for (const auto& si : reader.streams(run)) {
      next = std::max(next, si.stream + 1);
      for (std::size_t i = 0; i < units_.size(); ++i)
        if (i != sel && si.stream != 0 && si.layout.unit_name == units_[i].name) {
          stream[i] = si.stream;
          first[i] = si.samples > 0 ? si.last_index + 1 : 0;
        }
    }
  }
  stream[sel] = 0;
  first[sel] = first_index;
  for (std::size_t i = 0; i < units_.size(); ++i)
    if (stream[i] < 0) stream[i] = next++;
  for (std::size_t i = 0; i < units_.size(); ++i)
    units_[i].recorder->start_recording_stream(run, stream[i], first[i]);
  std::lock_guard lk(mu_);
  streams_ = stream;
}

void MultiStreamRecorder::stop_recording() {
  std::exception_ptr first_error;
  for (const auto& u : units_) {
    try {
      u.recorder->stop_recording();
    } catch (...) {
      if (!first_error) first_error = std::current_exception();
    }
  }
  if (first_error) std::rethrow_exception(first_error);
}

std::int64_t MultiStreamRecorder::last_index() const {
  std::lock_guard lk(mu_);
  return units_[selected_].recorder->last_index();
}

std::optional<ClockPoint> MultiStreamRecorder::last_clock_point() const {
  std::lock_guard lk(mu_);
  return units_[selected_].recorder->last_clock_point();
}

bool MultiStreamRecorder::wait_for_index(std::int64_t index, std::chrono::milliseconds stall_timeout) {
  StreamRecorder* r;
  {
    std::lock_guard lk(mu_);
    r = units_[selected_].recorder;
  }
  return r->wait_for_index(index, stall_timeout);
}

double MultiStreamRecorder::rate_hz() const {
  std::lock_guard lk(mu_);
  return units_[selected_].recorder->rate_hz();
}

std::optional<daq::LinkCounters> MultiStreamRecorder::link_counters() const {
  std::lock_guard lk(mu_);
  return units_[selected_].recorder->link_counters();
}

std::optional<double> MultiStreamRecorder::temperature_c() const {
  std::lock_guard lk(mu_);
  return units_[selected_].recorder->temperature_c();
}

}  // namespace fogrig::procedures
