#include "rig/line_client.hpp"

// clang-format off
#include <utility>  // before Asio: Boost 1.74 awaitable.hpp uses std::exchange
// clang-format on
#include <fmt/format.h>

#include <boost/asio.hpp>
#include <optional>

#include "rig/rig_error.hpp"

namespace fogrig::rig {

namespace asio = boost::asio;
using asio::ip::tcp;

std::string LineEndpoint::describe() const {
  return serial_path.empty() ? fmt::format("{}:{}", host, port) : serial_path;
}

struct LineClient::Impl {
  LineEndpoint ep;
  asio::io_context io;
  std::optional<tcp::socket> sock;
  std::optional<asio::serial_port> serial;
  asio::streambuf buf{64 * 1024};

  bool is_open() const { return (sock && sock->is_open()) || (serial && serial->is_open()); }
  void close() {
    boost::system::error_code ec;
    if (sock) sock->close(ec);
    if (serial) serial->close(ec);
    sock.reset();
    serial.reset();
    buf.consume(buf.size());
  }
  void cancel() {
    boost::system::error_code ec;
    if (sock) sock->cancel(ec);
    if (serial) serial->cancel(ec);
  }
  // Runs the queued operations until done() or the deadline; false on timeout (after cancelling).
  template <class Done>
  bool run(Done done, std::chrono::milliseconds timeout) {
    io.restart();
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (!done() && std::chrono::steady_clock::now() < deadline) {
      io.run_one_until(deadline);
      if (io.stopped()) io.restart();
    }
    if (done()) return true;
    cancel();
    io.restart();
    io.run();  // the cancelled handlers
    return false;
  }
};

LineClient::LineClient(std::string device_name, LineEndpoint endpoint)
    : impl_(std::make_unique<Impl>()), name_(std::move(device_name)) {
  impl_->ep = std::move(endpoint);
}

LineClient::~LineClient() { close(); }

void LineClient::close() {
  impl_->close();
  stats_.connected = false;
}

std::string LineClient::request(const std::string& line, std::chrono::milliseconds timeout) {
  Impl& m = *impl_;
  ++stats_.requests;
  auto lost = [&](const std::string& what) -> DeviceLost {
    close();
    ++stats_.losses;
    stats_.last_error = what;
    return DeviceLost(name_, what);
  };
  auto timed_out = [&](const std::string& what) -> DeviceTimeout {
    close();
    ++stats_.timeouts;
    stats_.last_error = what;
    return DeviceTimeout(name_, what);
  };
  if (!m.is_open()) {
    ++stats_.opens;
    if (m.ep.serial_path.empty()) {
      m.sock.emplace(m.io);
      boost::system::error_code ec = asio::error::would_block;
      const tcp::endpoint target(asio::ip::make_address(m.ep.host), m.ep.port);
      m.sock->async_connect(target, [&](boost::system::error_code e) { ec = e; });
      if (!m.run([&] { return ec != asio::error::would_block; }, timeout))
        throw timed_out(fmt::format("connect to {} timed out after {} ms", m.ep.describe(), timeout.count()));
      if (ec) throw lost(fmt::format("cannot connect to {}: {}", m.ep.describe(), ec.message()));
      m.sock->set_option(tcp::no_delay(true));
    } else {
      boost::system::error_code ec;
      m.serial.emplace(m.io);
      m.serial->open(m.ep.serial_path, ec);
      if (ec) throw lost(fmt::format("cannot open {}: {}", m.ep.serial_path, ec.message()));
      m.serial->set_option(asio::serial_port::baud_rate(m.ep.baud), ec);  // a pty may refuse; harmless
    }
    stats_.connected = true;
  }
  const std::string out = line + "\r\n";
  boost::system::error_code wec, rec;
  bool wdone = false, rdone = false;
  auto on_write = [&](boost::system::error_code e, std::size_t) {
    wec = e;
    wdone = true;
  };
  auto on_read = [&](boost::system::error_code e, std::size_t) {
    rec = e;
    rdone = true;
  };
  if (m.sock) {
    asio::async_write(*m.sock, asio::buffer(out), on_write);
    asio::async_read_until(*m.sock, m.buf, '\n', on_read);
  } else {
    asio::async_write(*m.serial, asio::buffer(out), on_write);
    asio::async_read_until(*m.serial, m.buf, '\n', on_read);
  }
  if (!m.run([&] { return wdone && rdone; }, timeout))
    throw timed_out(fmt::format("'{}': no reply within {} ms", line, timeout.count()));
  if (wec) throw lost(fmt::format("'{}': write failed: {}", line, wec.message()));
  if (rec) throw lost(fmt::format("'{}': connection lost: {}", line, rec.message()));
  std::istream is(&m.buf);
  std::string reply;
  std::getline(is, reply);
  if (!reply.empty() && reply.back() == '\r') reply.pop_back();
  return reply;
}

}  // namespace fogrig::rig
