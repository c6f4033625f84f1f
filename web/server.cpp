#include "web/server.hpp"

// GCC's -Wnull-dereference fires inside inlined Boost.Asio internals (scheduler.ipp) at -O2;
// it is a false positive in a system header that pragmas around the #include cannot reach.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <sys/resource.h>

#include <algorithm>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/asio/write.hpp>
#include <future>
#include <optional>
#include <system_error>
#include <thread>
#include <vector>

#include "web/session.hpp"

namespace fogrig::web {

namespace beast = boost::beast;
namespace net = boost::asio;
using tcp = net::ip::tcp;

namespace detail {
namespace {

// Accepts connections and starts a Session for each (Beast advanced-server "listener").
class Listener : public std::enable_shared_from_this<Listener> {
 public:
  Listener(net::io_context& ioc, const tcp::endpoint& endpoint, std::shared_ptr<ServerShared> shared)
      : ioc_(ioc), acceptor_(net::make_strand(ioc)), shared_(std::move(shared)) {
    const auto where = fmt::format("{}:{}", endpoint.address().to_string(), endpoint.port());
    auto check = [&](const beast::error_code& ec, const char* what) {
      if (ec) throw std::system_error(ec, fmt::format("web server: cannot {} {}", what, where));
    };
    beast::error_code ec;
    acceptor_.open(endpoint.protocol(), ec);
    check(ec, "open a socket for");
    acceptor_.set_option(net::socket_base::reuse_address(true), ec);
    check(ec, "set SO_REUSEADDR on");
    acceptor_.bind(endpoint, ec);
    check(ec, "bind to");
    acceptor_.listen(net::socket_base::max_listen_connections, ec);
    check(ec, "listen on");
    port_ = acceptor_.local_endpoint().port();
  }

  std::uint16_t port() const { return port_; }

  void run() {
    net::dispatch(acceptor_.get_executor(), [self = shared_from_this()] { self->do_accept(); });
  }

  // Closes the acceptor on its strand; the future is ready once it is closed.
  std::future<void> close() {
    auto done = std::make_shared<std::promise<void>>();
    auto future = done->get_future();
    net::post(acceptor_.get_executor(), [self = shared_from_this(), done] {
      beast::error_code ec;
      self->acceptor_.close(ec);
      self->retry_.cancel();
      done->set_value();
    });
    return future;
  }

 private:
  void do_accept() {
    acceptor_.async_accept(net::make_strand(ioc_),
                           beast::bind_front_handler(&Listener::on_accept, shared_from_this()));
  }

  void on_accept(beast::error_code ec, tcp::socket socket) {
    if (!acceptor_.is_open() || ec == net::error::operation_aborted) return;
    if (ec) {
      // E.g. EMFILE: the connection stays in the backlog; retry shortly instead of spinning.
      if (++accept_failures == 1 || accept_failures % 1000 == 0)
        spdlog::warn("web: accept failed ({} times so far): {}", accept_failures, ec.message());
      retry_.expires_after(std::chrono::milliseconds(50));
      retry_.async_wait([self = shared_from_this()](beast::error_code wait_ec) {
        if (!wait_ec) self->do_accept();
      });
      return;
    }
    if (!shared_->stopping) {
      std::string address = peer_address(socket);
      if (shared_->admit(address)) {
        if (shared_->tls) {
          std::make_shared<Session<TlsStream>>(std::move(socket), shared_->tls->current(), shared_,
                                               std::move(address))
              ->run();
        } else {
          std::make_shared<Session<PlainStream>>(std::move(socket), nullptr, shared_, std::move(address))
              ->run();
        }
      } else {
        refuse(socket, address);
      }
    }
    do_accept();
  }

  // Over a connection cap: a short 503 (the socket's send buffer is empty, so this write does
  // not block) and close.
  void refuse(tcp::socket& socket, const std::string& address) {
    const auto n = ++shared_->rejected;
    if (n == 1 || n % 1000 == 0)
      spdlog::warn("web: refused a connection from {} over the connection cap ({} refused so far)", address,
                   n);
    static const std::string body =
        R"({"error":{"code":"too_many_connections","message":"too many open connections; retry later"}})";
    static const std::string reply = fmt::format(
        "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json; charset=utf-8\r\n"
        "Content-Length: {}\r\nRetry-After: 1\r\nConnection: close\r\n\r\n{}",
        body.size(), body);
    beast::error_code ec;
    socket.non_blocking(true, ec);
    net::write(socket, net::buffer(reply), ec);
    socket.shutdown(tcp::socket::shutdown_send, ec);
    socket.close(ec);
  }

  net::io_context& ioc_;
  tcp::acceptor acceptor_;
  net::steady_timer retry_{acceptor_.get_executor()};
  std::shared_ptr<ServerShared> shared_;
  std::uint16_t port_ = 0;
  std::uint64_t accept_failures = 0;
};

}  // namespace
}  // namespace detail

struct Server::Impl {
  std::unique_ptr<net::io_context> own_ioc;
  net::io_context* ioc = nullptr;
  std::optional<net::executor_work_guard<net::io_context::executor_type>> work;
  std::vector<std::thread> threads;
  std::shared_ptr<detail::ServerShared> shared;
  std::shared_ptr<detail::Listener> listener;
  std::string address;
  std::mutex stop_mutex;
  bool stopped = false;

  void start(Handler handler, ServerOptions options) {
    shared = std::make_shared<detail::ServerShared>();
    shared->handler = std::move(handler);
    shared->options = std::move(options);
    const auto& o = shared->options;
    if (o.tls) shared->tls = std::make_shared<TlsContextHolder>(*o.tls);  // throws TlsError
    beast::error_code ec;
    const auto addr = net::ip::make_address(o.bind_address, ec);
    if (ec) throw std::system_error(ec, "web server: bad bind address '" + o.bind_address + "'");
    address = addr.to_string();
    shared->max_connections = connection_cap(o.max_connections);
    listener = std::make_shared<detail::Listener>(*ioc, tcp::endpoint{addr, o.port}, shared);
    listener->run();
    spdlog::info("web: listening on {}", url_for(address, listener->port(), shared->tls != nullptr));
    if (shared->tls)
      spdlog::info("web: TLS certificate {}{}", describe_certificate(*shared->tls->current()),
                   o.tls->client_ca_file.empty() ? "" : "; client certificates required (mutual TLS)");
  }

  // The total cap within the open-file limit: raises the soft RLIMIT_NOFILE towards the hard
  // one when the cap needs more, and keeps kReserve descriptors for everything else (SQLite,
  // the serial ports, the devices' sockets, logs).
  static std::size_t connection_cap(std::size_t wanted) {
    constexpr rlim_t kReserve = 128;
    rlimit lim{};
    if (::getrlimit(RLIMIT_NOFILE, &lim) != 0) return wanted;
    const rlim_t need = static_cast<rlim_t>(wanted) + kReserve;
    if (lim.rlim_cur != RLIM_INFINITY && lim.rlim_cur < need) {
      rlimit raised = lim;
      raised.rlim_cur = lim.rlim_max == RLIM_INFINITY ? need : std::min(need, lim.rlim_max);
      if (::setrlimit(RLIMIT_NOFILE, &raised) == 0) lim = raised;
    }
    if (lim.rlim_cur == RLIM_INFINITY || lim.rlim_cur >= need) return wanted;
    const std::size_t cap = lim.rlim_cur > 2 * kReserve ? static_cast<std::size_t>(lim.rlim_cur - kReserve)
                                                        : static_cast<std::size_t>(lim.rlim_cur / 2);
    spdlog::warn("web: at most {} connections (open-file limit {}; max_connections {})", cap,
                 static_cast<unsigned long long>(lim.rlim_cur), wanted);
    return std::max<std::size_t>(cap, 1);
  }

  static std::string url_for(const std::string& address, std::uint16_t port, bool tls) {
    const bool v6 = address.find(':') != std::string::npos;
    return fmt::format("{}://{}{}{}:{}", tls ? "https" : "http", v6 ? "[" : "", address, v6 ? "]" : "", port);
  }

  void stop();
};

Server::Server(Handler handler, ServerOptions options) : impl_(std::make_unique<Impl>()) {
  const int threads = std::max(1, options.threads);
  impl_->own_ioc = std::make_unique<net::io_context>(threads);
  impl_->ioc = impl_->own_ioc.get();
  impl_->work.emplace(impl_->ioc->get_executor());
  impl_->start(std::move(handler), std::move(options));
  for (int i = 0; i < threads; ++i) {
    impl_->threads.emplace_back([ioc = impl_->ioc] { ioc->run(); });
  }
}

Server::Server(net::io_context& ioc, Handler handler, ServerOptions options)
    : impl_(std::make_unique<Impl>()) {
  impl_->ioc = &ioc;
  impl_->start(std::move(handler), std::move(options));
}

Server::~Server() {
  stop();
  for (auto& t : impl_->threads) {
    if (t.get_id() == std::this_thread::get_id()) {
      t.detach();  // stop() was called from a handler of our own pool; cannot join ourselves
    } else if (t.joinable()) {
      t.join();
    }
  }
}

std::uint16_t Server::port() const { return impl_->listener->port(); }
std::string Server::url() const { return Impl::url_for(impl_->address, port(), tls()); }
bool Server::tls() const { return impl_->shared->tls != nullptr; }

std::string Server::reload_tls() {
  if (!impl_->shared->tls) return {};
  return impl_->shared->tls->reload();
}

ServerStats Server::stats() const {
  return {impl_->shared->connections.load(), impl_->shared->requests.load(), impl_->shared->open_sessions(),
          impl_->shared->rejected.load(), impl_->shared->max_connections};
}

void Server::stop() { impl_->stop(); }

void Server::Impl::stop() {
  std::lock_guard stop_lock(stop_mutex);
  if (stopped) return;
  stopped = true;
  shared->stopping = true;
  const bool on_io_thread = ioc->get_executor().running_in_this_thread();
  const auto grace = shared->options.shutdown_grace;

  auto acceptor_closed = listener->close();
  if (!on_io_thread) acceptor_closed.wait_for(grace);
  for (auto& s : shared->live_sessions()) s->begin_shutdown();
  if (!on_io_thread) {
    std::unique_lock lock(shared->mutex);
    if (!shared->changed.wait_for(lock, grace, [&] { return shared->sessions.empty(); })) {
      lock.unlock();
      spdlog::warn("web: cutting {} connection(s) still open after the shutdown grace",
                   shared->open_sessions());
      for (auto& s : shared->live_sessions()) s->force_close();
      lock.lock();
      shared->changed.wait_for(lock, std::chrono::seconds(2), [&] { return shared->sessions.empty(); });
    }
    // A handler cannot be interrupted; whatever it uses must stay alive until it returns.
    shared->changed.wait(lock, [&] { return shared->handlers_running == 0; });
  }
  if (own_ioc) {
    work.reset();
    if (!on_io_thread) {
      for (auto& t : threads) t.join();
      threads.clear();
    }
  }
  spdlog::info("web: stopped");
}

}  // namespace fogrig::web
