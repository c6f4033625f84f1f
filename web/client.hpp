// A small blocking HTTP/1.1 client for fogrig's own API (the virtual operator, tests), over
// plain HTTP or TLS.
//
//   web::HttpClient c = web::HttpClient::from_url("http://127.0.0.1:8080");
//   auto r = c.get("/api/v1/runs?limit=5");   // r.status, r.json()
//   auto s = web::HttpClient::from_url("https://127.0.0.1:8443", 10s, {"ca.pem"});
//
// TLS: the server's certificate must chain to ca_file (the system's CAs when it is empty) and
// name the host (an IP address is checked against the certificate's IP entries); a failed
// check is a ClientError "TLS handshake with HOST:PORT failed: certificate verify failed …".
// cert_file/key_file: a client certificate for a server that requires one (mutual TLS).
// One connection, kept alive across requests and reopened when the server closed it (counted
// by connects()). Every operation has the client's timeout; errors throw ClientError naming
// what failed (connect, send, receive, timeout). Not thread-safe: one client per thread.
// send_raw()/read_response()/wait_closed() write and read the socket directly, for tests of
// malformed or slow requests.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

#include "web/http.hpp"

namespace fogrig::web {

class ClientError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct ClientResponse {
  int status = 0;
  Headers headers;
  std::string body;
  bool keep_alive = false;
  // The body as JSON; throws ClientError when it does not parse.
  nlohmann::json json() const;
  std::string header(const std::string& name) const;
};

struct ClientTlsOptions {
  std::string ca_file;    // PEM CA(s) the server's certificate must chain to; "" = the system's
  std::string cert_file;  // PEM client certificate (mutual TLS); "" = none
  std::string key_file;   // its private key
};

class HttpClient {
 public:
  // `tls` set: the connection is TLS (throws ClientError when a file cannot be loaded).
  HttpClient(std::string host, std::uint16_t port,
             std::chrono::milliseconds timeout = std::chrono::seconds(10),
             std::optional<ClientTlsOptions> tls = std::nullopt);
  // "http://host:port" or "https://host:port" (TLS with `tls`; a path after it is ignored);
  // throws ClientError on another form.
  static HttpClient from_url(const std::string& url,
                             std::chrono::milliseconds timeout = std::chrono::seconds(10),
                             const ClientTlsOptions& tls = {});
  ~HttpClient();
  HttpClient(HttpClient&&) noexcept;
  HttpClient& operator=(HttpClient&&) noexcept;

  // Sent as `Authorization: Bearer TOKEN` with every request() from now on ("" = none); a
  // header passed to request() overrides it.
  void set_bearer_token(std::string token);

  ClientResponse request(const std::string& method, const std::string& target, const std::string& body = {},
                         const Headers& headers = {});
  ClientResponse get(const std::string& target) { return request("GET", target); }
  ClientResponse post(const std::string& target, const nlohmann::json& body) {
    return request("POST", target, body.dump(), {{"Content-Type", std::string(kJsonContentType)}});
  }

  void send_raw(std::string_view bytes);  // connects first if needed
  ClientResponse read_response();         // reads one response from the connection
  // True when the server closes the connection within `wait` (reads and discards until then).
  bool wait_closed(std::chrono::milliseconds wait);
  void close();

  int connects() const;  // connections opened so far

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fogrig::web
