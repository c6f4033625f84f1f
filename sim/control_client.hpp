// A client of the sim's control endpoint (docs/protocols/control.md, contracts): one JSON
// request line out, one reply line back, over one TCP connection kept open between calls.
//
// call() returns the reply object (it has "ok": true). It throws std::runtime_error when the
// connection cannot be made, breaks or times out (the message names the endpoint; the next call
// reconnects), when the reply is not JSON, or on an ok=false reply (message = its "error").
// Thread-safe: calls are serialised.
#pragma once

#include <chrono>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>

namespace fogrig::sim {

class ControlClient {
 public:
  ControlClient(std::string host, unsigned short port,
                std::chrono::milliseconds timeout = std::chrono::seconds(5));
  ~ControlClient();
  ControlClient(const ControlClient&) = delete;
  ControlClient& operator=(const ControlClient&) = delete;

  nlohmann::json call(const nlohmann::json& request);

  std::string endpoint() const;  // "127.0.0.1:9890"

 private:
  void connect_locked();
  void close_locked();

  std::string host_;
  unsigned short port_;
  std::chrono::milliseconds timeout_;
  std::mutex mu_;
  int fd_ = -1;
  std::string inbox_;  // bytes read past the last reply line
};

}  // namespace fogrig::sim
