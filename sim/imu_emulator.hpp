// The emulated FOG unit on a real pseudo-terminal: it streams the World's samples as frames of
// the configured unit (imu.unit: the 44-byte space frame, or the 42-byte launch-vehicle frame;
// daq/fog_frame.hpp) to the pty master, and reads the host's configuration commands
// (`=DR,<hz>`, `=STREAM,1|0`, `?BIT`) from it. A host opens device() like a serial port.
//
// Pacing (Speed):
//  * factor f (1 = real time): sample n is due at wall time start + (n + 1)·T0/f. The line is
//    live whether or not anyone listens: with no reader on the slave the frames are dropped (as
//    on a real RS-422 line; counted in frames_dropped_no_reader) and the clock runs on. A reader
//    that does not keep up first fills the pty buffer (~14 KB), then a pending queue of
//    max_pending_bytes; beyond that whole frames are dropped (frames_dropped_overrun) — never
//    part of one.
//  * max: no pacing. Frames are generated only as fast as the reader consumes them — writes wait
//    for room in the pty, so there is back-pressure and no loss. With no reader (or streaming
//    off) the world clock does NOT advance and the thread sleeps in 20 ms steps: it neither
//    runs ahead nor spins. So at max speed the sim time is the reader's pace.
// A reader that closes the slave may leave unread frames in the pty; they are discarded, so the
// next reader starts on a frame boundary with fresh data.
//
// Commands: `=STREAM,0|1` stops/starts the output (at max speed the clock stops with it);
// `=DR,<hz>` sets the output rate to a divisor of imu.rate_hz — each output frame is then the
// mean of rate_hz/hz world samples (time tag of the first, temperatures of the last) and the
// world clock still ticks at rate_hz; `?BIT` queues one BIT reply frame (daq::BitReply, sync
// FE81FF5C; failed sensors from imu.bit_fail_sensors / set_bit_failures()) between two frames,
// sent even with streaming off; `?ID` likewise queues one identity reply (daq::IdentityReply,
// FE81FF5D: imu.serial, imu.part_number, imu.hardware_revision, the firmware id) — a unit
// configured with an empty imu.serial does not know `?ID` (a command error). Anything else — an unknown line,
// a DR that does not divide the rate — is a command error: counted, and the unit status carries b0
// (command-link error) until the next valid command. The sample counter counts output frames (including
// frames dropped on the line).
//
// Threads: start() runs one streaming thread that alone calls World::step(); stop() (also the
// destructor) ends it within ~50 ms. stats() and the accessors may be called from any thread.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "daq/fog_frame.hpp"
#include "sim/line_queue.hpp"
#include "sim/pty.hpp"
#include "sim/speed.hpp"
#include "sim/unit_clock.hpp"
#include "sim/unit_commands.hpp"
#include "sim/world.hpp"

namespace fogrig::sim {

// The firmware id the emulated unit reports in its BIT reply: 1.2.3.
inline constexpr std::uint32_t kImuFirmwareId = 0x01020003;
// Sim time the unit is silent after a power cycle (booting).
inline constexpr double kImuBootS = 0.5;

struct ImuEmulatorStats {
  std::uint64_t frames_written = 0;  // complete frames that went into the pty
  std::uint64_t bytes_written = 0;
  std::uint64_t frames_dropped_no_reader = 0;
  std::uint64_t frames_dropped_overrun = 0;
  std::uint64_t bytes_discarded = 0;  // queued bytes thrown away when a reader went away
  std::uint64_t reader_connects = 0;
  std::uint64_t commands = 0;            // valid commands
  std::uint64_t command_errors = 0;      // invalid lines
  std::uint64_t bit_replies = 0;         // BIT reply frames queued for the host
  std::uint64_t identity_replies = 0;    // identity reply frames queued for the host
  std::uint64_t line_bits_flipped = 0;   // line noise: bits inverted on their way to the pty
  std::uint64_t line_bytes_dropped = 0;  // line noise: bytes that never reached the pty
  std::uint64_t line_frames_hit = 0;     // sample frames with at least one flipped bit or dropped byte
  bool reader_connected = false;
  bool streaming = false;
  double output_rate_hz = 0.0;
};

struct ImuEmulatorOptions {
  std::string record_path;                                 // "" = none; else every byte written is appended
  std::size_t max_pending_bytes = std::size_t{64} * 1024;  // paced mode: the queue beyond the pty buffer
  int max_batch_frames = 64;                               // max speed: frames generated per write
  // Several units on one fixture (sim/unit_clock.hpp): the leader (follower < 0) makes no sample
  // beyond clock->limit() at max speed; follower k (≥ 0) emits the samples the leader published,
  // never ahead of it, and holds it while its reader takes its frames. nullptr: one unit alone.
  UnitClock* clock = nullptr;
  int follower = -1;
};

class ImuEmulator {
 public:
  // Opens the pty (and the record file). Throws std::system_error / std::runtime_error.
  ImuEmulator(World& world, ImuEmulatorOptions options = {});
  ~ImuEmulator();
  ImuEmulator(const ImuEmulator&) = delete;
  ImuEmulator& operator=(const ImuEmulator&) = delete;

  const std::string& device() const { return pty_.slave_path(); }
  int baud() const { return world_.config().imu.baud; }

  void start(Speed speed);  // once
  void stop();              // idempotent
  // Changes the pace while streaming (e.g. max for a procedure, then real time while idle);
  // takes effect within one wait of the streaming thread. Any thread.
  void set_speed(Speed speed);
  bool running() const { return thread_.joinable(); }

  // The cable (control endpoint): pulled, the host is cut off exactly as if nobody had the
  // device open — frames are lost (paced) or the clock waits (max), commands go unheard.
  void set_cable_connected(bool connected);
  bool cable_connected() const { return cable_.load(); }
  // Power cycle: the unit restarts — output counter 0, streaming per imu.start_streaming,
  // full output rate, no command-link error, BIT counter 0; frames queued for the host are
  // lost; it is silent while it boots (kImuBootS of sim time: the world clock runs on, the
  // frames are not sent); the world draws a new turn-on bias (World::power_up()). Any thread;
  // done by the streaming thread within one wait (power_cycles() counts the ones done).
  void power_cycle();
  std::uint64_t power_cycles() const { return power_cycles_done_.load(); }

  // The BIT result the unit reports from now on (failed-sensor word of the BIT reply: bit i =
  // sensor i + 1, daq::kBitUnitFailure = unit level). Any thread.
  void set_bit_failures(std::uint16_t failed);
  std::uint16_t bit_failures() const { return bit_failed_.load(); }

  // Noise on the line from now on (imu.line_noise; 0/0 ends it): every byte queued for the host
  // (frames and BIT replies) has each bit flipped with probability ber and is dropped with
  // probability drop_byte_rate. The draws come from a generator seeded by the sim seed. Any thread.
  void set_line_noise(LineNoiseConfig noise);
  LineNoiseConfig line_noise() const;

  ImuEmulatorStats stats() const;
  // The shared sim clock: world samples so far (t = samples·T0).
  std::int64_t samples() const { return world_.samples(); }
  // This unit's config (its world's: imu is this unit).
  const SimConfig& config() const { return world_.config(); }

 private:
  void run();
  void run_follower();  // imu_follower.cpp
  // The start of each turn of either loop: a requested speed taken, the reader's coming and
  // going, a power cycle, the host's commands (lost with the cable pulled), the record flushed.
  struct Turn {
    bool reader = false;  // a reader on the slave and the cable in
    bool reader_changed = false;
    bool speed_changed = false;
  };
  Turn begin_turn(bool reader);
  void skip(std::int64_t samples, bool reader);  // samples the unit never made: frames dropped
  void handle_commands();
  void discard_commands();  // the cable is pulled: what the host sends is lost
  void restart_unit();      // power cycle (streaming thread)
  void on_reader_change(bool connected);
  // What the host has not read is lost: the line's queue and the pty's (stats_mutex_ held).
  void discard_queued();
  void produce(std::int64_t samples, bool reader);  // steps the world
  void queue_bit_reply();                           // between two frames
  void queue_identity_reply();                      // likewise
  // Appends one item (a frame or a reply) to the line's queue for the host, through the noise.
  void queue_item(std::span<const std::uint8_t> bytes, bool frame);
  void flush_pending();                     // writes what the pty takes
  void wait(int events, double timeout_s);  // poll the master (or sleep when no reader)

  World& world_;
  ImuEmulatorOptions options_;
  Pty pty_;
  std::FILE* record_ = nullptr;
  Speed speed_;
  std::mutex speed_mutex_;
  Speed requested_speed_;
  std::atomic<bool> speed_changed_{false};
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> cable_{true};
  std::atomic<bool> power_cycle_{false};
  std::atomic<std::uint64_t> power_cycles_done_{0};
  std::atomic<std::uint16_t> bit_failed_{0};
  std::mutex sleep_mutex_;
  std::condition_variable sleep_cv_;

  // Streaming-thread state.
  UnitCommandParser parser_;
  bool streaming_ = true;
  bool link_error_ = false;
  int decimation_ = 1;
  int block_count_ = 0;
  std::array<double, 7> block_sum_{};  // gyros 1..4, then accelerometers 1..3 (LV unit)
  std::uint8_t block_sensors_ = 0xFF;  // LV sensor status: AND over the block
  bool lv_ = false;                    // the launch-vehicle unit (imu.unit)
  std::size_t frame_size_ = daq::kFogFrameSize;
  daq::FogFrame block_frame_;
  std::uint16_t out_counter_ = 0;
  std::uint16_t bit_counter_ = 0;
  std::int64_t boot_samples_ = 0;  // world samples still to pass silently (booting)
  bool drop_when_full_ = false;    // a follower that does not hold the clock: drop, never wait
  std::chrono::steady_clock::time_point last_record_flush_;
  LineQueue line_;  // the bytes queued for the host, through the line noise

  // The line noise requested (any thread, under noise_mutex_); line_ takes it on its next item.
  mutable std::mutex noise_mutex_;
  LineNoiseConfig noise_requested_;
  std::atomic<bool> noise_changed_{false};

  mutable std::mutex stats_mutex_;
  ImuEmulatorStats stats_;
};

}  // namespace fogrig::sim
