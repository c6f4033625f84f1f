#include "procedures/suspenders.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "rig/rig_error.hpp"

namespace fogrig::procedures::detail {

const char* to_string(SuspenderKind k) {
  switch (k) {
    case SuspenderKind::stream:
      return "stream";
    case SuspenderKind::chamber:
      return "chamber";
    case SuspenderKind::table:
      return "table";
    case SuspenderKind::link:
      return "link";
  }
  return "stream";
}

const char* to_string(SuspendPolicy p) { return p == SuspendPolicy::pause ? "pause" : "abort"; }

std::optional<Suspended> table_status_trip(int axis, const rig::TableAxisStatus& st, SuspendPolicy p) {
  if (st.state != rig::TableAxisState::fault) return std::nullopt;
  return Suspended{
      SuspenderKind::table,
      "table fault on axis " + std::to_string(axis) + " (code " + std::to_string(st.fault_code) + ")", p};
}

std::optional<Suspended> table_interlock_trip(int axis, rig::TableInterlock il, SuspendPolicy p) {
  if (il == rig::TableInterlock::closed) return std::nullopt;
  return Suspended{SuspenderKind::table,
                   std::string("table interlock ") + (il == rig::TableInterlock::open ? "open" : "fault") +
                       " on axis " + std::to_string(axis),
                   p};
}

std::optional<Suspended> chamber_band_trip(double air_c, double set_point_c, double band_c, SuspendPolicy p) {
  if (!(band_c > 0) || !(std::abs(air_c - set_point_c) > band_c)) return std::nullopt;
  char buf[160];
  std::snprintf(buf, sizeof buf, "chamber out of band: air %.2f °C, set point %.2f °C (band ±%.2f °C)", air_c,
                set_point_c, band_c);
  return Suspended{SuspenderKind::chamber, buf, p};
}

LinkSnapshot link_snapshot(const daq::LinkCounters& c, std::int64_t index) {
  return {index, static_cast<std::int64_t>(c.frames), static_cast<std::int64_t>(c.crc_errors),
          static_cast<std::int64_t>(c.lost_samples)};
}

std::optional<Suspended> LinkErrorWindow::add(const LinkSnapshot& now, const SuspenderOptions& so,
                                              double rate_hz) {
  if (!window_.empty() && (now.frames < window_.back().frames || now.index < window_.back().index))
    window_.clear();  // counters or clock restarted (a resumed run, a new link): a new window
  window_.push_back(now);
  const std::int64_t window_n = std::max<std::int64_t>(1, samples_of(so.link_window_s, rate_hz));
  // Keep one reading at least a full window old (the base), drop older ones.
  while (window_.size() > 2 && window_[1].index <= now.index - window_n) window_.pop_front();
  const LinkSnapshot& base = window_.front();
  const std::int64_t frames = now.frames - base.frames;
  // A frame lost is counted once: a frame rejected by its CRC is also a counter gap.
  const std::int64_t lost = std::max(now.lost_samples - base.lost_samples, now.crc_errors - base.crc_errors);
  if (lost <= 0 || frames + lost <= 0) return std::nullopt;
  const double rate = static_cast<double>(lost) / static_cast<double>(frames + lost);
  const bool full = base.index <= now.index - window_n;
  const bool trips = full ? rate > so.link_error_rate
                          : static_cast<double>(lost) > so.link_error_rate * static_cast<double>(window_n);
  if (!trips) return std::nullopt;
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "link error rate %.4f above %.4f (%lld frames lost of %lld in %.1f s of rig time)", rate,
                so.link_error_rate, static_cast<long long>(lost), static_cast<long long>(frames + lost),
                rig_s(now.index - base.index, rate_hz));
  return Suspended{SuspenderKind::link, buf, so.link_errors};
}

void Suspenders::start(std::int64_t first_index) {
  next_check_ = first_index;
  link_.clear();
}

std::optional<Suspended> Suspenders::probe(SuspenderKind kind) {
  const SuspenderOptions& so = opt_.suspenders;
  switch (kind) {
    case SuspenderKind::table:
      if (opt_.turntable == nullptr) return std::nullopt;
      try {
        for (int axis : state_.axes) {
          if (auto t = table_status_trip(axis, opt_.turntable->status(axis), so.table_fault)) return t;
          if (auto t = table_interlock_trip(axis, opt_.turntable->interlock(axis), so.table_fault)) return t;
        }
      } catch (const rig::RigError& e) {
        throw StepFailed(std::string("turntable check failed: ") + e.what(), "turntable");
      }
      return std::nullopt;
    case SuspenderKind::chamber:
      if (opt_.chamber == nullptr || !state_.chamber_commanded || !(so.chamber_band_c > 0))
        return std::nullopt;
      try {
        const double air = opt_.chamber->air_temperature_c();
        const double sp = opt_.chamber->set_point_c();
        return chamber_band_trip(air, sp, so.chamber_band_c, so.chamber_out_of_band);
      } catch (const rig::RigError& e) {
        throw StepFailed(std::string("chamber check failed: ") + e.what(), "chamber");
      }
    case SuspenderKind::link: {
      if (!(so.link_error_rate > 0)) return std::nullopt;
      const auto counters = imu_.link_counters();
      if (!counters) return std::nullopt;
      return link_.add(link_snapshot(*counters, imu_.last_index()), so, imu_.rate_hz());
    }
    case SuspenderKind::stream:
      return std::nullopt;
  }
  return std::nullopt;
}

void Suspenders::check(bool acquiring) {
  const std::int64_t now = imu_.last_index();
  if (now < next_check_) return;
  next_check_ = now + std::max<std::int64_t>(1, samples_of(opt_.suspenders.check_interval_s, imu_.rate_hz()));
  for (SuspenderKind kind : {SuspenderKind::table, SuspenderKind::link})
    if (auto s = probe(kind)) throw *s;
  if (acquiring)
    if (auto s = probe(SuspenderKind::chamber)) throw *s;
}

}  // namespace fogrig::procedures::detail
