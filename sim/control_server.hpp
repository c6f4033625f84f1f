// The sim's control endpoint on the wire (docs/protocols/control.md): TCP, one JSON object per
// line in, one JSON reply line out, in order, per connection; any number of connections.
//
// The server knows nothing of the ops: each request goes to the handler (VirtualRig::control).
// The handler returns the reply's fields; the server adds "ok": true. A handler that throws
// ControlError (a bad request: unknown op, missing or wrong field) or any std::exception gives
// {"ok": false, "error": "<what()>"}. A line that is not a JSON object gets such an error reply
// too; a line longer than kControlMaxLine bytes gets one and the connection is closed.
//
// Threads: the constructor binds (port() is valid at once) and starts one thread with its own
// io_context; the handler runs on that thread, one request at a time (requests of all
// connections are serialised). stop() (also the destructor) closes everything and joins.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <thread>

namespace fogrig::sim {

// A refused control request: the message names the op and the field.
class ControlError : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

inline constexpr std::size_t kControlMaxLine = std::size_t{64} * 1024;

class ControlServer {
 public:
  using Handler = std::function<nlohmann::json(const nlohmann::json& request)>;

  // Binds host:port (0 = a free port) and starts serving. Throws std::runtime_error naming the
  // address when it cannot bind.
  ControlServer(const std::string& host, int port, Handler handler);
  ~ControlServer();
  ControlServer(const ControlServer&) = delete;
  ControlServer& operator=(const ControlServer&) = delete;

  unsigned short port() const { return port_; }
  const std::string& host() const { return host_; }
  void stop();  // idempotent

  std::uint64_t requests() const { return requests_.load(); }  // lines answered

  // One request line → its reply line (no line end); what a connection does per line.
  std::string handle_line(const std::string& line);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Handler handler_;
  std::string host_;
  unsigned short port_ = 0;
  std::atomic<std::uint64_t> requests_{0};
  std::thread thread_;
};

}  // namespace fogrig::sim
