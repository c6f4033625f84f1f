#include "web/session.hpp"

// GCC's -Wnull-dereference fires inside inlined Boost.Asio internals (scheduler.ipp) at -O2;
// it is a false positive in a system header that pragmas around the #include cannot reach.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/write.hpp>
#include <type_traits>

namespace fogrig::web::detail {

namespace beast = boost::beast;
namespace http = boost::beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;

// --- Session --------------------------------------------------------------------------------

namespace {

// Counts a running handler so that Server::stop() can wait for it.
class HandlerScope {
 public:
  explicit HandlerScope(ServerShared& s) : s_(s) {
    std::lock_guard lock(s_.mutex);
    ++s_.handlers_running;
  }
  ~HandlerScope() {
    {
      std::lock_guard lock(s_.mutex);
      --s_.handlers_running;
    }
    s_.changed.notify_all();
  }
  HandlerScope(const HandlerScope&) = delete;
  HandlerScope& operator=(const HandlerScope&) = delete;

 private:
  ServerShared& s_;
};

}  // namespace

namespace {

// Guaranteed copy elision: the stream is built in place (an ssl_stream needs its context).
template <class Stream>
Stream make_stream(tcp::socket&& socket, net::ssl::context* ctx) {
  if constexpr (std::is_same_v<Stream, TlsStream>) {
    return Stream(std::move(socket), *ctx);
  } else {
    return Stream(std::move(socket));
  }
}

}  // namespace

template <class Stream>
Session<Stream>::Session(tcp::socket&& socket, std::shared_ptr<net::ssl::context> ctx,
                         std::shared_ptr<ServerShared> shared, std::string remote_address)
    : ctx_(std::move(ctx)),
      stream_(make_stream<Stream>(std::move(socket), ctx_.get())),
      shared_(std::move(shared)),
      remote_address_(std::move(remote_address)) {}

template <class Stream>
Session<Stream>::~Session() {
  shared_->release(remote_address_);
  if (registered_) shared_->remove(id_);
}

template <class Stream>
void Session<Stream>::run() {
  id_ = shared_->add(weak_from_this());
  registered_ = true;
  ++shared_->connections;
  net::dispatch(stream_.get_executor(), [self = shared_from_this()] {
    if (self->shared_->stopping) return self->close_now();
    if constexpr (kTls) {
      // A TLS response goes out as several records (16 KiB each): without TCP_NODELAY the
      // last one would wait for the client's delayed ACK (40 ms) behind Nagle's algorithm.
      beast::error_code ignored;
      self->lowest().socket().set_option(tcp::no_delay(true), ignored);
      // A handshake that never completes is cut like a request that never does.
      self->lowest().expires_after(self->shared_->options.read_timeout);
      self->stream_.async_handshake(net::ssl::stream_base::server,
                                    beast::bind_front_handler(&Session<Stream>::on_handshake, self));
    } else {
      self->do_read();
    }
  });
}

template <class Stream>
void Session<Stream>::on_handshake(beast::error_code ec) {
  if (closed_) return;
  if (ec) {
    // Plain HTTP on the TLS port, a stalled or refused handshake (protocol version, no client
    // certificate): the connection just closes.
    spdlog::debug("web: connection {} from {}: TLS handshake failed: {}", id_, remote_address_, ec.message());
    return close_now();
  }
  if (shared_->stopping || stopping_) return close_now();
  do_read();
}

template <class Stream>
void Session<Stream>::begin_shutdown() {
  net::post(stream_.get_executor(), [self = shared_from_this()] {
    self->stopping_ = true;
    if (self->stream_source_) return self->stream_pump();  // writes the closing event, then closes
    if (self->idle()) self->close_now();
  });
}

template <class Stream>
void Session<Stream>::force_close() {
  net::post(stream_.get_executor(), [self = shared_from_this()] { self->close_now(); });
}

// Idle: nothing to answer, and no byte of a next request received.
template <class Stream>
bool Session<Stream>::idle() const {
  const bool partial = reading_ && parser_ && parser_->got_some();
  return queue_.empty() && !partial && buffer_.size() == 0;
}

template <class Stream>
void Session<Stream>::do_read() {
  if (closed_ || reading_) return;
  parser_.emplace();
  parser_->body_limit(shared_->options.body_limit);
  parser_->header_limit(static_cast<std::uint32_t>(shared_->options.header_limit));
  // The whole request (and the keep-alive idle time before it) must fit in read_timeout:
  // a client trickling a request byte by byte is cut off. (tcp_stream applies an expiry only
  // to the direction not already pending, so this leaves a write in progress alone.)
  lowest().expires_after(shared_->options.read_timeout);
  reading_ = true;
  http::async_read(stream_, buffer_, *parser_,
                   beast::bind_front_handler(&Session<Stream>::on_read, shared_from_this()));
}

template <class Stream>
void Session<Stream>::on_read(beast::error_code ec, std::size_t /*bytes*/) {
  reading_ = false;
  if (closed_) return;
  if (ec == http::error::end_of_stream || ec == http::error::partial_message) {
    // The client closed its side; answer what is queued, then close.
    stopping_ = true;
    if (queue_.empty()) close_gracefully();
    return;
  }
  if (ec == beast::error::timeout) {
    spdlog::debug("web: connection {} read timeout", id_);
    return close_now();
  }
  if (auto reply = parse_error_reply(ec, shared_->options))
    return reply_error(reply->status, reply->code, reply->message);
  if (ec) {
    if (ec != net::error::operation_aborted) spdlog::debug("web: connection {} read: {}", id_, ec.message());
    return close_now();
  }
  handle_request();
}

template <class Stream>
void Session<Stream>::handle_request() {
  auto req = parser_->release();
  web::Response resp;
  const unsigned version = req.version();
  const bool client_keep_alive = req.keep_alive();
  {
    HandlerScope scope(*shared_);
    resp = respond(shared_->handler, std::move(req), remote_address_);
  }
  ++shared_->requests;
  if (resp.stream) return start_stream(resp, version);
  // Decided after the handler: a stop() that came while it ran closes this connection.
  const bool keep_alive = client_keep_alive && !stopping_ && !shared_->stopping;

  Response res{static_cast<http::status>(resp.status), version};
  res.set(http::field::server, shared_->options.server_name);
  res.set(http::field::content_type, resp.content_type);
  for (const auto& [name, value] : resp.headers) res.set(name, value);
  res.body() = std::move(resp.body);
  res.keep_alive(keep_alive);
  res.prepare_payload();
  if (!keep_alive) no_more_reads_ = true;
  queue_response(std::move(res));
  maybe_read();
}

// Pipelining: read the next request while earlier responses are written, until the queue is
// full (resumed from on_write) or the connection is to close.
template <class Stream>
void Session<Stream>::maybe_read() {
  if (!reading_ && !closed_ && !stopping_ && !no_more_reads_ &&
      queue_.size() < shared_->options.queue_limit) {
    do_read();
  }
}

template <class Stream>
void Session<Stream>::reply_error(int status, const char* code, const std::string& message) {
  const web::Response resp = error_response(status, code, message);
  Response res{static_cast<http::status>(status), 11};
  res.set(http::field::server, shared_->options.server_name);
  res.set(http::field::content_type, resp.content_type);
  res.body() = resp.body;
  res.keep_alive(false);
  res.prepare_payload();
  linger_ = true;
  no_more_reads_ = true;
  ++shared_->requests;
  queue_response(std::move(res));
}

template <class Stream>
void Session<Stream>::queue_response(Response res) {
  queue_.push_back(std::move(res));
  if (queue_.size() == 1) do_write();
}

template <class Stream>
void Session<Stream>::do_write() {
  lowest().expires_after(shared_->options.write_timeout);
  const bool close = queue_.front().need_eof();
  http::async_write(stream_, queue_.front(),
                    beast::bind_front_handler(&Session<Stream>::on_write, shared_from_this(), close));
}

template <class Stream>
void Session<Stream>::on_write(bool close, beast::error_code ec, std::size_t /*bytes*/) {
  if (closed_) return;
  if (ec) {
    spdlog::debug("web: connection {} write: {}", id_, ec.message());
    return close_now();
  }
  queue_.pop_front();
  if (close) return close_gracefully();
  if (!queue_.empty()) {
    maybe_read();
    return do_write();
  }
  if (stopping_) return close_gracefully();
  maybe_read();
}

// Half-close so the client sees the end of the response; after an error reply also drain
// (briefly) what the client is still sending, so its unread bytes do not turn our close into
// a reset that could destroy the response before the client reads it. Over TLS the end is
// the close_notify alert, and the wait for the client's (OpenSSL discards data that arrives
// meanwhile) is the drain.
template <class Stream>
void Session<Stream>::close_gracefully() {
  if constexpr (kTls) {
    lowest().expires_after(std::chrono::seconds(linger_ ? 2 : 1));
    stream_.async_shutdown([self = shared_from_this()](beast::error_code) { self->close_now(); });
  } else {
    beast::error_code ec;
    lowest().socket().shutdown(tcp::socket::shutdown_send, ec);
    if (!linger_ || ec) return close_now();
    lowest().expires_after(std::chrono::seconds(2));
    drain(0);
  }
}

template <class Stream>
void Session<Stream>::drain(std::size_t drained) {
  if (closed_) return;
  if (drained > 4 * shared_->options.body_limit + (1 << 20)) return close_now();
  stream_.async_read_some(net::buffer(drain_buffer_),
                          [self = shared_from_this(), drained](beast::error_code ec, std::size_t n) {
                            if (ec) return self->close_now();
                            self->drain(drained + n);
                          });
}

// --- streamed responses ---------------------------------------------------------------------
// The head goes out with Connection: close and no length (the body ends when the connection
// does). No further request is read; a read on the raw socket only notices the client leaving.
template <class Stream>
void Session<Stream>::start_stream(const web::Response& resp, unsigned version) {
  no_more_reads_ = true;
  stream_source_ = resp.stream;
  std::string head =
      fmt::format("HTTP/{}.{} {} {}\r\nServer: {}\r\nContent-Type: {}\r\n", version / 10, version % 10,
                  resp.status, std::string(http::obsolete_reason(static_cast<http::status>(resp.status))),
                  shared_->options.server_name, resp.content_type);
  for (const auto& [name, value] : resp.headers) head += name + ": " + value + "\r\n";
  head += "Cache-Control: no-cache\r\nConnection: close\r\n\r\n";
  stream_out_ = std::move(head);
  heartbeat_timer_.emplace(stream_.get_executor());
  auto client_left = [self = shared_from_this()](beast::error_code, std::size_t) {
    self->close_now();  // the client left (or sent something: not allowed)
  };
  if constexpr (kTls) {
    lowest().expires_never();  // the writes set their own expiry; this read waits for the client
    stream_.async_read_some(net::buffer(drain_buffer_), std::move(client_left));
  } else {
    lowest().socket().async_read_some(net::buffer(drain_buffer_), std::move(client_left));
  }
  std::weak_ptr<Session<Stream>> weak = weak_from_this();
  stream_source_->start([weak, ex = stream_.get_executor()] {
    net::post(ex, [weak] {
      if (auto self = weak.lock()) self->stream_pump();
    });
  });
  stream_writing_ = true;
  stream_write(std::move(stream_out_), false);
}

template <class Stream>
void Session<Stream>::stream_pump() {
  if (closed_ || stream_writing_ || stream_closing_) return;
  std::string text = stream_source_->take();
  if (stopping_ || shared_->stopping || stream_source_->finished()) {
    stream_closing_ = true;
    text += stream_source_->closing();
    stream_writing_ = true;
    return stream_write(std::move(text), true);
  }
  if (text.empty()) return;
  stream_writing_ = true;
  stream_write(std::move(text), false);
}

template <class Stream>
void Session<Stream>::stream_write(std::string text, bool last) {
  stream_out_ = std::move(text);
  lowest().expires_after(shared_->options.write_timeout);
  net::async_write(stream_, net::buffer(stream_out_),
                   [self = shared_from_this(), last](beast::error_code ec, std::size_t) {
                     self->stream_writing_ = false;
                     if (self->closed_) return;
                     if (ec) {
                       spdlog::debug("web: connection {} stream write: {}", self->id_, ec.message());
                       return self->close_now();
                     }
                     if (last) return self->close_gracefully();
                     self->arm_heartbeat();
                     self->stream_pump();
                   });
}

template <class Stream>
void Session<Stream>::arm_heartbeat() {
  heartbeat_timer_->expires_after(stream_source_->heartbeat_interval());
  heartbeat_timer_->async_wait([self = shared_from_this()](beast::error_code ec) {
    if (ec || self->closed_ || self->stream_writing_ || self->stream_closing_) return;
    self->stream_writing_ = true;
    self->stream_write(self->stream_source_->heartbeat(), false);
  });
}

template <class Stream>
void Session<Stream>::close_now() {
  if (closed_) return;
  closed_ = true;
  if (heartbeat_timer_) heartbeat_timer_->cancel();
  beast::error_code ec;
  lowest().socket().shutdown(tcp::socket::shutdown_both, ec);
  lowest().close();
}

template class Session<PlainStream>;
template class Session<TlsStream>;

}  // namespace fogrig::web::detail
