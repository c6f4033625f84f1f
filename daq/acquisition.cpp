#include "daq/acquisition.hpp"

#include <cmath>
#include <stdexcept>

#include "daq/unit_driver.hpp"

namespace fogrig::daq {

Acquisition::Acquisition(SampleSink& sink, AcquisitionOptions options) : sink_(sink), options_(options) {
  if (!(options_.rate_hz >= 0.0)) throw std::invalid_argument("acquisition: rate_hz must be >= 0");
}

core::RawSample Acquisition::to_raw_sample(const FogFrame& f, std::int64_t index) {
  core::RawSample s;
  s.index = index;
  s.counter = f.counter;
  s.time_us = f.time_us;
  static_assert(core::kMaxRateChannels == kMaxFrameChannels && core::kMaxTempChannels == kFogGyros);
  s.rate = f.rate;
  s.temp = f.temp;
  s.status = f.gyro_status;
  s.unit_status = f.unit_status;
  return s;
}

void Acquisition::on_frame(const FogFrame& f) {
  std::int64_t index = 0;
  bool new_unit = false;
  {
    std::lock_guard lock(mu_);
    if (status_.stopped) return;
    new_unit = !have_unit_ || unit_ != f.unit;
    have_unit_ = true;
    unit_ = f.unit;
    if (have_prev_) {
      std::int64_t advance = 1;
      if (!discontinuity_) {
        advance += static_cast<std::uint16_t>(f.counter - prev_counter_ - 1);
      } else {
        const std::uint32_t dt_us = f.time_us - prev_time_us_;  // mod 2³²
        if (dt_us < 0x80000000u) {
          const double rate = options_.rate_hz > 0.0 ? options_.rate_hz : unit_driver(f.unit).rate_hz;
          const double steps = std::nearbyint(dt_us * rate * 1e-6);
          if (steps > 1.0) advance = static_cast<std::int64_t>(steps);
        }
      }
      index = status_.last_index + advance;
      status_.index_gaps += static_cast<std::uint64_t>(advance - 1);
    }
    have_prev_ = true;
    discontinuity_ = false;
    prev_counter_ = f.counter;
    prev_time_us_ = f.time_us;
  }
  try {
    if (new_unit) sink_.on_unit(f.unit);
    sink_.on_sample(to_raw_sample(f, index));
  } catch (...) {
    std::lock_guard lock(mu_);
    sink_error_ = std::current_exception();
    status_.stopped = true;
    cv_.notify_all();
    return;
  }
  std::lock_guard lock(mu_);
  ++status_.samples;
  status_.last_index = index;
  if (options_.max_samples > 0 && status_.samples >= options_.max_samples) status_.stopped = true;
  cv_.notify_all();
}

void Acquisition::on_link_event(const LinkEvent& event) {
  if (event.kind == LinkEventKind::reconnected) mark_discontinuity();
}

void Acquisition::mark_discontinuity() {
  std::lock_guard lock(mu_);
  if (have_prev_) {
    discontinuity_ = true;
    ++status_.discontinuities;
  }
}

void Acquisition::stop() {
  std::lock_guard lock(mu_);
  status_.stopped = true;
  cv_.notify_all();
}

template <typename Pred>
bool Acquisition::wait_until(Pred reached, std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  cv_.wait_for(lock, timeout, [&] { return reached() || status_.stopped; });
  if (sink_error_) std::rethrow_exception(sink_error_);
  return reached();
}

bool Acquisition::wait_for_samples(std::uint64_t n, std::chrono::milliseconds timeout) {
  return wait_until([&] { return status_.samples >= n; }, timeout);
}

bool Acquisition::wait_for_index(std::int64_t k, std::chrono::milliseconds timeout) {
  return wait_until([&] { return status_.last_index >= k; }, timeout);
}

AcquisitionStatus Acquisition::status() const {
  std::lock_guard lock(mu_);
  return status_;
}

}  // namespace fogrig::daq
