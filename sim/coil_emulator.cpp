#include "sim/coil_emulator.hpp"

#include <array>
#include <chrono>
#include <future>
#include <nlohmann/json.hpp>

namespace fogrig::sim {

namespace asio = boost::asio;
using asio::ip::tcp;

namespace {
constexpr std::size_t kMaxLine = 256;  // a longer line is an error (−112 "Program mnemonic too long")
}

class CoilEmulator::Session : public std::enable_shared_from_this<Session> {
 public:
  Session(CoilEmulator& owner, tcp::socket socket)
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
                              self->feed(n);
                              self->reply();
                            });
  }
  void feed(std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) {
      const char c = in_[i];
      if (c != '\n') {
        if (line_.size() <= kMaxLine) line_.push_back(c);
        continue;
      }
      if (!line_.empty() && line_.back() == '\r') line_.pop_back();
      const std::string r = line_.size() > kMaxLine ? owner_.too_long() : owner_.handle_line(line_);
      if (!r.empty()) pending_ += r + "\n";
      line_.clear();
    }
  }
  void reply() {
    if (pending_.empty()) return read();
    auto write = [self = shared_from_this()] {
      self->out_ = std::move(self->pending_);
      self->pending_.clear();
      asio::async_write(self->socket_, asio::buffer(self->out_),
                        [self](boost::system::error_code ec, std::size_t) {
                          if (!ec) self->read();
                        });
    };
    const double d = owner_.reply_delay_s_.load();
    if (d <= 0) return write();
    timer_.expires_after(
        std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(d)));
    timer_.async_wait([self = shared_from_this(), write](boost::system::error_code ec) {
      if (!ec && self->socket_.is_open()) write();
    });
  }

  CoilEmulator& owner_;
  tcp::socket socket_;
  asio::steady_timer timer_;
  std::array<char, 512> in_{};
  std::string line_, pending_, out_;
};

CoilEmulator::CoilEmulator(asio::io_context& io, const CoilConfig& config, std::function<double()> sim_time_s)
    : io_(io),
      strand_(asio::make_strand(io)),
      acceptor_(strand_),
      sim_time_s_(std::move(sim_time_s)),
      model_(config),
      wanted_port_(config.port) {}

CoilEmulator::~CoilEmulator() { stop(); }

void CoilEmulator::start(const std::string& host) {
  const tcp::endpoint ep(asio::ip::make_address(host), static_cast<unsigned short>(wanted_port_));
  acceptor_.open(ep.protocol());
  acceptor_.set_option(tcp::acceptor::reuse_address(true));
  acceptor_.bind(ep);
  acceptor_.listen();
  port_ = acceptor_.local_endpoint().port();
  serving_ = true;
  accept();
}

void CoilEmulator::accept() {
  acceptor_.async_accept(strand_, [this](boost::system::error_code ec, tcp::socket s) {
    if (ec) return;
    if (!cable_.load()) {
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

void CoilEmulator::stop() {
  if (!serving_.exchange(false)) return;
  auto done = std::make_shared<std::promise<void>>();
  auto f = done->get_future();
  asio::dispatch(strand_, [this, done] {
    boost::system::error_code ec;
    acceptor_.close(ec);
    for (auto& w : sessions_)
      if (auto s = w.lock()) s->close();
    sessions_.clear();
    done->set_value();
  });
  if (!io_.stopped()) f.wait_for(std::chrono::seconds(2));
}

std::string CoilEmulator::handle_line(const std::string& line) {
  const double t = sim_time_s_ ? sim_time_s_() : 0.0;
  requests_.fetch_add(1);
  std::lock_guard lock(mu_);
  model_.advance_to(t);
  return model_.execute(line);
}

std::string CoilEmulator::too_long() {
  requests_.fetch_add(1);
  std::lock_guard lock(mu_);
  model_.line_too_long();
  return "";
}

CoilTruth CoilEmulator::advance_to(double t_s) {
  std::lock_guard lock(mu_);
  model_.advance_to(t_s);
  return {model_.current_a(), model_.field_L_tesla()};
}

CoilTruth CoilEmulator::truth() const {
  std::lock_guard lock(mu_);
  return {model_.current_a(), model_.field_L_tesla()};
}

nlohmann::json CoilEmulator::state() const {
  std::lock_guard lock(mu_);
  const core::Vec3 b = model_.field_L_tesla() * 1e6;
  return {{"current_a", model_.current_a()},        {"set_point_a", model_.set_point_a()},
          {"output", model_.output_on()},           {"field_L_ut", {b.x(), b.y(), b.z()}},
          {"reply_delay_s", reply_delay_s_.load()}, {"requests", requests_.load()}};
}

void CoilEmulator::set_reply_delay(double wall_s) { reply_delay_s_.store(std::max(0.0, wall_s)); }

void CoilEmulator::set_cable_connected(bool connected) {
  cable_.store(connected);
  if (!connected) drop_connections();
}

void CoilEmulator::power_cycle() {
  {
    std::lock_guard lock(mu_);
    model_.reset();
  }
  drop_connections();
}

void CoilEmulator::drop_connections() {
  auto close_all = [this] {
    for (auto& w : sessions_)
      if (auto s = w.lock()) s->close();
    sessions_.clear();
  };
  if (strand_.running_in_this_thread()) return close_all();
  auto done = std::make_shared<std::promise<void>>();
  auto f = done->get_future();
  asio::post(strand_, [close_all, done] {
    close_all();
    done->set_value();
  });
  if (serving_ && !io_.stopped()) f.wait_for(std::chrono::seconds(2));
}

}  // namespace fogrig::sim
