// Internal to web/: one HTTP connection (Beast advanced-server "session" layer), over plain TCP
// or TLS: Session<PlainStream> and Session<TlsStream> are one code path (session.cpp), the TLS
// one adds the handshake (cut at read_timeout like a request) and the TLS close.
// Not a public header: it pulls in Boost.Beast. See web/server.hpp for the contract.
#pragma once

#include <array>
#include <atomic>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/ssl.hpp>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <type_traits>
#include <vector>

#include "web/server.hpp"
#include "web/tls.hpp"

namespace fogrig::web::detail {

// What the server needs of a session of either stream type.
class SessionBase {
 public:
  virtual ~SessionBase() = default;
  virtual void begin_shutdown() = 0;  // thread-safe: close when idle, else after the response in flight
  virtual void force_close() = 0;     // thread-safe: close now
};

using PlainStream = boost::beast::tcp_stream;
using TlsStream = boost::beast::ssl_stream<boost::beast::tcp_stream>;

// The request as the handler layer sees it (web/http.hpp), from a parsed Beast request: the
// target split and percent-decoded, every header, the peer's address; then the handler's
// response. A bad target is a 400, a handler's HttpError its JSON error, any other exception a
// logged 500 "internal". Used by Session and by fuzz/fuzz_http_request.cpp.
web::Response respond(const Handler& handler,
                      boost::beast::http::request<boost::beast::http::string_body>&& req,
                      const std::string& remote_address);

// The peer's IP address as text (IPv4-mapped IPv6 as IPv4); "" when the socket has none.
std::string peer_address(const boost::asio::ip::tcp::socket& socket);

// The error reply for a read error of the request parser: 413 (body over body_limit), 431
// (header over header_limit) or 400 (malformed HTTP); nullopt for a transport error (timeout,
// reset, end of stream), after which the connection just closes.
struct ParseErrorReply {
  int status;
  const char* code;
  std::string message;
};
std::optional<ParseErrorReply> parse_error_reply(const boost::beast::error_code& ec,
                                                 const ServerOptions& options);

// State shared by the listener, the sessions and Server::stop(); sessions hold it by
// shared_ptr so they may outlive the Server object on a caller's io_context.
struct ServerShared {
  Handler handler;
  ServerOptions options;
  std::atomic<bool> stopping{false};
  std::atomic<std::uint64_t> connections{0};
  std::atomic<std::uint64_t> requests{0};
  std::atomic<std::uint64_t> rejected{0};
  std::size_t max_connections = 0;        // in effect: options.max_connections within RLIMIT_NOFILE
  std::shared_ptr<TlsContextHolder> tls;  // null: plain HTTP

  std::mutex mutex;
  std::condition_variable changed;  // a session ended or a handler returned
  std::map<std::uint64_t, std::weak_ptr<SessionBase>> sessions;
  std::uint64_t next_session = 0;
  int handlers_running = 0;
  std::size_t admitted = 0;                        // connections counted against the caps
  std::map<std::string, std::size_t> per_address;  // of them, by peer address

  // Counts a new connection from `address` against the caps; false = over a cap (not counted).
  bool admit(const std::string& address);
  void release(const std::string& address);

  std::uint64_t add(std::weak_ptr<SessionBase> s);
  void remove(std::uint64_t id);
  std::size_t open_sessions();
  std::vector<std::shared_ptr<SessionBase>> live_sessions();
};

template <class Stream>
class Session : public SessionBase, public std::enable_shared_from_this<Session<Stream>> {
 public:
  using Response = boost::beast::http::response<boost::beast::http::string_body>;
  static constexpr bool kTls = std::is_same_v<Stream, TlsStream>;

  // `remote_address` has been admitted (ServerShared::admit); the session releases it. A TLS
  // session keeps `ctx` (the server's context when it was accepted) for its whole life.
  Session(boost::asio::ip::tcp::socket&& socket, std::shared_ptr<boost::asio::ssl::context> ctx,
          std::shared_ptr<ServerShared> shared, std::string remote_address);
  ~Session() override;
  void run();  // registers with `shared`, then (TLS) the handshake, then reading
  void begin_shutdown() override;
  void force_close() override;

 private:
  using std::enable_shared_from_this<Session<Stream>>::shared_from_this;
  using std::enable_shared_from_this<Session<Stream>>::weak_from_this;
  boost::beast::tcp_stream& lowest() { return boost::beast::get_lowest_layer(stream_); }
  void on_handshake(boost::beast::error_code ec);
  void do_read();
  void on_read(boost::beast::error_code ec, std::size_t bytes);
  void handle_request();
  void reply_error(int status, const char* code, const std::string& message);
  void queue_response(Response res);
  void maybe_read();
  void do_write();
  void on_write(bool close, boost::beast::error_code ec, std::size_t bytes);
  void close_gracefully();
  void drain(std::size_t drained);
  void close_now();
  bool idle() const;
  // Streamed responses (server-sent events, web/http.hpp StreamSource).
  void start_stream(const web::Response& resp, unsigned version);
  void stream_pump();
  void stream_write(std::string text, bool last);
  void arm_heartbeat();

  std::shared_ptr<boost::asio::ssl::context> ctx_;  // null for a plain session
  Stream stream_;
  boost::beast::flat_buffer buffer_;
  std::optional<boost::beast::http::request_parser<boost::beast::http::string_body>> parser_;
  std::deque<Response> queue_;
  std::shared_ptr<ServerShared> shared_;
  std::uint64_t id_ = 0;
  std::string remote_address_;
  bool registered_ = false;
  bool reading_ = false;
  bool stopping_ = false;
  bool closed_ = false;
  bool no_more_reads_ = false;  // a response closes the connection: read no further request
  bool linger_ = false;         // drain the client's unread bytes before closing (after 413/431/400)
  std::array<char, 16384> drain_buffer_{};
  std::shared_ptr<StreamSource> stream_source_;
  std::optional<boost::asio::steady_timer> heartbeat_timer_;
  std::string stream_out_;
  bool stream_writing_ = false;
  bool stream_closing_ = false;  // the closing text is written or being written
};

}  // namespace fogrig::web::detail
