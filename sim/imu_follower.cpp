// ImuEmulator as a follower unit of a batch on one fixture (sim/unit_clock.hpp): its own pty,
// commands, errors and noise, the leader's clock.
#include <poll.h>

#include <algorithm>
#include <chrono>

#include "sim/imu_emulator.hpp"

namespace fogrig::sim {

namespace {
using Clock = std::chrono::steady_clock;
constexpr std::int64_t kFollowCatchUp = 4096;  // samples stepped per turn when not holding the clock
constexpr double kLeaderWaitS = 0.001;         // nothing new from the leader: look again after this
}  // namespace

void ImuEmulator::skip(std::int64_t samples, bool reader) {
  world_.skip_samples(samples);
  const std::int64_t silent = std::min(boot_samples_, samples);
  boot_samples_ -= silent;
  samples -= silent;
  if (!streaming_ || samples <= 0) return;
  const std::int64_t frames = (block_count_ + samples) / decimation_;
  block_count_ = 0;
  out_counter_ = static_cast<std::uint16_t>(out_counter_ + frames);
  std::lock_guard lock(stats_mutex_);
  (reader ? stats_.frames_dropped_overrun : stats_.frames_dropped_no_reader) +=
      static_cast<std::uint64_t>(frames);
}

void ImuEmulator::run_follower() {
  UnitClock& clock = *options_.clock;
  const auto me = static_cast<std::size_t>(options_.follower);
  bool reader = false;
  bool stalled = false;  // its reader took nothing for UnitClock::kStallS: it no longer holds the clock
  auto last_progress = Clock::now();
  while (!stop_) {
    const Turn turn = begin_turn(reader);
    reader = turn.reader;
    if (turn.reader_changed) {
      stalled = false;
      last_progress = Clock::now();
    }
    // Fallen behind the kept history (nobody held the leader for us): those samples are gone.
    if (const std::int64_t oldest = clock.oldest(); world_.samples() < oldest)
      skip(oldest - world_.samples(), reader);
    const std::int64_t available = clock.published() - world_.samples();
    const bool holds = speed_.max && reader && streaming_ && boot_samples_ == 0 && !stalled;
    if (holds) {  // back-pressure: a batch when the line has taken the last one
      if (line_.empty() && available > 0)
        produce(std::min(available, std::int64_t{options_.max_batch_frames} * decimation_), true);
    } else if (available > 0) {  // the line is live: what it cannot take is dropped
      drop_when_full_ = true;
      produce(std::min(available, kFollowCatchUp), reader);
      drop_when_full_ = false;
    }
    const std::size_t before = line_.queued_bytes();
    if (reader) flush_pending();
    const std::size_t after = line_.queued_bytes();
    const auto now = Clock::now();
    if (after == 0 || after < before) {
      last_progress = now;
      if (after == 0) stalled = false;
    } else if (holds && std::chrono::duration<double>(now - last_progress).count() > UnitClock::kStallS) {
      stalled = true;  // a reader that stopped reading must not stall the fixture
    }
    clock.hold(me, holds && !stalled ? world_.samples() : UnitClock::kNoHold);
    const bool behind = clock.published() > world_.samples();
    if (reader && !line_.empty())
      wait(POLLOUT | POLLIN, holds ? 0.05 : kLeaderWaitS);
    else if (!behind)
      wait(reader ? POLLIN : 0, speed_.max ? kLeaderWaitS : 0.005);
  }
  clock.hold(me, UnitClock::kNoHold);
  if (record_ != nullptr) std::fflush(record_);
}

}  // namespace fogrig::sim
