// The HTTP/1.1 server: a listener and one session per connection (Boost.Beast underneath,
// kept out of this header so including it stays cheap).
//
//   fogrig::web::Api api(ctx);                                  // web/api.hpp
//   fogrig::web::Server server(api.handler(), {.port = 8080});  // own pool of options.threads
//   std::uint16_t port = server.port();                          // the bound port (port 0 = any free)
//   ...
//   server.stop();                                               // or let the destructor do it
//
// Threads: with the first constructor the server runs its own io_context on `threads` threads;
// with the second it runs on the caller's io_context (the caller runs it). Every connection
// has its own strand; the handler is called on an io thread, one request at a time per
// connection but concurrently across connections, so it must be thread-safe.
// Per connection: each request must arrive completely within read_timeout (also the idle
// keep-alive limit); a body over body_limit gets 413, headers over header_limit 431, a
// malformed request 400, and the connection is then closed. Keep-alive and pipelining are
// supported; at most queue_limit responses wait per connection before reading pauses.
// Connections: at most max_connections open at once and max_connections_per_address from one
// peer address; a connection over either cap gets a 503 "too_many_connections" and is closed at
// once (so idle or trickling clients cannot exhaust the file descriptors; the read timeout cuts
// them). The total cap is also kept below the process's open-file limit (RLIMIT_NOFILE, whose
// soft limit the server raises towards the hard limit when it needs more). When accept() fails
// (e.g. EMFILE) the listener retries after 50 ms instead of spinning.
// TLS: with options.tls every connection is TLS (web/tls.hpp: the policy, the errors). The
// handshake must complete within read_timeout, every limit above holds over TLS, and a client
// speaking plain HTTP (or an old TLS version) is closed after the failed handshake.
// reload_tls() swaps the certificate for new connections; open ones keep theirs.
// Errors: the constructors throw std::system_error naming the address when it cannot bind,
// TlsError (web/tls.hpp) for a bad certificate, key or CA file.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "web/router.hpp"
#include "web/tls.hpp"

namespace boost::asio {
class io_context;
}

namespace fogrig::web {

struct ServerOptions {
  std::string bind_address = "127.0.0.1";  // IPv4 or IPv6 literal
  std::uint16_t port = 0;                  // 0 = pick a free port (see Server::port())
  int threads = 2;                         // own pool only
  std::chrono::milliseconds read_timeout{30'000};
  std::chrono::milliseconds write_timeout{30'000};
  std::size_t body_limit = 1 << 20;                 // bytes
  std::size_t header_limit = 16 << 10;              // bytes
  std::size_t queue_limit = 8;                      // pipelined responses per connection
  std::size_t max_connections = 1024;               // open at once (all peers)
  std::size_t max_connections_per_address = 128;    // open at once from one peer address
  std::chrono::milliseconds shutdown_grace{5'000};  // then slow connections are cut
  std::string server_name = "fogrig";
  std::optional<TlsOptions> tls;  // nullopt: plain HTTP
};

struct ServerStats {
  std::uint64_t connections = 0;  // accepted so far
  std::uint64_t requests = 0;     // handled so far (including error responses)
  std::size_t open_connections = 0;
  std::uint64_t rejected = 0;       // refused (503) over a connection cap
  std::size_t max_connections = 0;  // the total cap in effect (after the open-file limit)
};

class Server {
 public:
  Server(Handler handler, ServerOptions options = {});
  Server(boost::asio::io_context& ioc, Handler handler, ServerOptions options = {});
  ~Server();  // stop()
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  std::uint16_t port() const;  // the bound port
  std::string url() const;     // "http://127.0.0.1:PORT" ("https://…" with TLS)
  bool tls() const;

  // Re-reads the TLS certificate and key (a no-op without TLS); returns the new certificate's
  // description (web/tls.hpp describe_certificate). Throws TlsError and keeps the old
  // certificate when a file is bad. Thread-safe.
  std::string reload_tls();

  // Graceful shutdown: stops accepting, closes idle connections, lets requests in flight get
  // their response (sent with Connection: close), cuts what is left after shutdown_grace, and
  // waits for handlers still running. Idempotent. Called on a thread of the io_context it
  // only initiates all that (it cannot wait for itself).
  void stop();
  ServerStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fogrig::web
