// The serial link to a FOG unit: a boost::asio::serial_port in raw mode, read continuously
// into a FrameDecoder, with unattended reconnect when the device disappears.
//
// Threads: each link runs on its own strand of a shared io_context (any number of threads may
// run it). The frame and event callbacks are called on that strand, one at a time, in stream
// order; they must not block for long (hand work to a queue). stats() and send_command() may
// be called from any thread.
//
// Lifetime: create() returns a shared_ptr; pending operations keep the link alive. stop() closes
// the port and ends reconnecting; after stop() returns no new callback is started (one already
// running on the strand may still be finishing — join the io_context threads to be sure).
//
// Errors: start() throws LinkError naming the device when the first open or configuration
// fails (wrong path, permissions, unsupported baud). After that, read errors (EOF/EIO when a
// pty master closes, a USB adapter unplugged) are device loss: the link closes, reports
// LinkEventKind::lost, reopens every reconnect_interval, and on success resets the decoder
// baseline and reports reconnected. If reconnect_timeout passes first it reports gave_up and
// stops. Nothing is retried silently: every transition is an event.
#pragma once

#include <boost/asio/io_context.hpp>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>

#include "daq/fog_frame.hpp"
#include "daq/frame_decoder.hpp"

namespace fogrig::daq {

class LinkError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct SerialLinkOptions {
  std::string device;  // e.g. /dev/ttyUSB0, /dev/pts/7
  unsigned baud = 921600;
  std::chrono::milliseconds reconnect_interval{100};
  std::chrono::milliseconds reconnect_timeout{30000};  // 0: retry forever
  std::size_t read_buffer_bytes = 4096;
  // Bytes received without a single valid frame after which the link reports no_sync (a wrong
  // baud rate, or not a FOG unit on the line); 0 = never. 2048 B is 46 frames, 22 ms at 921600.
  std::size_t no_sync_bytes = 2048;
  // Which unit types the decoder accepts (default: every type of the driver table, by sync).
  DecoderOptions decoder{};
};

// no_sync: bytes arrive but no valid frame (SerialLinkOptions::no_sync_bytes); sync_recovered:
// valid frames again after a no_sync. Both name the device, the baud and the decoder's counts.
enum class LinkEventKind { opened, lost, reconnected, gave_up, command_failed, no_sync, sync_recovered };
const char* to_string(LinkEventKind k);

struct LinkEvent {
  LinkEventKind kind = LinkEventKind::opened;
  std::string device;
  std::string message;  // human-readable: what happened and why (errno text)
  bool is_error() const {
    return kind != LinkEventKind::opened && kind != LinkEventKind::reconnected &&
           kind != LinkEventKind::sync_recovered;
  }
};

struct LinkStats {
  std::string device;
  unsigned baud = 0;
  bool connected = false;
  std::uint64_t reconnects = 0;  // successful reopenings after a loss
  std::uint64_t losses = 0;      // device losses
  std::uint64_t commands_sent = 0;
  // Line health: false while bytes arrive without a valid frame (no_sync); bytes received since
  // the last valid frame (or the (re)opening); no_sync episodes so far.
  bool in_sync = true;
  std::uint64_t bytes_since_frame = 0;
  std::uint64_t no_sync_episodes = 0;
  std::string last_error;            // empty when none yet
  DecoderStats decoder;              // cumulative over reconnects (bit_replies: BIT reply frames received)
  std::optional<BitReply> last_bit;  // the last BIT reply received (docs/protocols/imu.md)
  std::optional<IdentityReply> last_identity;  // the last identity reply (the answer to ?ID)
};

class SerialLink : public std::enable_shared_from_this<SerialLink> {
 public:
  using FrameCallback = std::function<void(const FogFrame&)>;
  using EventCallback = std::function<void(const LinkEvent&)>;
  using BitCallback = std::function<void(const BitReply&)>;
  using IdentityCallback = std::function<void(const IdentityReply&)>;

  static std::shared_ptr<SerialLink> create(boost::asio::io_context& io, SerialLinkOptions options,
                                            FrameCallback on_frame, EventCallback on_event = {});
  ~SerialLink();
  SerialLink(const SerialLink&) = delete;
  SerialLink& operator=(const SerialLink&) = delete;

  // Called on the strand for each BIT reply frame (the answer to request_bit()). Set before start().
  void set_bit_callback(BitCallback cb);
  // Called on the strand for each identity reply (the answer to request_identity()). Set before start().
  void set_identity_callback(IdentityCallback cb);
  // Opens and configures the device synchronously (throws LinkError), then starts reading.
  void start();
  // Closes the port and stops reconnecting; idempotent; any thread (also from a callback).
  void stop();
  // Queues one ASCII command line to the unit; "\r\n" is appended. If the link is down when the
  // line's turn comes, it is dropped and reported as command_failed.
  void send_command(std::string line);
  // Convenience forms of the unit's configuration commands.
  void set_data_rate(int hz) { send_command("=DR," + std::to_string(hz)); }
  void set_streaming(bool on) { send_command(on ? "=STREAM,1" : "=STREAM,0"); }
  void request_bit() { send_command("?BIT"); }
  void request_identity() { send_command("?ID"); }

  LinkStats stats() const;

 private:
  struct Impl;
  SerialLink(boost::asio::io_context& io, SerialLinkOptions options, FrameCallback on_frame,
             EventCallback on_event);
  std::unique_ptr<Impl> impl_;
  friend struct Impl;
};

}  // namespace fogrig::daq
