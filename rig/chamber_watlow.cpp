#include "rig/chamber_watlow.hpp"

#include <fmt/format.h>
#include <modbus/modbus.h>

#include <cerrno>
#include <cmath>
#include <stdexcept>

#include "rig/rig_error.hpp"

namespace fogrig::rig {
namespace {

constexpr int kPv = 100, kHeat = 103, kCool = 107, kState = 200, kSp = 300, kSpMin = 602, kSpMax = 603,
              kResume = 1209, kPause = 1210, kTerminate = 1217, kStart = 4000, kStepType = 4003,
              kTimeBase = 4042, kStepRate = 4043;

// °C (or °C/min) → one implied decimal, 16-bit signed; bad input is refused before the wire.
int to_tenths(double v, const char* what) {
  if (!std::isfinite(v) || std::abs(v) > 3276.7)
    throw std::invalid_argument(fmt::format("chamber: {} {} is not representable (±3276.7)", what, v));
  return static_cast<int>(std::lround(v * 10.0));
}
double from_tenths(int raw) { return static_cast<std::int16_t>(raw) / 10.0; }

modbus_t* mb(void* p) { return static_cast<modbus_t*>(p); }

}  // namespace

const char* to_string(ChamberProfileState s) {
  switch (s) {
    case ChamberProfileState::idle:
      return "idle";
    case ChamberProfileState::running:
      return "running";
    case ChamberProfileState::holding:
      return "holding";
  }
  return "unknown";
}

WatlowChamber::WatlowChamber(WatlowOptions options)
    : opt_(std::move(options)), device_(fmt::format("chamber {}:{}", opt_.host, opt_.port)) {
  if (!(opt_.response_timeout_s > 0)) throw std::invalid_argument("chamber: response_timeout_s must be > 0");
}

WatlowChamber::~WatlowChamber() { disconnect(); }

void WatlowChamber::disconnect() {
  if (ctx_ == nullptr) return;
  modbus_close(mb(ctx_));
  modbus_free(mb(ctx_));
  ctx_ = nullptr;
}

void WatlowChamber::connect() {
  if (ctx_ != nullptr) return;
  modbus_t* ctx = modbus_new_tcp(opt_.host.c_str(), opt_.port);
  if (ctx == nullptr) throw DeviceLost(device_, "cannot create a Modbus TCP context");
  const double s = std::floor(opt_.response_timeout_s);
  modbus_set_response_timeout(ctx, static_cast<std::uint32_t>(s),
                              static_cast<std::uint32_t>((opt_.response_timeout_s - s) * 1e6));
  modbus_set_slave(ctx, opt_.unit_id);
  if (modbus_connect(ctx) != 0) {
    const int e = errno;
    modbus_free(ctx);
    ++lost_;
    last_error_ = fmt::format("connect: {}", modbus_strerror(e));
    throw DeviceLost(device_, last_error_);
  }
  ctx_ = ctx;
  ++connects_;
}

void WatlowChamber::fail(const std::string& request) {
  const int e = errno;
  ++errors_;
  last_error_ = fmt::format("{}: {}", request, modbus_strerror(e));
  if (e > MODBUS_ENOBASE && e < MODBUS_ENOBASE + MODBUS_EXCEPTION_MAX) {
    const int code = e - MODBUS_ENOBASE;
    throw DeviceError(device_, code, modbus_strerror(e), last_error_);
  }
  disconnect();  // the stream is out of step or gone: start afresh on the next call
  if (e == ETIMEDOUT) {
    ++timeouts_;
    throw DeviceTimeout(device_, last_error_);
  }
  ++lost_;
  throw DeviceLost(device_, last_error_);
}

int WatlowChamber::read(int reg) {
  connect();
  ++requests_;
  std::uint16_t v = 0;
  if (modbus_read_registers(mb(ctx_), reg, 1, &v) != 1) fail(fmt::format("read {}", reg));
  return v;
}

void WatlowChamber::write(int reg, int raw) {
  connect();
  ++requests_;
  if (modbus_write_register(mb(ctx_), reg, static_cast<std::uint16_t>(raw)) != 1)
    fail(fmt::format("write {} <- {}", reg, static_cast<std::int16_t>(raw)));
}

void WatlowChamber::write_many(int reg, const int* raw, int n) {
  connect();
  ++requests_;
  std::uint16_t v[8];
  for (int i = 0; i < n; ++i) v[i] = static_cast<std::uint16_t>(raw[i]);
  if (modbus_write_registers(mb(ctx_), reg, n, v) != n) fail(fmt::format("write {}..{}", reg, reg + n - 1));
}

double WatlowChamber::air_temperature_c() {
  std::lock_guard lock(mutex_);
  last_air_c_ = from_tenths(read(kPv));
  have_air_ = true;
  return last_air_c_;
}

double WatlowChamber::set_point_c() {
  std::lock_guard lock(mutex_);
  last_sp_c_ = from_tenths(read(kSp));
  have_sp_ = true;
  return last_sp_c_;
}

void WatlowChamber::set_set_point_c(double c) {
  const int raw = to_tenths(c, "set point");
  std::lock_guard lock(mutex_);
  write(kSp, raw);
  last_sp_c_ = from_tenths(raw);
  have_sp_ = true;
}

void WatlowChamber::start_ramp(double target_c, double rate_c_per_min) {
  if (!(rate_c_per_min > 0))
    throw std::invalid_argument(fmt::format("chamber: ramp rate {} °C/min must be > 0", rate_c_per_min));
  // The rate register holds tenths of °C/min, or of °C/h with the per-hour time base (4042);
  // a rate neither can carry exactly (0.25 °C/min = 15.0 °C/h does fit) is refused.
  auto integral = [](double x) { return std::abs(x - std::round(x)) < 1e-6; };
  bool per_hour = false;
  if (!integral(rate_c_per_min * 10.0)) {
    if (!integral(rate_c_per_min * 600.0))
      throw std::invalid_argument(
          fmt::format("chamber: ramp rate {} °C/min is neither a multiple of 0.1 °C/min nor of 0.1 °C/h",
                      rate_c_per_min));
    per_hour = true;
  }
  const int step[2] = {to_tenths(per_hour ? rate_c_per_min * 60.0 : rate_c_per_min, "ramp rate"),
                       to_tenths(target_c, "ramp target")};
  std::lock_guard lock(mutex_);
  write(kStepType, 2);
  if (per_hour) {
    write(kTimeBase, 1);
  } else {
    try {
      write(kTimeBase, 0);
    } catch (const DeviceError& e) {
      // A controller without the time-base register counts per minute anyway.
      if (e.code() != MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS) throw;
    }
  }
  write_many(kStepRate, step, 2);
  write(kStart, 1);
  last_state_ = static_cast<int>(ChamberProfileState::running);
}

void WatlowChamber::pause_profile() {
  std::lock_guard lock(mutex_);
  write(kPause, 1);
}

void WatlowChamber::resume_profile() {
  std::lock_guard lock(mutex_);
  write(kResume, 1);
}

void WatlowChamber::terminate_profile() {
  std::lock_guard lock(mutex_);
  write(kTerminate, 1);
  last_state_ = static_cast<int>(ChamberProfileState::idle);
}

ChamberProfileState WatlowChamber::profile_state() {
  std::lock_guard lock(mutex_);
  const int v = read(kState);
  if (v != 0 && v != 2 && v != 3) {
    last_error_ = fmt::format("read {}: unknown profile state {}", kState, v);
    ++errors_;
    throw DeviceError(device_, v, "unknown profile state", last_error_);
  }
  last_state_ = v;
  return static_cast<ChamberProfileState>(v);
}

ChamberLimits WatlowChamber::limits() {
  std::lock_guard lock(mutex_);
  connect();
  ++requests_;
  std::uint16_t v[2] = {0, 0};
  if (modbus_read_registers(mb(ctx_), kSpMin, 2, v) != 2) fail("read 602..603");
  return {from_tenths(v[0]), from_tenths(v[1])};
}

void WatlowChamber::set_limits(const ChamberLimits& l) {
  const int raw[2] = {to_tenths(l.min_c, "set-point min"), to_tenths(l.max_c, "set-point max")};
  std::lock_guard lock(mutex_);
  write_many(kSpMin, raw, 2);
}

double WatlowChamber::heat_power_pct() {
  std::lock_guard lock(mutex_);
  return read(kHeat) / 100.0;
}

double WatlowChamber::cool_power_pct() {
  std::lock_guard lock(mutex_);
  return read(kCool) / 100.0;
}

nlohmann::json WatlowChamber::status() const {
  std::lock_guard lock(mutex_);
  nlohmann::json last = nlohmann::json::object();
  if (have_air_) last["air_c"] = last_air_c_;
  if (have_sp_) last["set_point_c"] = last_sp_c_;
  if (last_state_ >= 0) last["state"] = to_string(static_cast<ChamberProfileState>(last_state_));
  return {{"kind", "chamber"},
          {"protocol", "modbus-tcp (Watlow F4 subset)"},
          {"endpoint", fmt::format("{}:{}", opt_.host, opt_.port)},
          {"connected", ctx_ != nullptr},
          {"last", last},
          {"link",
           {{"requests", requests_},
            {"errors", errors_},
            {"timeouts", timeouts_},
            {"lost", lost_},
            {"connects", connects_},
            {"last_error", last_error_}}}};
}

}  // namespace fogrig::rig
