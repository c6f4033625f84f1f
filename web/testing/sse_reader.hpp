// Test-only: a raw-socket client of GET /api/v1/live (server-sent events) and a parser of what
// it read. Used by web/live_test.cpp and test/live_e2e_test.cpp.
#pragma once

#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace fogrig::web::testing {

// A raw-socket SSE client: sends one GET and collects what arrives.
class SseReader {
 public:
  SseReader(std::uint16_t port, const std::string& target, const std::string& headers = {}) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) throw std::runtime_error("connect");
    const std::string req = "GET " + target + " HTTP/1.1\r\nHost: x\r\n" + headers + "\r\n";
    if (::send(fd_, req.data(), req.size(), MSG_NOSIGNAL) != static_cast<ssize_t>(req.size()))
      throw std::runtime_error("send");
  }
  ~SseReader() { close(); }
  void close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  // Reads until pred(text) or the timeout or EOF; returns pred(text).
  bool read_until(const std::function<bool(const std::string&)>& pred, std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (!pred(text) && !eof) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(end - std::chrono::steady_clock::now());
      if (left.count() <= 0) break;
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
      char buf[65536];
      const auto n = ::recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) {
        eof = true;
        break;
      }
      text.append(buf, static_cast<std::size_t>(n));
    }
    return pred(text);
  }
  bool contains(const std::string& s, std::chrono::milliseconds timeout) {
    return read_until([&](const std::string& t) { return t.find(s) != std::string::npos; }, timeout);
  }
  std::string text;
  bool eof = false;

 private:
  int fd_ = -1;
};

struct SseEvent {
  std::string id, event, data;
};
// The events (not comments) after the head.
inline std::vector<SseEvent> parse_events(const std::string& text) {
  std::vector<SseEvent> out;
  auto pos = text.find("\r\n\r\n");
  if (pos == std::string::npos) return out;
  pos += 4;
  while (true) {
    const auto end = text.find("\n\n", pos);
    if (end == std::string::npos) break;
    SseEvent e;
    std::size_t i = pos;
    while (i < end) {
      auto nl = text.find('\n', i);
      if (nl == std::string::npos || nl > end) nl = end;
      const auto line = text.substr(i, nl - i);
      if (line.rfind("id: ", 0) == 0) e.id = line.substr(4);
      if (line.rfind("event: ", 0) == 0) e.event = line.substr(7);
      if (line.rfind("data: ", 0) == 0) e.data = line.substr(6);
      i = nl + 1;
    }
    if (!e.event.empty()) out.push_back(e);
    pos = end + 2;
  }
  return out;
}

inline std::size_t count_of(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

}  // namespace fogrig::web::testing
