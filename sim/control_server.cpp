#include "sim/control_server.hpp"

// clang-format off
#include <utility>  // before Asio: Boost 1.74 awaitable.hpp uses std::exchange
// clang-format on
#include <fmt/format.h>

#include <boost/asio.hpp>
#include <istream>
#include <vector>

namespace fogrig::sim {

namespace asio = boost::asio;
using asio::ip::tcp;
using nlohmann::json;

namespace {

class Session : public std::enable_shared_from_this<Session> {
 public:
  Session(ControlServer& owner, tcp::socket socket) : owner_(owner), socket_(std::move(socket)) {}
  void start() { read(); }
  void close() {
    boost::system::error_code ec;
    socket_.shutdown(tcp::socket::shutdown_both, ec);
    socket_.close(ec);
  }

 private:
  void read() {
    asio::async_read_until(
        socket_, buf_, '\n', [self = shared_from_this()](boost::system::error_code ec, std::size_t n) {
          if (ec == asio::error::not_found) {  // the buffer is full and holds no line end
            self->out_ = json{{"ok", false},
                              {"error", fmt::format("request line longer than {} bytes", kControlMaxLine)}}
                             .dump() +
                         "\n";
            asio::async_write(self->socket_, asio::buffer(self->out_),
                              [self](boost::system::error_code, std::size_t) { self->close(); });
            return;
          }
          if (ec) return;
          std::string line(asio::buffers_begin(self->buf_.data()),
                           asio::buffers_begin(self->buf_.data()) + static_cast<std::ptrdiff_t>(n));
          self->buf_.consume(n);
          line.pop_back();  // '\n'
          if (!line.empty() && line.back() == '\r') line.pop_back();
          if (line.find_first_not_of(" \t") == std::string::npos)
            return self->read();  // blank lines are ignored
          self->out_ = self->owner_.handle_line(line) + "\n";
          asio::async_write(self->socket_, asio::buffer(self->out_),
                            [self](boost::system::error_code wec, std::size_t) {
                              if (!wec) self->read();
                            });
        });
  }

  ControlServer& owner_;
  tcp::socket socket_;
  asio::streambuf buf_{kControlMaxLine + 1};
  std::string out_;
};

}  // namespace

struct ControlServer::Impl {
  asio::io_context io;
  tcp::acceptor acceptor{io};
  std::vector<std::weak_ptr<Session>> sessions;  // io thread only
  bool stopped = false;

  void accept(ControlServer& owner) {
    acceptor.async_accept([this, &owner](boost::system::error_code ec, tcp::socket s) {
      if (ec) return;
      boost::system::error_code ignored;
      s.set_option(tcp::no_delay(true), ignored);
      auto session = std::make_shared<Session>(owner, std::move(s));
      std::erase_if(sessions, [](const std::weak_ptr<Session>& w) { return w.expired(); });
      sessions.push_back(session);
      session->start();
      accept(owner);
    });
  }
};

ControlServer::ControlServer(const std::string& host, int port, Handler handler)
    : impl_(std::make_unique<Impl>()), handler_(std::move(handler)), host_(host) {
  try {
    const tcp::endpoint ep(asio::ip::make_address(host), static_cast<unsigned short>(port));
    impl_->acceptor.open(ep.protocol());
    impl_->acceptor.set_option(tcp::acceptor::reuse_address(true));
    impl_->acceptor.bind(ep);
    impl_->acceptor.listen();
    port_ = impl_->acceptor.local_endpoint().port();
  } catch (const boost::system::system_error& e) {
    throw std::runtime_error(
        fmt::format("control endpoint: cannot listen on {}:{}: {}", host, port, e.code().message()));
  }
  impl_->accept(*this);
  thread_ = std::thread([this] { impl_->io.run(); });
}

ControlServer::~ControlServer() { stop(); }

void ControlServer::stop() {
  if (!thread_.joinable()) return;
  asio::post(impl_->io, [this] {
    boost::system::error_code ec;
    impl_->acceptor.close(ec);
    for (auto& w : impl_->sessions)
      if (auto s = w.lock()) s->close();
    impl_->sessions.clear();
  });
  // Let the closes run their handlers, then end the loop (a session holds no work of its own).
  asio::post(impl_->io, [this] { impl_->io.stop(); });
  thread_.join();
}

std::string ControlServer::handle_line(const std::string& line) {
  ++requests_;
  json reply;
  try {
    json request;
    try {
      request = json::parse(line);
    } catch (const json::parse_error& e) {
      throw ControlError(fmt::format("request is not valid JSON: {}", e.what()));
    }
    if (!request.is_object()) throw ControlError("request must be a JSON object, e.g. {\"op\":\"state\"}");
    reply = handler_(request);
    if (!reply.is_object()) reply = json::object();
    reply["ok"] = true;
  } catch (const std::exception& e) {
    reply = json{{"ok", false}, {"error", e.what()}};
  }
  return reply.dump(-1, ' ', false, json::error_handler_t::replace);
}

}  // namespace fogrig::sim
