#include "sim/turntable_emulator.hpp"

#include <unistd.h>

#include <chrono>
#include <future>
#include <thread>

#include "sim/pty.hpp"
#include "sim/turntable_protocol.hpp"

namespace fogrig::sim {

namespace asio = boost::asio;
using asio::ip::tcp;

// Splits a byte stream into lines ("\n", optional "\r" before it); an over-long line yields
// one "too long" marker and its remainder is dropped.
class LineSplitter {
 public:
  template <class F>
  void feed(const char* data, std::size_t n, F&& on_line) {
    for (std::size_t i = 0; i < n; ++i) {
      const char c = data[i];
      if (c == '\n') {
        if (!buf_.empty() && buf_.back() == '\r') buf_.pop_back();
        if (too_long_)
          on_line(std::string(kTurntableMaxLine + 1, 'x'));
        else
          on_line(buf_);
        buf_.clear();
        too_long_ = false;
      } else if (!too_long_) {
        buf_.push_back(c);
        if (buf_.size() > kTurntableMaxLine + 1) {
          too_long_ = true;
          buf_.clear();
        }
      }
    }
  }

 private:
  std::string buf_;
  bool too_long_ = false;
};

class TurntableEmulator::Session : public std::enable_shared_from_this<Session> {
 public:
  Session(TurntableEmulator& owner, tcp::socket socket)
      : owner_(owner), socket_(std::move(socket)), timer_(socket_.get_executor()) {}
  void start() { read(); }
  void close() {
    boost::system::error_code ec;
    socket_.shutdown(tcp::socket::shutdown_both, ec);
    socket_.close(ec);
    timer_.cancel();
  }

 private:
  void read() {
    socket_.async_read_some(asio::buffer(in_),
                            [self = shared_from_this()](boost::system::error_code ec, std::size_t n) {
                              if (ec) return;
                              self->splitter_.feed(self->in_.data(), n, [&](const std::string& line) {
                                self->pending_ += self->owner_.handle_line(line) + "\r\n";
                              });
                              self->reply();
                            });
  }
  void reply() {
    if (pending_.empty()) return read();
    const double d = owner_.reply_delay_s_.load();
    auto write = [self = shared_from_this()] {
      self->out_ = std::move(self->pending_);
      self->pending_.clear();
      asio::async_write(self->socket_, asio::buffer(self->out_),
                        [self](boost::system::error_code ec, std::size_t) {
                          if (!ec) self->read();
                        });
    };
    if (d <= 0) return write();
    timer_.expires_after(
        std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(d)));
    timer_.async_wait([self = shared_from_this(), write](boost::system::error_code ec) {
      if (!ec && self->socket_.is_open()) write();
    });
  }

  TurntableEmulator& owner_;
  tcp::socket socket_;
  asio::steady_timer timer_;
  std::array<char, 1024> in_{};
  LineSplitter splitter_;
  std::string pending_, out_;
};

class TurntableEmulator::PtyServer : public std::enable_shared_from_this<PtyServer> {
 public:
  PtyServer(TurntableEmulator& owner, asio::strand<asio::io_context::executor_type> ex)
      : owner_(owner), desc_(ex, ::dup(pty_.master_fd())), timer_(ex) {}
  const std::string& path() const { return pty_.slave_path(); }
  void start() { read(); }
  void close() {
    closed_ = true;
    boost::system::error_code ec;
    desc_.close(ec);
    timer_.cancel();
  }

 private:
  void read() {
    if (closed_) return;
    desc_.async_read_some(
        asio::buffer(in_), [self = shared_from_this()](boost::system::error_code ec, std::size_t n) {
          if (self->closed_) return;
          if (ec) {  // EIO while no process has the slave open: poll again shortly
            self->timer_.expires_after(std::chrono::milliseconds(20));
            self->timer_.async_wait([self](boost::system::error_code) { self->read(); });
            return;
          }
          std::string out;
          if (!self->owner_.cable_.load()) return self->read();  // pulled: nobody hears the commands
          self->splitter_.feed(self->in_.data(), n, [&](const std::string& line) {
            out += self->owner_.handle_line(line) + "\r\n";
          });
          const double d = self->owner_.reply_delay_s_.load();
          if (d > 0) std::this_thread::sleep_for(std::chrono::duration<double>(d));  // serial: one client
          self->out_ = std::move(out);
          asio::async_write(self->desc_, asio::buffer(self->out_),
                            [self](boost::system::error_code, std::size_t) { self->read(); });
        });
  }

  TurntableEmulator& owner_;
  Pty pty_;
  asio::posix::stream_descriptor desc_;
  asio::steady_timer timer_;
  std::array<char, 1024> in_{};
  LineSplitter splitter_;
  std::string out_;
  bool closed_ = false;
};

TurntableEmulator::TurntableEmulator(asio::io_context& io, const TurntableConfig& config, std::uint64_t seed,
                                     std::function<double()> sim_time_s, TurntableModelOptions options)
    : io_(io),
      strand_(asio::make_strand(io)),
      acceptor_(strand_),
      sim_time_s_(std::move(sim_time_s)),
      model_(config, seed, options),
      wanted_port_(config.port) {}

TurntableEmulator::~TurntableEmulator() { stop(); }

void TurntableEmulator::start(const std::string& host) {
  const tcp::endpoint ep(asio::ip::make_address(host), static_cast<unsigned short>(wanted_port_));
  acceptor_.open(ep.protocol());
  acceptor_.set_option(tcp::acceptor::reuse_address(true));
  acceptor_.bind(ep);
  acceptor_.listen();
  port_ = acceptor_.local_endpoint().port();
  serving_ = true;
  accept();
}

void TurntableEmulator::accept() {
  // Sessions share the emulator's strand: one command at a time, in order.
  acceptor_.async_accept(strand_, [this](boost::system::error_code ec, tcp::socket s) {
    if (ec) return;
    if (!cable_.load()) {  // pulled: the connection goes nowhere
      boost::system::error_code ignored;
      s.close(ignored);
      return accept();
    }
    auto session = std::make_shared<Session>(*this, std::move(s));
    sessions_.push_back(session);
    session->start();
    accept();
  });
}

std::string TurntableEmulator::serve_pty() {
  auto p = std::make_shared<PtyServer>(*this, strand_);
  const std::string path = p->path();
  serving_ = true;
  asio::dispatch(strand_, [this, p] {
    pty_ = p;
    p->start();
  });
  return path;
}

void TurntableEmulator::stop() {
  if (!serving_.exchange(false)) return;  // never started (or already stopped): nothing runs
  auto done = std::make_shared<std::promise<void>>();
  auto f = done->get_future();
  asio::dispatch(strand_, [this, done] {
    boost::system::error_code ec;
    acceptor_.close(ec);
    for (auto& w : sessions_)
      if (auto s = w.lock()) s->close();
    sessions_.clear();
    if (pty_) pty_->close();
    pty_.reset();
    done->set_value();
  });
  // If the io_context is not running, don't wait forever (its destruction drops the handler).
  if (!io_.stopped()) f.wait_for(std::chrono::seconds(2));
}

std::string TurntableEmulator::handle_line(const std::string& line) {
  const double t = sim_time_s_ ? sim_time_s_() : 0.0;
  std::lock_guard lock(mu_);
  model_.advance_to(t);
  return execute_turntable_command(model_, line);
}

TurntableTruth TurntableEmulator::truth_locked() const {
  TurntableTruth tr;
  tr.t_s = model_.time_s();
  tr.R_L_T = model_.R_L_T();
  tr.omega_T = model_.omega_T();
  for (int i = 1; i <= model_.axes(); ++i) {
    tr.position_deg[static_cast<std::size_t>(i - 1)] = model_.true_position_deg(i);
    tr.rate_dps[static_cast<std::size_t>(i - 1)] = model_.true_rate_dps(i);
  }
  return tr;
}

TurntableTruth TurntableEmulator::advance_to(double t_s) {
  std::lock_guard lock(mu_);
  model_.advance_to(t_s);
  return truth_locked();
}

TurntableTruth TurntableEmulator::truth() const {
  std::lock_guard lock(mu_);
  return truth_locked();
}

void TurntableEmulator::trip_interlock(int axis) {
  std::lock_guard lock(mu_);
  model_.interlock_open(axis);
}

void TurntableEmulator::fault_axis(int axis, int code) {
  std::lock_guard lock(mu_);
  model_.inject_fault(axis, code);
}

void TurntableEmulator::arm_fault(int axis, int code, double delay_s) {
  std::lock_guard lock(mu_);
  model_.arm_fault(axis, code, delay_s);
}

void TurntableEmulator::set_reply_delay(double wall_s) { reply_delay_s_.store(std::max(0.0, wall_s)); }

void TurntableEmulator::disarm_faults() {
  std::lock_guard lock(mu_);
  model_.disarm_faults();
}

void TurntableEmulator::set_cable_connected(bool connected) {
  cable_.store(connected);
  if (!connected) drop_connections();
}

void TurntableEmulator::power_cycle() {
  {
    std::lock_guard lock(mu_);
    model_.power_cycle();
  }
  drop_connections();
}

void TurntableEmulator::drop_connections() {
  auto close_all = [this] {
    for (auto& w : sessions_)
      if (auto s = w.lock()) s->close();
    sessions_.clear();
  };
  if (strand_.running_in_this_thread()) return close_all();
  // From another thread: done when this returns (a request sent afterwards finds no session).
  auto done = std::make_shared<std::promise<void>>();
  auto f = done->get_future();
  asio::post(strand_, [close_all, done] {
    close_all();
    done->set_value();
  });
  if (serving_ && !io_.stopped()) f.wait_for(std::chrono::seconds(2));
}

}  // namespace fogrig::sim
