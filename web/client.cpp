#include "web/client.hpp"

// GCC's -Wnull-dereference fires inside inlined Boost.Asio internals at -O2 (see server.cpp).
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <fmt/format.h>
#include <openssl/err.h>
#include <openssl/ssl.h>
#include <openssl/x509v3.h>

#include <array>
#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/ssl.hpp>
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

namespace {

std::string ssl_error_text() {
  const unsigned long code = ERR_get_error();
  ERR_clear_error();
  const char* reason = code != 0 ? ERR_reason_error_string(code) : nullptr;
  return reason != nullptr ? reason : "unknown OpenSSL error";
}

std::unique_ptr<net::ssl::context> client_context(const ClientTlsOptions& o) {
  auto ctx = std::make_unique<net::ssl::context>(net::ssl::context::tls_client);
  SSL_CTX* h = ctx->native_handle();
  SSL_CTX_set_min_proto_version(h, TLS1_2_VERSION);
  ERR_clear_error();
  if (o.ca_file.empty()) {
    SSL_CTX_set_default_verify_paths(h);
  } else if (SSL_CTX_load_verify_locations(h, o.ca_file.c_str(), nullptr) != 1) {
    throw ClientError(fmt::format("CA file {}: cannot load: {}", o.ca_file, ssl_error_text()));
  }
  if (!o.cert_file.empty()) {
    if (SSL_CTX_use_certificate_chain_file(h, o.cert_file.c_str()) != 1)
      throw ClientError(fmt::format("client certificate {}: cannot load: {}", o.cert_file, ssl_error_text()));
    const std::string& key = o.key_file.empty() ? o.cert_file : o.key_file;
    if (SSL_CTX_use_PrivateKey_file(h, key.c_str(), SSL_FILETYPE_PEM) != 1 ||
        SSL_CTX_check_private_key(h) != 1)
      throw ClientError(fmt::format("client key {}: cannot load: {}", key, ssl_error_text()));
  }
  SSL_CTX_set_verify(h, SSL_VERIFY_PEER, nullptr);
  // As curl does: a certificate in ca_file is a trust anchor even when it is not a root (a
  // server's own certificate, an intermediate).
  X509_VERIFY_PARAM_set_flags(SSL_CTX_get0_param(h), X509_V_FLAG_PARTIAL_CHAIN);
  return ctx;
}

}  // namespace

struct HttpClient::Impl {
  std::string host;
  std::uint16_t port;
  std::chrono::milliseconds timeout;
  net::io_context ioc;
  std::unique_ptr<net::ssl::context> tls_ctx;  // null: plain HTTP
  std::optional<tcp::socket> socket;           // plain
  std::optional<net::ssl::stream<tcp::socket>> tls;
  beast::flat_buffer buffer;
  int connects = 0;
  std::string bearer;

  bool is_open() const { return tls ? tls->next_layer().is_open() : socket && socket->is_open(); }
  bool connected() const { return socket.has_value() || tls.has_value(); }
  tcp::socket& lowest() { return tls ? tls->next_layer() : *socket; }
  void drop() {
    tls.reset();
    socket.reset();
  }
  // Calls f with the stream (the TLS stream or the socket).
  template <class F>
  void with_stream(F&& f) {
    if (tls) {
      f(*tls);
    } else {
      f(*socket);
    }
  }

  // Runs the io_context until `done` or the timeout; on timeout closes the socket.
  void run(const bool& done, const char* what) {
    ioc.restart();
    ioc.run_for(timeout);
    if (!done) {
      beast::error_code ignored;
      if (connected()) lowest().close(ignored);
      ioc.restart();
      ioc.run();  // let the cancelled operation complete
      drop();
      throw ClientError(fmt::format("{} {}:{}: timed out after {} ms", what, host, port, timeout.count()));
    }
  }

  void connect() {
    if (is_open()) return;
    drop();
    buffer.clear();
    tcp::resolver resolver(ioc);
    beast::error_code ec;
    const auto endpoints = resolver.resolve(host, std::to_string(port), ec);
    if (ec) throw ClientError(fmt::format("cannot resolve {}: {}", host, ec.message()));
    if (tls_ctx) {
      tls.emplace(ioc, *tls_ctx);
    } else {
      socket.emplace(ioc);
    }
    bool done = false;
    net::async_connect(lowest(), endpoints, [&](beast::error_code e, const tcp::endpoint&) {
      ec = e;
      done = true;
    });
    run(done, "connect to");
    if (ec) {
      drop();
      throw ClientError(fmt::format("cannot connect to {}:{}: {}", host, port, ec.message()));
    }
    if (tls) handshake();
    ++connects;
  }

  void handshake() {
    SSL* ssl = tls->native_handle();
    beast::error_code ec;
    net::ip::make_address(host, ec);  // ec set: a host name, not an IP address
    X509_VERIFY_PARAM* param = SSL_get0_param(ssl);
    if (!ec) {
      X509_VERIFY_PARAM_set1_ip_asc(param, host.c_str());
    } else {
      X509_VERIFY_PARAM_set1_host(param, host.c_str(), 0);
      SSL_set_tlsext_host_name(ssl, host.c_str());
    }
    bool done = false;
    tls->async_handshake(net::ssl::stream_base::client, [&](beast::error_code e) {
      ec = e;
      done = true;
    });
    run(done, "TLS handshake with");
    if (ec) {
      std::string why = ec.message();
      const long verify = SSL_get_verify_result(ssl);
      if (verify != X509_V_OK) why += std::string(" (") + X509_verify_cert_error_string(verify) + ")";
      drop();
      throw ClientError(fmt::format("TLS handshake with {}:{} failed: {}", host, port, why));
    }
  }

  template <class Message>
  void write(Message& msg) {
    bool done = false;
    beast::error_code ec;
    with_stream([&](auto& s) {
      http::async_write(s, msg, [&](beast::error_code e, std::size_t) {
        ec = e;
        done = true;
      });
    });
    run(done, "send to");
    if (ec) throw ClientError(fmt::format("send to {}:{} failed: {}", host, port, ec.message()));
  }

  void write_raw(std::string_view bytes) {
    bool done = false;
    beast::error_code ec;
    with_stream([&](auto& s) {
      net::async_write(s, net::buffer(bytes.data(), bytes.size()), [&](beast::error_code e, std::size_t) {
        ec = e;
        done = true;
      });
    });
    run(done, "send to");
    if (ec) throw ClientError(fmt::format("send to {}:{} failed: {}", host, port, ec.message()));
  }

  ClientResponse read() {
    if (!connected()) throw ClientError("not connected");
    http::response_parser<http::string_body> parser;
    parser.body_limit(256u << 20);
    bool done = false;
    beast::error_code ec;
    with_stream([&](auto& s) {
      http::async_read(s, buffer, parser, [&](beast::error_code e, std::size_t) {
        ec = e;
        done = true;
      });
    });
    run(done, "receive from");
    if (ec) {
      drop();
      throw ClientError(fmt::format("receive from {}:{} failed: {}", host, port, ec.message()));
    }
    auto res = parser.release();
    ClientResponse out;
    out.status = static_cast<int>(res.result_int());
    for (const auto& f : res) out.headers[std::string(f.name_string())] = std::string(f.value());
    out.body = std::move(res.body());
    out.keep_alive = res.keep_alive();
    if (!out.keep_alive) drop();
    return out;
  }
};

HttpClient::HttpClient(std::string host, std::uint16_t port, std::chrono::milliseconds timeout,
                       std::optional<ClientTlsOptions> tls)
    : impl_(std::make_unique<Impl>()) {
  impl_->host = std::move(host);
  impl_->port = port;
  impl_->timeout = timeout;
  if (tls) impl_->tls_ctx = client_context(*tls);
}

HttpClient HttpClient::from_url(const std::string& url, std::chrono::milliseconds timeout,
                                const ClientTlsOptions& tls) {
  const bool https = url.rfind("https://", 0) == 0;
  if (!https && url.rfind("http://", 0) != 0)
    throw ClientError("server URL must start with http:// or https://: " + url);
  std::string rest = url.substr(https ? 8 : 7);
  rest = rest.substr(0, rest.find('/'));
  std::string host = rest;
  std::string port = https ? "443" : "80";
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
  if (host.empty() || p < 1 || p > 65535) throw ClientError("server URL needs http(s)://host:port: " + url);
  return HttpClient(host, static_cast<std::uint16_t>(p), timeout,
                    https ? std::optional<ClientTlsOptions>(tls) : std::nullopt);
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
    const bool reused = impl_->is_open();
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
      impl_->drop();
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
  if (!impl_->connected()) return true;
  const auto saved = impl_->timeout;
  impl_->timeout = wait;
  bool closed = false;
  try {
    std::array<char, 4096> scratch{};
    for (;;) {
      bool done = false;
      beast::error_code ec;
      impl_->with_stream([&](auto& s) {
        s.async_read_some(net::buffer(scratch), [&](beast::error_code e, std::size_t) {
          ec = e;
          done = true;
        });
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
  impl_->drop();
  return closed;
}

void HttpClient::close() { impl_->drop(); }

int HttpClient::connects() const { return impl_->connects; }

}  // namespace fogrig::web
