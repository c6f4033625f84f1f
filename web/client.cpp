#include "web/client.hpp"

// GCC's -Wnull-dereference fires inside inlined Boost.Asio internals at -O2 (see server.cpp).
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <fmt/format.h>

#include <array>
#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <optional>

namespace fogrig::web {

namespace beast = boost::beast;
namespace http = boost::beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;

nlohmann::json ClientResponse::json() const {
  auto j = nlohmann::json::parse(body, nullptr, false);
  if (j.is_discarded())
    throw ClientError(fmt::format("response body is not JSON (status {}): {}", status, body.substr(0, 200)));
  return j;
}

std::string ClientResponse::header(const std::string& name) const {
  const auto it = headers.find(name);
  return it == headers.end() ? std::string{} : it->second;
}

struct HttpClient::Impl {
  std::string host;
  std::uint16_t port;
  std::chrono::milliseconds timeout;
  net::io_context ioc;
  std::optional<tcp::socket> socket;
  beast::flat_buffer buffer;
  int connects = 0;
  std::string bearer;

  // Runs the io_context until `done` or the timeout; on timeout closes the socket.
  void run(const bool& done, const char* what) {
    ioc.restart();
    ioc.run_for(timeout);
    if (!done) {
      beast::error_code ignored;
      if (socket) socket->close(ignored);
      ioc.restart();
      ioc.run();  // let the cancelled operation complete
      socket.reset();
      throw ClientError(fmt::format("{} {}:{}: timed out after {} ms", what, host, port, timeout.count()));
    }
  }

  void connect() {
    if (socket && socket->is_open()) return;
    buffer.clear();
    tcp::resolver resolver(ioc);
    beast::error_code ec;
    const auto endpoints = resolver.resolve(host, std::to_string(port), ec);
    if (ec) throw ClientError(fmt::format("cannot resolve {}: {}", host, ec.message()));
    socket.emplace(ioc);
    bool done = false;
    net::async_connect(*socket, endpoints, [&](beast::error_code e, const tcp::endpoint&) {
      ec = e;
      done = true;
    });
    run(done, "connect to");
    if (ec) {
      socket.reset();
      throw ClientError(fmt::format("cannot connect to {}:{}: {}", host, port, ec.message()));
    }
    ++connects;
  }

  template <class Message>
  void write(Message& msg) {
    bool done = false;
    beast::error_code ec;
    http::async_write(*socket, msg, [&](beast::error_code e, std::size_t) {
      ec = e;
      done = true;
    });
    run(done, "send to");
    if (ec) throw ClientError(fmt::format("send to {}:{} failed: {}", host, port, ec.message()));
  }

  void write_raw(std::string_view bytes) {
    bool done = false;
    beast::error_code ec;
    net::async_write(*socket, net::buffer(bytes.data(), bytes.size()), [&](beast::error_code e, std::size_t) {
      ec = e;
      done = true;
    });
    run(done, "send to");
    if (ec) throw ClientError(fmt::format("send to {}:{} failed: {}", host, port, ec.message()));
  }

  ClientResponse read() {
    if (!socket) throw ClientError("not connected");
    http::response_parser<http::string_body> parser;
    parser.body_limit(256u << 20);
    bool done = false;
    beast::error_code ec;
    http::async_read(*socket, buffer, parser, [&](beast::error_code e, std::size_t) {
      ec = e;
      done = true;
    });
    run(done, "receive from");
    if (ec) {
      socket.reset();
      throw ClientError(fmt::format("receive from {}:{} failed: {}", host, port, ec.message()));
    }
    auto res = parser.release();
    ClientResponse out;
    out.status = static_cast<int>(res.result_int());
    for (const auto& f : res) out.headers[std::string(f.name_string())] = std::string(f.value());
    out.body = std::move(res.body());
    out.keep_alive = res.keep_alive();
    if (!out.keep_alive) socket.reset();
    return out;
  }
};

HttpClient::HttpClient(std::string host, std::uint16_t port, std::chrono::milliseconds timeout)
    : impl_(std::make_unique<Impl>()) {
  impl_->host = std::move(host);
  impl_->port = port;
  impl_->timeout = timeout;
}

HttpClient HttpClient::from_url(const std::string& url, std::chrono::milliseconds timeout) {
  constexpr std::string_view scheme = "http://";
  if (url.rfind(scheme, 0) != 0) throw ClientError("server URL must start with http://: " + url);
  std::string rest = url.substr(scheme.size());
  rest = rest.substr(0, rest.find('/'));
  std::string host = rest;
  std::string port = "80";
  const auto colon = rest.rfind(':');
  if (colon != std::string::npos && rest.find(']', colon) == std::string::npos) {
    host = rest.substr(0, colon);
    port = rest.substr(colon + 1);
  }
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  int p = 0;
  try {
    p = std::stoi(port);
  } catch (const std::exception&) {
    p = -1;
  }
  if (host.empty() || p < 1 || p > 65535) throw ClientError("server URL needs http://host:port: " + url);
  return HttpClient(host, static_cast<std::uint16_t>(p), timeout);
}

HttpClient::~HttpClient() = default;
HttpClient::HttpClient(HttpClient&&) noexcept = default;
HttpClient& HttpClient::operator=(HttpClient&&) noexcept = default;

void HttpClient::set_bearer_token(std::string token) { impl_->bearer = std::move(token); }

ClientResponse HttpClient::request(const std::string& method, const std::string& target,
                                   const std::string& body, const Headers& headers) {
  // A kept-alive connection the server has since closed fails on first use: retry a GET once
  // on a fresh connection (never a POST, which might then run twice).
  for (int attempt = 0;; ++attempt) {
    const bool reused = impl_->socket && impl_->socket->is_open();
    impl_->connect();
    http::request<http::string_body> req{http::string_to_verb(method), target, 11};
    if (req.method() == http::verb::unknown) req.method_string(method);
    req.set(http::field::host, fmt::format("{}:{}", impl_->host, impl_->port));
    req.set(http::field::user_agent, "fogrig-client");
    if (!impl_->bearer.empty()) req.set(http::field::authorization, "Bearer " + impl_->bearer);
    for (const auto& [name, value] : headers) req.set(name, value);
    req.body() = body;
    req.keep_alive(true);
    req.prepare_payload();
    try {
      impl_->write(req);
      return impl_->read();
    } catch (const ClientError&) {
      impl_->socket.reset();
      if (!reused || attempt > 0 || method != "GET") throw;
    }
  }
}

void HttpClient::send_raw(std::string_view bytes) {
  impl_->connect();
  impl_->write_raw(bytes);
}

ClientResponse HttpClient::read_response() { return impl_->read(); }

bool HttpClient::wait_closed(std::chrono::milliseconds wait) {
  if (!impl_->socket) return true;
  const auto saved = impl_->timeout;
  impl_->timeout = wait;
  bool closed = false;
  try {
    std::array<char, 4096> scratch{};
    for (;;) {
      bool done = false;
      beast::error_code ec;
      impl_->socket->async_read_some(net::buffer(scratch), [&](beast::error_code e, std::size_t) {
        ec = e;
        done = true;
      });
      impl_->run(done, "wait for close of");
      if (ec) {
        closed = true;
        break;
      }
    }
  } catch (const ClientError&) {
    closed = false;  // timed out: still open
  }
  impl_->timeout = saved;
  impl_->socket.reset();
  return closed;
}

void HttpClient::close() { impl_->socket.reset(); }

int HttpClient::connects() const { return impl_->connects; }

}  // namespace fogrig::web
