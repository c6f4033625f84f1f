#include "web/session.hpp"

// GCC's -Wnull-dereference fires inside inlined Boost.Asio internals (scheduler.ipp) at -O2;
// it is a false positive in a system header that pragmas around the #include cannot reach.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/write.hpp>

namespace fogrig::web::detail {

namespace beast = boost::beast;
namespace http = boost::beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;

// --- ServerShared ---------------------------------------------------------------------------

std::uint64_t ServerShared::add(std::weak_ptr<Session> s) {
  std::lock_guard lock(mutex);
  const auto id = ++next_session;
  sessions.emplace(id, std::move(s));
  return id;
}

void ServerShared::remove(std::uint64_t id) {
  {
    std::lock_guard lock(mutex);
    sessions.erase(id);
  }
  changed.notify_all();
}

std::size_t ServerShared::open_sessions() {
  std::lock_guard lock(mutex);
  return sessions.size();
}

bool ServerShared::admit(const std::string& address) {
  std::lock_guard lock(mutex);
  auto& n = per_address[address];
  if (admitted >= max_connections || n >= options.max_connections_per_address) {
    if (n == 0) per_address.erase(address);
    return false;
  }
  ++n;
  ++admitted;
  return true;
}

void ServerShared::release(const std::string& address) {
  std::lock_guard lock(mutex);
  --admitted;
  const auto it = per_address.find(address);
  if (it != per_address.end() && --it->second == 0) per_address.erase(it);
}

std::vector<std::shared_ptr<Session>> ServerShared::live_sessions() {
  std::lock_guard lock(mutex);
  std::vector<std::shared_ptr<Session>> out;
  for (auto& [id, weak] : sessions) {
    if (auto s = weak.lock()) out.push_back(std::move(s));
  }
  return out;
}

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

bool is_http_parse_error(const beast::error_code& ec) {
  return ec.category() == make_error_code(http::error::bad_target).category();
}

}  // namespace

web::Response respond(const Handler& handler, http::request<http::string_body>&& req,
                      const std::string& remote_address) {
  try {
    Request r = Request::from_target(std::string(req.method_string()), std::string(req.target()),
                                     std::move(req.body()));
    for (const auto& field : req) r.headers[std::string(field.name_string())] = std::string(field.value());
    r.remote_address = remote_address;
    return handler(r);
  } catch (const HttpError& e) {
    return error_response(e);
  } catch (const std::exception& e) {
    spdlog::error("web: handler failed on {} {}: {}", std::string(req.method_string()),
                  std::string(req.target()), e.what());
    return error_response(500, "internal", e.what());
  }
}

std::optional<ParseErrorReply> parse_error_reply(const beast::error_code& ec, const ServerOptions& options) {
  if (ec == http::error::end_of_stream || ec == http::error::partial_message || ec == http::error::need_more)
    return std::nullopt;  // the client left (mid-request or between requests)
  if (ec == http::error::body_limit)
    return ParseErrorReply{
        413, "payload_too_large",
        "request body exceeds the limit of " + std::to_string(options.body_limit) + " bytes"};
  if (ec == http::error::header_limit)
    return ParseErrorReply{
        431, "header_too_large",
        "request header exceeds the limit of " + std::to_string(options.header_limit) + " bytes"};
  if (is_http_parse_error(ec))
    return ParseErrorReply{400, "bad_request", "malformed HTTP request: " + ec.message()};
  return std::nullopt;
}

std::string peer_address(const tcp::socket& socket) {
  beast::error_code ec;
  const auto peer = socket.remote_endpoint(ec);
  if (ec) return {};
  const auto a = peer.address();
  return a.is_v6() && a.to_v6().is_v4_mapped()
             ? net::ip::make_address_v4(net::ip::v4_mapped, a.to_v6()).to_string()
             : a.to_string();
}

Session::Session(tcp::socket&& socket, std::shared_ptr<ServerShared> shared, std::string remote_address)
    : stream_(std::move(socket)), shared_(std::move(shared)), remote_address_(std::move(remote_address)) {}

Session::~Session() {
  shared_->release(remote_address_);
  if (registered_) shared_->remove(id_);
}

void Session::run() {
  id_ = shared_->add(weak_from_this());
  registered_ = true;
  ++shared_->connections;
  net::dispatch(stream_.get_executor(), [self = shared_from_this()] {
    if (self->shared_->stopping) return self->close_now();
    self->do_read();
  });
}

void Session::begin_shutdown() {
  net::post(stream_.get_executor(), [self = shared_from_this()] {
    self->stopping_ = true;
    if (self->stream_source_) return self->stream_pump();  // writes the closing event, then closes
    if (self->idle()) self->close_now();
  });
}

void Session::force_close() {
  net::post(stream_.get_executor(), [self = shared_from_this()] { self->close_now(); });
}

// Idle: nothing to answer, and no byte of a next request received.
bool Session::idle() const {
  const bool partial = reading_ && parser_ && parser_->got_some();
  return queue_.empty() && !partial && buffer_.size() == 0;
}

void Session::do_read() {
  if (closed_ || reading_) return;
  parser_.emplace();
  parser_->body_limit(shared_->options.body_limit);
  parser_->header_limit(static_cast<std::uint32_t>(shared_->options.header_limit));
  // The whole request (and the keep-alive idle time before it) must fit in read_timeout:
  // a client trickling a request byte by byte is cut off. (tcp_stream applies an expiry only
  // to the direction not already pending, so this leaves a write in progress alone.)
  stream_.expires_after(shared_->options.read_timeout);
  reading_ = true;
  http::async_read(stream_, buffer_, *parser_,
                   beast::bind_front_handler(&Session::on_read, shared_from_this()));
}

void Session::on_read(beast::error_code ec, std::size_t /*bytes*/) {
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

void Session::handle_request() {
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
void Session::maybe_read() {
  if (!reading_ && !closed_ && !stopping_ && !no_more_reads_ &&
      queue_.size() < shared_->options.queue_limit) {
    do_read();
  }
}

void Session::reply_error(int status, const char* code, const std::string& message) {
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

void Session::queue_response(Response res) {
  queue_.push_back(std::move(res));
  if (queue_.size() == 1) do_write();
}

void Session::do_write() {
  stream_.expires_after(shared_->options.write_timeout);
  const bool close = queue_.front().need_eof();
  http::async_write(stream_, queue_.front(),
                    beast::bind_front_handler(&Session::on_write, shared_from_this(), close));
}

void Session::on_write(bool close, beast::error_code ec, std::size_t /*bytes*/) {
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
// a reset that could destroy the response before the client reads it.
void Session::close_gracefully() {
  beast::error_code ec;
  stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
  if (!linger_ || ec) return close_now();
  stream_.expires_after(std::chrono::seconds(2));
  drain(0);
}

void Session::drain(std::size_t drained) {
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
void Session::start_stream(const web::Response& resp, unsigned version) {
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
  stream_.socket().async_read_some(net::buffer(drain_buffer_),
                                   [self = shared_from_this()](beast::error_code, std::size_t) {
                                     self->close_now();  // the client left (or sent something: not allowed)
                                   });
  std::weak_ptr<Session> weak = weak_from_this();
  stream_source_->start([weak, ex = stream_.get_executor()] {
    net::post(ex, [weak] {
      if (auto self = weak.lock()) self->stream_pump();
    });
  });
  stream_writing_ = true;
  stream_write(std::move(stream_out_), false);
}

void Session::stream_pump() {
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

void Session::stream_write(std::string text, bool last) {
  stream_out_ = std::move(text);
  stream_.expires_after(shared_->options.write_timeout);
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

void Session::arm_heartbeat() {
  heartbeat_timer_->expires_after(stream_source_->heartbeat_interval());
  heartbeat_timer_->async_wait([self = shared_from_this()](beast::error_code ec) {
    if (ec || self->closed_ || self->stream_writing_ || self->stream_closing_) return;
    self->stream_writing_ = true;
    self->stream_write(self->stream_source_->heartbeat(), false);
  });
}

void Session::close_now() {
  if (closed_) return;
  closed_ = true;
  if (heartbeat_timer_) heartbeat_timer_->cancel();
  beast::error_code ec;
  stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
  stream_.close();
}

}  // namespace fogrig::web::detail
