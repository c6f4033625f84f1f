#include "sim/imu_emulator.hpp"

#include <poll.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

namespace fogrig::sim {

namespace {
using Clock = std::chrono::steady_clock;
constexpr double kMaxWaitS = 0.05;          // every wait ends within this, so stop() is prompt
constexpr double kIdleWaitS = 0.02;         // max speed with no reader or streaming off
constexpr std::int64_t kMaxCatchUp = 4000;  // samples produced per loop turn when behind
}  // namespace

ImuEmulator::ImuEmulator(World& world, ImuEmulatorOptions options)
    : world_(world),
      options_(std::move(options)),
      // Its own stream, apart from the gyros' (channel_seed(seed, j), small j) and the accelerometers'.
      line_(world_.config().seed * 0x9E3779B97F4A7C15ull + 0x6C696E65ull) {  // "line"
  lv_ = world_.config().imu.launch_vehicle();
  std::uint16_t failed = world_.config().imu.bit_unit_failure ? daq::kBitUnitFailure : 0;
  for (int k : world_.config().imu.bit_fail_sensors)
    failed = static_cast<std::uint16_t>(failed | (1u << (k - 1)));
  bit_failed_.store(failed);
  frame_size_ = lv_ ? daq::kLvFrameSize : daq::kFogFrameSize;
  streaming_ = world_.config().imu.start_streaming;
  if (!options_.record_path.empty()) {
    record_ = std::fopen(options_.record_path.c_str(), "ab");
    if (record_ == nullptr)
      throw std::runtime_error("cannot open record file '" + options_.record_path + "'");
  }
  stats_.streaming = streaming_;
  stats_.output_rate_hz = world_.rate_hz();
  noise_requested_ = world_.config().imu.line_noise;
  noise_changed_ = true;
}

ImuEmulator::~ImuEmulator() {
  stop();
  if (record_ != nullptr) std::fclose(record_);
}

void ImuEmulator::start(Speed speed) {
  if (thread_.joinable()) throw std::logic_error("ImuEmulator::start called twice");
  speed_ = speed;
  thread_ = std::thread([this] { run(); });
}

void ImuEmulator::stop() {
  {
    std::lock_guard lock(sleep_mutex_);
    stop_ = true;
  }
  sleep_cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (record_ != nullptr) std::fflush(record_);
}

ImuEmulatorStats ImuEmulator::stats() const {
  std::lock_guard lock(stats_mutex_);
  return stats_;
}

void ImuEmulator::wait(int events, double timeout_s) {
  timeout_s = std::clamp(timeout_s, 0.0, kMaxWaitS);
  if (events == 0) {  // sleep (a POLLHUP master would make poll return at once)
    std::unique_lock lock(sleep_mutex_);
    sleep_cv_.wait_for(lock, std::chrono::duration<double>(timeout_s), [this] { return stop_.load(); });
    return;
  }
  pollfd p{pty_.master_fd(), static_cast<short>(events), 0};
  timespec ts{static_cast<time_t>(timeout_s), static_cast<long>(std::fmod(timeout_s, 1.0) * 1e9)};
  ::ppoll(&p, 1, &ts, nullptr);
}

void ImuEmulator::on_reader_change(bool connected) {
  std::lock_guard lock(stats_mutex_);
  stats_.reader_connected = connected;
  if (connected)
    ++stats_.reader_connects;
  else
    discard_queued();  // the reader left: what it did not read is stale for the next one
}

void ImuEmulator::discard_queued() {
  stats_.bytes_discarded += line_.discard();
  pty_.discard_unread();
}

ImuEmulator::Turn ImuEmulator::begin_turn(bool reader) {
  Turn turn;
  if (speed_changed_.exchange(false)) {
    std::lock_guard lk(speed_mutex_);
    speed_ = requested_speed_;
    turn.speed_changed = true;
  }
  turn.reader = pty_.has_reader() && cable_.load();
  turn.reader_changed = turn.reader != reader;
  if (turn.reader_changed) on_reader_change(turn.reader);
  if (power_cycle_.exchange(false)) restart_unit();
  if (turn.reader)
    handle_commands();
  else if (!cable_.load())
    discard_commands();
  if (record_ != nullptr && Clock::now() - last_record_flush_ > std::chrono::milliseconds(250)) {
    std::fflush(record_);
    last_record_flush_ = Clock::now();
  }
  return turn;
}

void ImuEmulator::set_cable_connected(bool connected) {
  cable_.store(connected);
  sleep_cv_.notify_all();
}

void ImuEmulator::power_cycle() {
  power_cycle_.store(true);
  sleep_cv_.notify_all();
}

void ImuEmulator::restart_unit() {
  parser_ = UnitCommandParser{};
  streaming_ = world_.config().imu.start_streaming;
  link_error_ = false;
  decimation_ = 1;
  block_count_ = 0;
  out_counter_ = 0;
  bit_counter_ = 0;
  boot_samples_ = static_cast<std::int64_t>(std::lround(kImuBootS * world_.rate_hz()));
  world_.power_up();  // a new turn-on bias
  power_cycles_done_.fetch_add(1);
  std::lock_guard lock(stats_mutex_);
  discard_queued();
  stats_.streaming = streaming_;
  stats_.output_rate_hz = world_.rate_hz();
}

void ImuEmulator::discard_commands() {
  std::array<std::uint8_t, 256> buf{};
  while (pty_.read_some(buf) > 0) {
  }
}

void ImuEmulator::handle_commands() {
  std::array<std::uint8_t, 256> buf{};
  while (true) {
    const std::size_t n = pty_.read_some(buf);
    if (n == 0) return;
    for (const UnitCommand& c : parser_.feed(std::span<const std::uint8_t>(buf.data(), n))) {
      bool ok = true;
      switch (c.kind) {
        case UnitCommand::Kind::stream:
          streaming_ = c.value == 1;
          block_count_ = 0;
          break;
        case UnitCommand::Kind::data_rate: {
          const double d = world_.rate_hz() / c.value;
          if (d >= 1.0 && std::abs(d - std::round(d)) < 1e-9) {
            decimation_ = static_cast<int>(std::lround(d));
            block_count_ = 0;
          } else {
            ok = false;
          }
          break;
        }
        case UnitCommand::Kind::built_in_test:  // the reply goes out between two frames
          queue_bit_reply();
          break;
        case UnitCommand::Kind::identify:  // a unit with no serial configured does not know ?ID
          if (world_.config().imu.serial.empty())
            ok = false;
          else
            queue_identity_reply();
          break;
        case UnitCommand::Kind::invalid:
          ok = false;
          break;
      }
      link_error_ = !ok;
      std::lock_guard lock(stats_mutex_);
      ++(ok ? stats_.commands : stats_.command_errors);
      stats_.streaming = streaming_;
      stats_.output_rate_hz = world_.rate_hz() / decimation_;
    }
  }
}

void ImuEmulator::set_bit_failures(std::uint16_t failed) { bit_failed_.store(failed); }

void ImuEmulator::queue_bit_reply() {
  daq::BitReply r;
  r.unit = lv_ ? daq::UnitType::launch_vehicle : daq::UnitType::space;
  r.failed = bit_failed_.load();
  const double temp_c = world_.state().temp_c;
  for (int t = 0; t < (lv_ ? 1 : 4); ++t)
    r.temp[t] = daq::temp_c_to_counts(temp_c + (lv_ ? 0.0 : world_.config().imu.gyros[t].temp_offset_c));
  r.firmware = kImuFirmwareId;
  r.counter = ++bit_counter_;
  const auto bytes = daq::encode_bit_reply(r);
  queue_item(bytes, false);
  std::lock_guard lock(stats_mutex_);
  ++stats_.bit_replies;
}

void ImuEmulator::queue_identity_reply() {
  daq::IdentityReply r;
  r.unit = lv_ ? daq::UnitType::launch_vehicle : daq::UnitType::space;
  r.serial = world_.config().imu.serial;
  r.part_number = world_.config().imu.part_number;
  r.hardware_revision = world_.config().imu.hardware_revision;
  r.firmware = kImuFirmwareId;
  const auto bytes = daq::encode_identity_reply(r);  // the config checked the fields
  queue_item(bytes, false);
  std::lock_guard lock(stats_mutex_);
  ++stats_.identity_replies;
}

void ImuEmulator::set_line_noise(LineNoiseConfig noise) {
  {
    std::lock_guard lock(noise_mutex_);
    noise_requested_ = noise;
  }
  noise_changed_ = true;
}

LineNoiseConfig ImuEmulator::line_noise() const {
  std::lock_guard lock(noise_mutex_);
  return noise_requested_;
}

void ImuEmulator::queue_item(std::span<const std::uint8_t> bytes, bool frame) {
  if (noise_changed_.exchange(false)) {
    std::lock_guard lock(noise_mutex_);
    line_.set_noise(noise_requested_);
  }
  const LineHits hits = line_.push(bytes, frame);
  if (!hits.any()) return;
  std::lock_guard lock(stats_mutex_);
  stats_.line_bits_flipped += hits.bits_flipped;
  stats_.line_bytes_dropped += hits.bytes_dropped;
  if (frame) ++stats_.line_frames_hit;
}

void ImuEmulator::produce(std::int64_t samples, bool reader) {
  std::uint64_t no_reader = 0, overrun = 0;
  for (std::int64_t i = 0; i < samples; ++i) {
    const WorldSample s = world_.step();
    if (boot_samples_ > 0) {  // booting after a power cycle: silent
      --boot_samples_;
      continue;
    }
    if (!streaming_) continue;
    if (block_count_ == 0) {
      block_frame_ = s.frame;
      block_sum_ = {};
      for (auto& st : block_frame_.gyro_status) st = 0;
      block_sensors_ = 0xFF;
    }
    for (int g = 0; g < 4; ++g) {
      block_sum_[g] += s.measured_rads[g];
      block_frame_.gyro_status[g] |= s.frame.gyro_status[g];
      block_frame_.temp[g] = s.frame.temp[g];
    }
    for (int a = 0; a < 3; ++a) block_sum_[4 + a] += s.measured_accel_mps2[a];
    block_sensors_ &= static_cast<std::uint8_t>(s.frame.unit_status & 0xFF);  // LV: valid in every sample
    if (++block_count_ < decimation_) continue;
    daq::FogFrame f = block_frame_;
    f.counter = out_counter_++;
    if (lv_) {
      for (int g = 0; g < daq::kLvGyros; ++g)
        f.rate[g] = daq::rate_rads_to_counts(block_sum_[g] / block_count_);
      for (int a = 0; a < daq::kLvAccels; ++a)
        f.rate[3 + a] = daq::accel_mps2_to_counts(block_sum_[4 + a] / block_count_);
      const auto unit =
          static_cast<std::uint8_t>(daq::kLvUnitAllValid | (link_error_ ? daq::kLvUnitCommandLinkError : 0));
      f.unit_status = static_cast<std::uint16_t>((unit << 8) | block_sensors_);
      f.gyro_status = daq::lv_channel_status(block_sensors_);
    } else {
      for (int g = 0; g < 4; ++g) f.rate[g] = daq::rate_rads_to_counts(block_sum_[g] / block_count_);
      f.unit_status =
          static_cast<std::uint16_t>(daq::kUnitAllValid | (link_error_ ? daq::kUnitCommandLinkError : 0));
    }
    block_count_ = 0;
    if (!reader) {
      ++no_reader;
    } else if ((!speed_.max || drop_when_full_) &&
               line_.queued_bytes() + frame_size_ > options_.max_pending_bytes) {
      ++overrun;
    } else if (lv_) {
      queue_item(daq::encode_lv_frame(f), true);
    } else {
      queue_item(daq::encode_fog_frame(f), true);
    }
  }
  if (no_reader + overrun > 0) {
    std::lock_guard lock(stats_mutex_);
    stats_.frames_dropped_no_reader += no_reader;
    stats_.frames_dropped_overrun += overrun;
  }
}

void ImuEmulator::flush_pending() {
  const LineWritten written = line_.write_to(pty_, record_);
  if (written.bytes == 0) return;
  std::lock_guard lock(stats_mutex_);
  stats_.bytes_written += written.bytes;
  stats_.frames_written += written.frames;
}

void ImuEmulator::run() {
  last_record_flush_ = Clock::now();
  if (options_.clock != nullptr && options_.follower >= 0) {
    run_follower();
    return;
  }
  const double period_s = world_.sample_period_s();
  Clock::time_point t_start = Clock::now();
  std::int64_t n_start = world_.samples();
  bool reader = false;
  while (!stop_) {
    const Turn turn = begin_turn(reader);
    reader = turn.reader;
    if (turn.speed_changed) {  // pacing restarts from the current sample
      t_start = Clock::now();
      n_start = world_.samples();
    }
    if (speed_.max) {
      if (!reader || !streaming_) {
        if (reader && !line_.empty()) flush_pending();  // a BIT reply with streaming off
        wait(reader && !line_.empty() ? (POLLOUT | POLLIN) : 0, kIdleWaitS);
        continue;
      }
      if (line_.empty()) {
        std::int64_t batch = std::int64_t{options_.max_batch_frames} * decimation_;
        // Several units: not beyond what the slowest follower's reader allows (unit_clock.hpp).
        if (options_.clock != nullptr) batch = std::min(batch, options_.clock->limit() - world_.samples());
        if (batch <= 0) {
          wait(POLLIN, 0.001);
          continue;
        }
        produce(batch, true);
      }
      flush_pending();
      if (!line_.empty()) wait(POLLOUT | POLLIN, kMaxWaitS);
      continue;
    }
    // Paced: produce what is due by now, then sleep until the next sample is due.
    const double elapsed_s = std::chrono::duration<double>(Clock::now() - t_start).count();
    const auto due = n_start + static_cast<std::int64_t>(std::floor(elapsed_s * speed_.factor / period_s));
    produce(std::min(due - world_.samples(), kMaxCatchUp), reader);
    flush_pending();
    const double next_due_s = static_cast<double>(world_.samples() - n_start + 1) * period_s / speed_.factor;
    const double sleep_s = next_due_s - std::chrono::duration<double>(Clock::now() - t_start).count();
    const int events = reader ? (POLLIN | (!line_.empty() ? POLLOUT : 0)) : 0;
    wait(events, sleep_s);
  }
  if (record_ != nullptr) std::fflush(record_);
}

void ImuEmulator::set_speed(Speed speed) {
  {
    std::lock_guard lk(speed_mutex_);
    requested_speed_ = speed;
  }
  speed_changed_ = true;
  sleep_cv_.notify_all();
}

}  // namespace fogrig::sim
