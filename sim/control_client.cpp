#include "sim/control_client.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace fogrig::sim {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

// Waits for `events` on fd until the deadline; false on timeout.
bool wait_fd(int fd, short events, Clock::time_point deadline) {
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) return false;
    pollfd p{fd, events, 0};
    const int r = ::poll(&p, 1, static_cast<int>(left));
    if (r > 0) return true;
    if (r < 0 && errno != EINTR) return false;
  }
}

}  // namespace

ControlClient::ControlClient(std::string host, unsigned short port, std::chrono::milliseconds timeout)
    : host_(std::move(host)), port_(port), timeout_(timeout) {}

ControlClient::~ControlClient() {
  std::lock_guard lock(mu_);
  close_locked();
}

std::string ControlClient::endpoint() const { return fmt::format("{}:{}", host_, port_); }

void ControlClient::close_locked() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  inbox_.clear();
}

void ControlClient::connect_locked() {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* res = nullptr;
  const std::string port = std::to_string(port_);
  if (const int e = ::getaddrinfo(host_.c_str(), port.c_str(), &hints, &res); e != 0)
    throw std::runtime_error(
        fmt::format("sim control {}: cannot resolve: {}", endpoint(), ::gai_strerror(e)));
  std::string error = "no address";
  const auto deadline = Clock::now() + timeout_;
  for (addrinfo* a = res; a != nullptr; a = a->ai_next) {
    const int fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC | SOCK_NONBLOCK, a->ai_protocol);
    if (fd < 0) {
      error = std::strerror(errno);
      continue;
    }
    int rc = ::connect(fd, a->ai_addr, a->ai_addrlen);
    if (rc != 0 && errno == EINPROGRESS) {
      if (!wait_fd(fd, POLLOUT, deadline)) {
        error = "connect timed out";
        ::close(fd);
        continue;
      }
      int so = 0;
      socklen_t len = sizeof so;
      ::getsockopt(fd, SOL_SOCKET, SO_ERROR, &so, &len);
      rc = so == 0 ? 0 : -1;
      errno = so;
    }
    if (rc != 0) {
      error = std::strerror(errno);
      ::close(fd);
      continue;
    }
    const int one = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    fd_ = fd;
    break;
  }
  ::freeaddrinfo(res);
  if (fd_ < 0) throw std::runtime_error(fmt::format("sim control {}: cannot connect: {}", endpoint(), error));
}

json ControlClient::call(const json& request) {
  std::lock_guard lock(mu_);
  if (fd_ < 0) connect_locked();
  const auto deadline = Clock::now() + timeout_;
  auto fail = [&](const std::string& what) -> std::runtime_error {
    close_locked();
    return std::runtime_error(fmt::format("sim control {}: {}", endpoint(), what));
  };
  const std::string out = request.dump(-1, ' ', false, json::error_handler_t::replace) + "\n";
  std::size_t sent = 0;
  while (sent < out.size()) {
    const ssize_t n = ::send(fd_, out.data() + sent, out.size() - sent, MSG_NOSIGNAL);
    if (n > 0) {
      sent += static_cast<std::size_t>(n);
    } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
      if (!wait_fd(fd_, POLLOUT, deadline)) throw fail("request timed out (send)");
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else {
      throw fail(fmt::format("send failed: {}", std::strerror(errno)));
    }
  }
  std::size_t eol;
  while ((eol = inbox_.find('\n')) == std::string::npos) {
    if (!wait_fd(fd_, POLLIN, deadline)) throw fail(fmt::format("no reply within {} ms", timeout_.count()));
    char buf[4096];
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    if (n > 0) {
      inbox_.append(buf, static_cast<std::size_t>(n));
    } else if (n == 0) {
      throw fail("connection closed by the sim");
    } else if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
      throw fail(fmt::format("recv failed: {}", std::strerror(errno)));
    }
  }
  const std::string line = inbox_.substr(0, eol);
  inbox_.erase(0, eol + 1);
  json reply;
  try {
    reply = json::parse(line);
  } catch (const json::parse_error& e) {
    throw fail(fmt::format("reply is not JSON: {}", e.what()));
  }
  if (!reply.is_object() || !reply.contains("ok") || !reply["ok"].is_boolean())
    throw fail("reply has no boolean \"ok\"");
  if (!reply["ok"].get<bool>()) {
    const auto it = reply.find("error");
    throw std::runtime_error(it != reply.end() && it->is_string() ? it->get<std::string>()
                                                                  : std::string("request refused"));
  }
  return reply;
}

}  // namespace fogrig::sim
