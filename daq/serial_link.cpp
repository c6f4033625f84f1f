// Asio's scheduler trips GCC 12's -Wnull-dereference after inlining (a known false positive in
// boost/asio/detail/impl/scheduler.ipp); the pragma must precede the includes to cover them.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wnull-dereference"
#endif
#include "daq/serial_link.hpp"

#include <termios.h>

#include <atomic>
#include <boost/asio/post.hpp>
#include <boost/asio/serial_port.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/asio/write.hpp>
#include <deque>
#include <mutex>
#include <vector>

namespace fogrig::daq {

namespace asio = boost::asio;
using boost::system::error_code;

const char* to_string(LinkEventKind k) {
  switch (k) {
    case LinkEventKind::opened:
      return "opened";
    case LinkEventKind::lost:
      return "lost";
    case LinkEventKind::reconnected:
      return "reconnected";
    case LinkEventKind::gave_up:
      return "gave_up";
    case LinkEventKind::no_sync:
      return "no_sync";
    case LinkEventKind::sync_recovered:
      return "sync_recovered";
    case LinkEventKind::command_failed:
      return "command_failed";
  }
  return "unknown";
}

struct SerialLink::Impl {
  using Self = std::shared_ptr<SerialLink>;

  Impl(asio::io_context& io, SerialLinkOptions o, FrameCallback f, EventCallback e)
      : strand(asio::make_strand(io)),
        port(strand),
        timer(strand),
        options(std::move(o)),
        on_frame(std::move(f)),
        on_event(std::move(e)),
        decoder(options.decoder),
        buffer(options.read_buffer_bytes == 0 ? 4096 : options.read_buffer_bytes) {
    stats.device = options.device;
    stats.baud = options.baud;
  }

  asio::strand<asio::io_context::executor_type> strand;
  asio::serial_port port;
  asio::steady_timer timer;
  SerialLinkOptions options;
  FrameCallback on_frame;
  EventCallback on_event;
  FrameDecoder decoder;                           // strand only
  std::vector<std::uint8_t> buffer;               // strand only
  std::deque<std::string> writes;                 // strand only
  bool writing = false;                           // strand only
  std::chrono::steady_clock::time_point lost_at;  // strand only
  std::atomic<bool> stopped{false};

  mutable std::mutex stats_mu;
  LinkStats stats;

  // Opens and configures the port; on failure returns a message naming what failed.
  std::string open_port() {
    error_code ec;
    port.open(options.device, ec);
    if (ec) return "cannot open " + options.device + ": " + ec.message();
    const int fd = port.native_handle();
    termios tio{};
    if (::tcgetattr(fd, &tio) != 0) return close_with("tcgetattr failed on " + options.device);
    ::cfmakeraw(&tio);
    tio.c_cflag |= CLOCAL | CREAD;
    tio.c_cflag &= ~static_cast<tcflag_t>(CRTSCTS);               // RS-422: no hardware flow control
    tio.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);  // binary data: no XON/XOFF
    tio.c_cc[VMIN] = 1;
    tio.c_cc[VTIME] = 0;
    if (::tcsetattr(fd, TCSANOW, &tio) != 0) return close_with("cannot set raw mode on " + options.device);
    port.set_option(asio::serial_port_base::baud_rate(options.baud), ec);
    if (ec)
      return close_with("baud " + std::to_string(options.baud) + " not accepted by " + options.device + ": " +
                        ec.message());
    return {};
  }
  std::string close_with(std::string message) {
    error_code ignored;
    port.close(ignored);
    return message;
  }

  void report(LinkEventKind kind, std::string message) {
    if (kind != LinkEventKind::opened && kind != LinkEventKind::reconnected &&
        kind != LinkEventKind::sync_recovered) {
      std::lock_guard lock(stats_mu);
      stats.last_error = message;
    }
    if (on_event && !stopped) on_event(LinkEvent{kind, options.device, std::move(message)});
  }

  void read(const Self& self) {
    port.async_read_some(asio::buffer(buffer),
                         [self](const error_code& ec, std::size_t n) { self->impl_->on_read(self, ec, n); });
  }

  void on_read(const Self& self, const error_code& ec, std::size_t n) {
    if (stopped || ec == asio::error::operation_aborted) return;
    if (n > 0) {
      const auto items = [this] {
        return decoder.stats().frames + decoder.stats().bit_replies + decoder.stats().identity_replies;
      };
      const std::uint64_t frames_before = items();
      decoder.feed(std::span<const std::uint8_t>(buffer.data(), n), [this](const FogFrame& f) {
        if (!stopped && on_frame) on_frame(f);
      });
      check_sync(items() > frames_before, n);
      std::lock_guard lock(stats_mu);
      stats.decoder = decoder.stats();
      stats.last_bit = decoder.last_bit();
      stats.last_identity = decoder.last_identity();
    }
    if (ec) {
      lose(self, ec == asio::error::eof ? std::string("end of file") : ec.message());
      return;
    }
    read(self);
  }

  // Line health after a read of n bytes: a wrong baud rate (or another device on the line)
  // gives a steady stream of bytes with no valid frame, which must be reported, not decoded
  // silently as garbage.
  std::uint64_t bytes_since_frame = 0;  // strand only
  bool no_sync = false;                 // strand only
  void check_sync(bool got_frame, std::size_t n) {
    if (got_frame) {
      const std::uint64_t without = bytes_since_frame + n;
      bytes_since_frame = 0;
      {
        std::lock_guard lock(stats_mu);
        stats.bytes_since_frame = 0;
        stats.in_sync = true;
      }
      if (no_sync) {
        no_sync = false;
        report(LinkEventKind::sync_recovered, "valid frames again from " + options.device + " after about " +
                                                  std::to_string(without) + " bytes without one");
      }
      return;
    }
    bytes_since_frame += n;
    {
      std::lock_guard lock(stats_mu);
      stats.bytes_since_frame = bytes_since_frame;
    }
    if (no_sync || options.no_sync_bytes == 0 || bytes_since_frame < options.no_sync_bytes) return;
    no_sync = true;
    const DecoderStats& d = decoder.stats();
    {
      std::lock_guard lock(stats_mu);
      stats.in_sync = false;
      ++stats.no_sync_episodes;
    }
    report(LinkEventKind::no_sync,
           "no valid frame in " + std::to_string(bytes_since_frame) + " bytes from " + options.device +
               " at " + std::to_string(options.baud) + " baud (" + std::to_string(d.crc_errors) +
               " CRC errors, " + std::to_string(d.sync_losses) +
               " sync losses so far): wrong baud rate, or not a FOG unit on the line?");
  }
  void reset_sync() {
    bytes_since_frame = 0;
    no_sync = false;
    std::lock_guard lock(stats_mu);
    stats.bytes_since_frame = 0;
    stats.in_sync = true;
  }

  void lose(const Self& self, const std::string& why) {
    error_code ignored;
    port.close(ignored);
    decoder.reset_baseline();
    reset_sync();
    lost_at = std::chrono::steady_clock::now();
    {
      std::lock_guard lock(stats_mu);
      stats.connected = false;
      ++stats.losses;
      stats.decoder = decoder.stats();
    }
    report(LinkEventKind::lost, "device " + options.device + " lost: " + why);
    schedule_reconnect(self);
  }

  void schedule_reconnect(const Self& self) {
    timer.expires_after(options.reconnect_interval);
    timer.async_wait([self](const error_code& ec) {
      if (!ec) self->impl_->try_reconnect(self);
    });
  }

  void try_reconnect(const Self& self) {
    if (stopped) return;
    const std::string err = open_port();
    if (err.empty()) {
      const auto down =
          std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - lost_at);
      {
        std::lock_guard lock(stats_mu);
        stats.connected = true;
        ++stats.reconnects;
      }
      report(LinkEventKind::reconnected,
             "device " + options.device + " reconnected after " + std::to_string(down.count()) + " ms");
      read(self);
      write_next(self);
      return;
    }
    if (options.reconnect_timeout.count() > 0 &&
        std::chrono::steady_clock::now() - lost_at >= options.reconnect_timeout) {
      report(LinkEventKind::gave_up, "gave up reconnecting to " + options.device + " after " +
                                         std::to_string(options.reconnect_timeout.count()) + " ms: " + err);
      return;
    }
    schedule_reconnect(self);
  }

  void write_next(const Self& self) {
    if (writing || writes.empty() || stopped) return;
    if (!port.is_open()) {
      while (!writes.empty()) {
        report(LinkEventKind::command_failed, "command '" + writes.front() + "' not sent: link down");
        writes.pop_front();
      }
      return;
    }
    writing = true;
    writes.front() += "\r\n";
    asio::async_write(port, asio::buffer(writes.front()), [self](const error_code& ec, std::size_t) {
      auto& impl = *self->impl_;
      impl.writing = false;
      std::string line = std::move(impl.writes.front());
      impl.writes.pop_front();
      if (ec == asio::error::operation_aborted) return;
      if (ec) {
        line.resize(line.size() - 2);
        impl.report(LinkEventKind::command_failed, "command '" + line + "' failed: " + ec.message());
      } else {
        std::lock_guard lock(impl.stats_mu);
        ++impl.stats.commands_sent;
      }
      impl.write_next(self);
    });
  }
};

SerialLink::SerialLink(asio::io_context& io, SerialLinkOptions options, FrameCallback on_frame,
                       EventCallback on_event)
    : impl_(std::make_unique<Impl>(io, std::move(options), std::move(on_frame), std::move(on_event))) {}

SerialLink::~SerialLink() = default;

std::shared_ptr<SerialLink> SerialLink::create(asio::io_context& io, SerialLinkOptions options,
                                               FrameCallback on_frame, EventCallback on_event) {
  if (options.device.empty()) throw LinkError("serial link: no device path given");
  return std::shared_ptr<SerialLink>(
      new SerialLink(io, std::move(options), std::move(on_frame), std::move(on_event)));
}

void SerialLink::set_bit_callback(BitCallback cb) {
  impl_->decoder.set_bit_callback([this, cb = std::move(cb)](const BitReply& r) {
    if (!impl_->stopped && cb) cb(r);
  });
}

void SerialLink::set_identity_callback(IdentityCallback cb) {
  impl_->decoder.set_identity_callback([this, cb = std::move(cb)](const IdentityReply& r) {
    if (!impl_->stopped && cb) cb(r);
  });
}

void SerialLink::start() {
  const std::string err = impl_->open_port();
  if (!err.empty()) throw LinkError(err);
  {
    std::lock_guard lock(impl_->stats_mu);
    impl_->stats.connected = true;
  }
  asio::post(impl_->strand, [self = shared_from_this()] {
    auto& impl = *self->impl_;
    impl.report(LinkEventKind::opened,
                "opened " + impl.options.device + " at " + std::to_string(impl.options.baud) + " baud");
    impl.read(self);
  });
}

void SerialLink::stop() {
  impl_->stopped = true;
  asio::post(impl_->strand, [self = shared_from_this()] {
    auto& impl = *self->impl_;
    impl.timer.cancel();
    error_code ignored;
    impl.port.close(ignored);
    std::lock_guard lock(impl.stats_mu);
    impl.stats.connected = false;
  });
}

void SerialLink::send_command(std::string line) {
  asio::post(impl_->strand, [self = shared_from_this(), line = std::move(line)]() mutable {
    self->impl_->writes.push_back(std::move(line));
    self->impl_->write_next(self);
  });
}

LinkStats SerialLink::stats() const {
  std::lock_guard lock(impl_->stats_mu);
  return impl_->stats;
}

}  // namespace fogrig::daq
