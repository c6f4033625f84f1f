#include "sim/chamber_emulator.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <modbus/modbus.h>
#include <netinet/in.h>
#include <sys/select.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>

namespace fogrig::sim {
namespace {

constexpr int kFirstRegister = 100;
constexpr int kLastRegister = 4044;

bool readable(int reg) {
  switch (reg) {
    case 100:
    case 103:
    case 107:
    case 200:
    case 300:
    case 602:
    case 603:
    case 1209:
    case 1210:
    case 1217:
    case 4000:
    case 4003:
    case 4042:
    case 4043:
    case 4044:
      return true;
    default:
      return false;
  }
}

bool writable(int reg) { return readable(reg) && reg != 100 && reg != 103 && reg != 107 && reg != 200; }

// One implied decimal, 16-bit signed (two's complement on the wire).
std::uint16_t tenths(double v) {
  const long r = std::lround(v * 10.0);
  return static_cast<std::uint16_t>(static_cast<std::int16_t>(std::clamp(r, -32768L, 32767L)));
}
double from_tenths(std::uint16_t raw) { return static_cast<std::int16_t>(raw) / 10.0; }
// Power registers: % × 100 (0…10000 = 0.00…100.00 %).
std::uint16_t hundredths(double pct) { return static_cast<std::uint16_t>(std::lround(pct * 100.0)); }

std::uint16_t register_value(const ChamberModel& m, int reg) {
  switch (reg) {
    case 100:
      return tenths(m.air_c());
    case 103:
      return hundredths(m.heat_power_pct());
    case 107:
      return hundredths(m.cool_power_pct());
    case 200:
      return static_cast<std::uint16_t>(m.state());
    case 300:
      return tenths(m.set_point_c());
    case 602:
      return tenths(m.sp_min_c());
    case 603:
      return tenths(m.sp_max_c());
    case 4003:
      return 2;
    case 4042:
      return m.ramp_rate_per_hour() ? 1 : 0;
    case 4043:
      return tenths(m.ramp_rate_c_per_min() * (m.ramp_rate_per_hour() ? 60.0 : 1.0));
    case 4044:
      return tenths(m.ramp_target_c());
    default:
      return 0;  // command registers read as 0
  }
}

void command(std::uint16_t raw, const char* what) {
  if (raw != 1) throw ChamberCommandError(fmt::format("{}: write 1, got {}", what, raw));
}

// Applies one register write to m; throws ChamberCommandError when the chamber refuses it.
void apply_write(ChamberModel& m, int reg, std::uint16_t raw) {
  const double v = from_tenths(raw);
  switch (reg) {
    case 300:
      m.set_set_point(v);
      break;
    case 602:
      m.set_sp_range(v, m.sp_max_c());
      break;
    case 603:
      m.set_sp_range(m.sp_min_c(), v);
      break;
    case 4003:
      if (raw != 2) throw ChamberCommandError(fmt::format("step type {} (only 2 = ramp rate)", raw));
      break;
    case 4042:
      if (raw > 1) throw ChamberCommandError(fmt::format("time base {} (0 = per minute, 1 = per hour)", raw));
      m.set_ramp_rate_per_hour(raw == 1);
      break;
    case 4043:
      m.set_ramp_rate(m.ramp_rate_per_hour() ? v / 60.0 : v);
      break;
    case 4044:
      m.set_ramp_target(v);
      break;
    case 4000:
      command(raw, "start");
      m.start();
      break;
    case 1217:
      command(raw, "terminate");
      m.terminate();
      break;
    case 1210:
      command(raw, "pause");
      m.pause();
      break;
    case 1209:
      command(raw, "resume");
      m.resume();
      break;
    default:
      throw std::logic_error("apply_write: unwritable register");
  }
}

int bind_listener(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) throw std::runtime_error(fmt::format("chamber emulator: socket: {}", std::strerror(errno)));
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(fd, 16) != 0) {
    const int e = errno;
    ::close(fd);
    throw std::runtime_error(
        fmt::format("chamber emulator: cannot listen on 127.0.0.1:{}: {}", port, std::strerror(e)));
  }
  return fd;
}

}  // namespace

ChamberEmulator::ChamberEmulator(const ChamberConfig& config, std::function<double()> sim_time_s)
    : ChamberEmulator(ChamberModelParams::from_config(config), config.port, std::move(sim_time_s)) {}

ChamberEmulator::ChamberEmulator(const ChamberModelParams& params, int port,
                                 std::function<double()> sim_time_s)
    : model_(params, sim_time_s()), sim_time_s_(std::move(sim_time_s)) {
  listen_fd_ = bind_listener(port);
  sockaddr_in a{};
  socklen_t len = sizeof a;
  ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len);
  port_ = ntohs(a.sin_port);
  if (::pipe2(wake_pipe_, O_CLOEXEC) != 0) {
    ::close(listen_fd_);
    throw std::runtime_error(fmt::format("chamber emulator: pipe: {}", std::strerror(errno)));
  }
  // The context is only the protocol engine: sockets are ours, set per client before use.
  modbus_t* ctx = modbus_new_tcp("127.0.0.1", port_);
  modbus_mapping_t* map =
      modbus_mapping_new_start_address(0, 0, 0, 0, kFirstRegister, kLastRegister - kFirstRegister + 1, 0, 0);
  if (ctx == nullptr || map == nullptr) {
    ::close(listen_fd_);
    ::close(wake_pipe_[0]);
    ::close(wake_pipe_[1]);
    throw std::runtime_error("chamber emulator: libmodbus allocation failed");
  }
  modbus_set_indication_timeout(ctx, 0, 500000);  // a stalled partial request cannot block us
  ctx_ = ctx;
  map_ = map;
  thread_ = std::thread([this] { serve(); });
}

ChamberEmulator::~ChamberEmulator() {
  stop_ = true;
  const char b = 'x';
  [[maybe_unused]] const auto n = ::write(wake_pipe_[1], &b, 1);
  thread_.join();
  close_clients();
  ::close(listen_fd_);
  ::close(wake_pipe_[0]);
  ::close(wake_pipe_[1]);
  auto* ctx = static_cast<modbus_t*>(ctx_);
  modbus_set_socket(ctx, -1);
  modbus_free(ctx);
  modbus_mapping_free(static_cast<modbus_mapping_t*>(map_));
}

ChamberThermalState ChamberEmulator::advance_to(double t_s) {
  std::lock_guard lock(mutex_);
  model_.advance_to(t_s);
  return {model_.time_s(), model_.air_c(), model_.imu_temp_c(), model_.imu_temp_rate_c_per_s()};
}

void ChamberEmulator::with_model(const std::function<void(ChamberModel&)>& fn) {
  std::lock_guard lock(mutex_);
  fn(model_);
}

void ChamberEmulator::set_comm_fault(ChamberCommFault f) {
  fault_ = static_cast<int>(f);
  const char b = 'f';  // wake the server: a disconnect closes the clients at once
  [[maybe_unused]] const auto n = ::write(wake_pipe_[1], &b, 1);
}
void ChamberEmulator::set_reply_delay_s(double s) { reply_delay_s_ = std::max(0.0, s); }

void ChamberEmulator::drop_connections() {
  drop_ = true;
  const char b = 'd';
  [[maybe_unused]] const auto n = ::write(wake_pipe_[1], &b, 1);
}

void ChamberEmulator::close_clients() {
  for (int fd : clients_) ::close(fd);
  clients_.clear();
}

void ChamberEmulator::serve() {
  auto* ctx = static_cast<modbus_t*>(ctx_);
  std::uint8_t req[MODBUS_TCP_MAX_ADU_LENGTH];
  while (!stop_) {
    if (fault_ == static_cast<int>(ChamberCommFault::disconnect) || drop_.exchange(false)) close_clients();
    fd_set rd;
    FD_ZERO(&rd);
    FD_SET(listen_fd_, &rd);
    FD_SET(wake_pipe_[0], &rd);
    int maxfd = std::max(listen_fd_, wake_pipe_[0]);
    for (int fd : clients_) {
      FD_SET(fd, &rd);
      maxfd = std::max(maxfd, fd);
    }
    timeval tv{0, 100000};  // re-check the fault state at least every 0.1 s
    if (::select(maxfd + 1, &rd, nullptr, nullptr, &tv) < 0) {
      if (errno == EINTR) continue;
      return;
    }
    if (stop_) return;
    if (FD_ISSET(wake_pipe_[0], &rd)) {
      char buf[64];
      [[maybe_unused]] const auto n = ::read(wake_pipe_[0], buf, sizeof buf);
    }
    // A fault set (or a drop asked for) before a request arrived applies to that request.
    if (fault_ == static_cast<int>(ChamberCommFault::disconnect) || drop_.exchange(false)) close_clients();
    if (FD_ISSET(listen_fd_, &rd)) {
      const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
      if (fd >= 0) {
        if (fault_ == static_cast<int>(ChamberCommFault::disconnect))
          ::close(fd);
        else
          clients_.push_back(fd);
      }
    }
    for (auto it = clients_.begin(); it != clients_.end();) {
      const int fd = *it;
      if (!FD_ISSET(fd, &rd)) {
        ++it;
        continue;
      }
      modbus_set_socket(ctx, fd);
      const int len = modbus_receive(ctx, req);
      if (len < 0) {  // EOF, reset or a malformed frame: drop the connection
        ::close(fd);
        it = clients_.erase(it);
        continue;
      }
      if (len > 0) handle(fd, req, len);
      ++it;
    }
  }
}

void ChamberEmulator::handle(int fd, const std::uint8_t* req, int len) {
  if (fault_ == static_cast<int>(ChamberCommFault::no_reply)) return;
  for (auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(reply_delay_s_.load());
       std::chrono::steady_clock::now() < until && !stop_;)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  if (stop_) return;

  auto* ctx = static_cast<modbus_t*>(ctx_);
  auto* map = static_cast<modbus_mapping_t*>(map_);
  modbus_set_socket(ctx, fd);
  const int h = modbus_get_header_length(ctx);
  auto u16 = [&](int i) { return static_cast<int>(req[h + i] << 8 | req[h + i + 1]); };
  const int function = req[h];
  const int addr = u16(1);
  int exception = 0;

  std::lock_guard lock(mutex_);
  model_.advance_to(sim_time_s_());
  if (function == MODBUS_FC_READ_HOLDING_REGISTERS || function == MODBUS_FC_WRITE_SINGLE_REGISTER ||
      function == MODBUS_FC_WRITE_MULTIPLE_REGISTERS) {
    const bool write = function != MODBUS_FC_READ_HOLDING_REGISTERS;
    const int count = function == MODBUS_FC_WRITE_SINGLE_REGISTER ? 1 : u16(3);
    if (count < 1 || count > 125 || len < h + 5) {
      exception = MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
    } else {
      for (int r = addr; r < addr + count && exception == 0; ++r)
        if (write ? !writable(r) : !readable(r)) exception = MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS;
    }
    if (exception == 0 && write) {
      if (function == MODBUS_FC_WRITE_MULTIPLE_REGISTERS && len < h + 6 + 2 * count) {
        exception = MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
      } else {
        // All or nothing: apply to a copy, keep it only if every write was accepted.
        ChamberModel next = model_;
        try {
          for (int i = 0; i < count; ++i) {
            const int off = function == MODBUS_FC_WRITE_SINGLE_REGISTER ? 3 : 6 + 2 * i;
            apply_write(next, addr + i, static_cast<std::uint16_t>(u16(off)));
          }
          model_ = next;
        } catch (const ChamberCommandError&) {
          exception = MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE;
        }
      }
    }
    if (exception == 0 && !write)
      for (int r = addr; r < addr + count; ++r)
        map->tab_registers[r - kFirstRegister] = register_value(model_, r);
  } else {
    exception = MODBUS_EXCEPTION_ILLEGAL_FUNCTION;
  }
  ++served_;  // counted before the reply goes out: a client that has its reply sees the count
  if (exception != 0)
    modbus_reply_exception(ctx, req, static_cast<unsigned>(exception));
  else
    modbus_reply(ctx, req, len, map);
}

}  // namespace fogrig::sim
