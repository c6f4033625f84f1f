#include "rig/turntable_acutrol.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <thread>

#include "rig/rig_error.hpp"

namespace fogrig::rig {
namespace {

const char* mode_word(TableMode m) {
  switch (m) {
    case TableMode::position:
      return "pos";
    case TableMode::rate:
      return "rate";
    default:
      return "off";
  }
}

const char* limit_word(TableMode m) {
  if (m == TableMode::off)
    throw std::invalid_argument("turntable limits are per mode: position or rate, not off");
  return mode_word(m);
}

std::size_t idx(int axis) { return static_cast<std::size_t>(std::clamp(axis, 1, 3) - 1); }

}  // namespace

void Turntable::wait_settled(int axis, const WaitSettledOptions& o) {
  const auto wall_end = std::chrono::steady_clock::now() + o.wall_timeout;
  const double rig_start = o.rig_time_s ? o.rig_time_s() : 0.0;
  for (;;) {
    const TableAxisStatus s = status(axis);
    if (s.state == TableAxisState::settled) return;
    if (s.state == TableAxisState::fault)
      throw DeviceError(
          "turntable", s.fault_code, fmt::format("axis {} fault {}", axis, s.fault_code),
          fmt::format("axis {} faulted with code {} while waiting to settle", axis, s.fault_code));
    if (std::chrono::steady_clock::now() >= wall_end)
      throw DeviceTimeout(
          "turntable", fmt::format("axis {} not settled after {} ms (wall)", axis, o.wall_timeout.count()));
    if (o.rig_time_s && o.rig_timeout_s > 0 && o.rig_time_s() - rig_start > o.rig_timeout_s)
      throw DeviceTimeout("turntable",
                          fmt::format("axis {} not settled after {} s of rig time", axis, o.rig_timeout_s));
    std::this_thread::sleep_for(o.poll_interval);
  }
}

void Turntable::move_and_settle(int axis, double position_deg, const WaitSettledOptions& options) {
  if (mode(axis) != TableMode::position) set_mode(axis, TableMode::position);
  move_to(axis, position_deg);
  wait_settled(axis, options);
}

AcutrolTurntable::AcutrolTurntable(AcutrolOptions options)
    : opt_(std::move(options)), link_("turntable " + opt_.endpoint.describe(), opt_.endpoint) {}

std::string AcutrolTurntable::command(const std::string& line) {
  std::lock_guard lock(mu_);
  const std::string reply = link_.request(line, opt_.request_timeout);
  if (reply.rfind("ERR", 0) == 0) {
    int code = -1;
    std::string text = reply.size() > 4 ? reply.substr(4) : std::string();
    const std::size_t sp = text.find(' ');
    const std::string num = text.substr(0, sp);
    if (std::from_chars(num.data(), num.data() + num.size(), code).ec == std::errc())
      text = sp == std::string::npos ? std::string() : text.substr(sp + 1);
    last_device_error_ = reply;
    throw DeviceError(link_.device_name(), code, text, fmt::format("'{}' -> {}", line, reply));
  }
  return reply;
}

void AcutrolTurntable::command_ok(const std::string& line) {
  const std::string r = command(line);
  if (r != "OK")
    throw DeviceError(link_.device_name(), -1, r, fmt::format("'{}' -> unexpected reply '{}'", line, r));
}

double AcutrolTurntable::command_number(const std::string& line) {
  const std::string r = command(line);
  double v = 0;
  const auto [p, ec] = std::from_chars(r.data(), r.data() + r.size(), v);
  if (ec != std::errc() || p != r.data() + r.size() || r.empty())
    throw DeviceError(link_.device_name(), -1, r, fmt::format("'{}' -> '{}' is not a number", line, r));
  return v;
}

std::string AcutrolTurntable::identify() {
  std::string id = command("*idn?");
  std::lock_guard lock(mu_);
  idn_ = id;
  return id;
}

void AcutrolTurntable::set_mode(int axis, TableMode m) {
  command_ok(fmt::format(":mode {},{}", axis, mode_word(m)));
}

TableMode AcutrolTurntable::mode(int axis) {
  const std::string line = fmt::format(":mode? {}", axis);
  const std::string r = command(line);
  if (r == "Position") return TableMode::position;
  if (r == "Rate") return TableMode::rate;
  if (r == "Off") return TableMode::off;
  throw DeviceError(link_.device_name(), -1, r, fmt::format("'{}' -> unexpected reply '{}'", line, r));
}

void AcutrolTurntable::set_rate_limit(TableMode m, int axis, double v) {
  command_ok(fmt::format(":lim:rate {},{},{}", limit_word(m), axis, v));
}
void AcutrolTurntable::set_acc_limit(TableMode m, int axis, double v) {
  command_ok(fmt::format(":lim:acc {},{},{}", limit_word(m), axis, v));
}
void AcutrolTurntable::move_to(int axis, double deg) { command_ok(fmt::format(":dem:pos {},{}", axis, deg)); }
void AcutrolTurntable::set_rate(int axis, double dps) {
  command_ok(fmt::format(":dem:rate {},{}", axis, dps));
}

double AcutrolTurntable::position_deg(int axis) {
  const double v = command_number(fmt::format(":read:pos? {}", axis));
  std::lock_guard lock(mu_);
  last_pos_deg_[idx(axis)] = v;
  return v;
}

TaggedPosition AcutrolTurntable::position_tagged(int axis) {
  const std::string line = fmt::format(":read:pos:tag? {}", axis);
  const std::string r = command(line);
  TaggedPosition p;
  const std::size_t comma = r.find(',');
  bool ok = comma != std::string::npos;
  if (ok) {
    const char* end = r.data() + comma;
    const auto a = std::from_chars(r.data(), end, p.position_deg);
    const auto b = std::from_chars(end + 1, r.data() + r.size(), p.time_s);
    ok = a.ec == std::errc() && a.ptr == end && b.ec == std::errc() && b.ptr == r.data() + r.size() &&
         comma > 0 && comma + 1 < r.size();
  }
  if (!ok)
    throw DeviceError(link_.device_name(), -1, r,
                      fmt::format("'{}' -> '{}' is not \"<position_deg>,<time_s>\"", line, r));
  std::lock_guard lock(mu_);
  last_pos_deg_[idx(axis)] = p.position_deg;
  return p;
}

double AcutrolTurntable::rate_dps(int axis) { return command_number(fmt::format(":read:rate? {}", axis)); }

TableAxisStatus AcutrolTurntable::status(int axis) {
  const std::string line = fmt::format(":status? {}", axis);
  const std::string r = command(line);
  const std::size_t comma = r.find(',');
  TableAxisStatus s;
  const std::string w = r.substr(0, comma);
  bool ok = comma != std::string::npos;
  if (w == "moving")
    s.state = TableAxisState::moving;
  else if (w == "settled")
    s.state = TableAxisState::settled;
  else if (w == "fault")
    s.state = TableAxisState::fault;
  else
    ok = false;
  if (ok) {
    const std::string c = r.substr(comma + 1);
    ok = std::from_chars(c.data(), c.data() + c.size(), s.fault_code).ec == std::errc();
  }
  if (!ok)
    throw DeviceError(link_.device_name(), -1, r, fmt::format("'{}' -> unexpected reply '{}'", line, r));
  std::lock_guard lock(mu_);
  last_status_[idx(axis)] = s;
  return s;
}

TableInterlock AcutrolTurntable::interlock(int axis) {
  const std::string line = fmt::format(":interlock? {}", axis);
  const std::string r = command(line);
  if (r == "Closed") return TableInterlock::closed;
  if (r == "Open") return TableInterlock::open;
  if (r == "Fault") return TableInterlock::fault;
  throw DeviceError(link_.device_name(), -1, r, fmt::format("'{}' -> unexpected reply '{}'", line, r));
}

void AcutrolTurntable::open_interlock(int axis) { command_ok(fmt::format(":interlock:open {}", axis)); }
void AcutrolTurntable::close_interlock(int axis) { command_ok(fmt::format(":interlock:close {}", axis)); }
void AcutrolTurntable::reset_interlock(int axis) { command_ok(fmt::format(":interlock:reset {}", axis)); }
int AcutrolTurntable::status_byte() { return static_cast<int>(command_number("*stb?")); }

nlohmann::json AcutrolTurntable::status_json() const {
  std::lock_guard lock(mu_);
  const LineStats& s = link_.stats();
  nlohmann::json axes = nlohmann::json::array();
  for (std::size_t i = 0; i < 3; ++i) {
    const char* st = last_status_[i].state == TableAxisState::moving    ? "moving"
                     : last_status_[i].state == TableAxisState::settled ? "settled"
                                                                        : "fault";
    axes.push_back({{"axis", i + 1},
                    {"position_deg", last_pos_deg_[i]},
                    {"state", st},
                    {"fault_code", last_status_[i].fault_code}});
  }
  return {{"device", "turntable"},
          {"endpoint", opt_.endpoint.describe()},
          {"id", idn_},
          {"link",
           {{"connected", s.connected},
            {"requests", s.requests},
            {"timeouts", s.timeouts},
            {"losses", s.losses},
            {"opens", s.opens},
            {"last_error", s.last_error}}},
          {"last_device_error", last_device_error_},
          {"axes", axes}};
}

}  // namespace fogrig::rig
