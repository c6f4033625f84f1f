#include "sim/turntable_protocol.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <vector>

namespace fogrig::sim {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.remove_suffix(1);
  return s;
}

[[noreturn]] void syntax(const std::string& text) { throw TableCommandError(TableErrc::bad_syntax, text); }

std::vector<std::string_view> split_args(std::string_view s) {
  std::vector<std::string_view> out;
  if (trim(s).empty()) return out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = s.find(',', start);
    out.push_back(
        trim(s.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

int parse_axis(std::string_view s) {
  int v = 0;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || p != s.data() + s.size()) syntax(fmt::format("axis '{}' is not an integer", s));
  return v;
}

double parse_number(std::string_view s) {
  double v = 0;
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || p != s.data() + s.size() || s.empty() || !std::isfinite(v))
    syntax(fmt::format("'{}' is not a number", s));
  return v;
}

void want_args(const std::vector<std::string_view>& a, std::size_t n, std::string_view usage) {
  if (a.size() != n) syntax(fmt::format("usage: {}", usage));
}

AxisMode parse_limit_mode(std::string_view s) {
  if (s == "pos") return AxisMode::position;
  if (s == "rate") return AxisMode::rate;
  syntax(fmt::format("limit mode '{}' is not pos|rate", s));
}

const char* mode_name(AxisMode m) {
  switch (m) {
    case AxisMode::position:
      return "Position";
    case AxisMode::rate:
      return "Rate";
    default:
      return "Off";
  }
}

const char* interlock_name(InterlockState s) {
  switch (s) {
    case InterlockState::closed:
      return "Closed";
    case InterlockState::open:
      return "Open";
    default:
      return "Fault";
  }
}

std::string run(TurntableModel& m, std::string_view line) {
  if (line.size() > kTurntableMaxLine) syntax("line too long");
  line = trim(line);
  const std::size_t sp = line.find_first_of(" \t");
  std::string cmd(line.substr(0, sp));
  std::transform(cmd.begin(), cmd.end(), cmd.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  std::string rest_l(sp == std::string_view::npos ? std::string_view{} : line.substr(sp + 1));
  std::transform(rest_l.begin(), rest_l.end(), rest_l.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  const auto a = split_args(rest_l);

  if (cmd == "*idn?") {
    want_args(a, 0, "*idn?");
    return fmt::format("fogrig,ACUTROL-emulator,{}-axis,1.0", m.axes());
  }
  if (cmd == "*stb?") {
    want_args(a, 0, "*stb?");
    return std::to_string(m.status_byte());
  }
  if (cmd == ":interlock:open" || cmd == ":interlock:close" || cmd == ":interlock:reset") {
    want_args(a, 1, cmd + " <axis>");
    const int ax = parse_axis(a[0]);
    if (cmd == ":interlock:open")
      m.interlock_open(ax);
    else if (cmd == ":interlock:close")
      m.interlock_close(ax);
    else
      m.interlock_reset(ax);
    return "OK";
  }
  if (cmd == ":interlock?") {
    want_args(a, 1, ":interlock? <axis>");
    return interlock_name(m.interlock(parse_axis(a[0])));
  }
  if (cmd == ":mode") {
    want_args(a, 2, ":mode <axis>,pos|rate|off");
    const int ax = parse_axis(a[0]);
    AxisMode mode;
    if (a[1] == "pos")
      mode = AxisMode::position;
    else if (a[1] == "rate")
      mode = AxisMode::rate;
    else if (a[1] == "off")
      mode = AxisMode::off;
    else
      syntax(fmt::format("mode '{}' is not pos|rate|off", a[1]));
    m.set_mode(ax, mode);
    return "OK";
  }
  if (cmd == ":mode?") {
    want_args(a, 1, ":mode? <axis>");
    return mode_name(m.mode(parse_axis(a[0])));
  }
  if (cmd == ":dem:pos" || cmd == ":dem:rate") {
    want_args(a, 2, cmd + " <axis>,<value>");
    const int ax = parse_axis(a[0]);
    const double v = parse_number(a[1]);
    if (cmd == ":dem:pos")
      m.demand_position(ax, v);
    else
      m.demand_rate(ax, v);
    return "OK";
  }
  if (cmd == ":lim:rate" || cmd == ":lim:acc") {
    want_args(a, 3, cmd + " pos|rate,<axis>,<value>");
    const AxisMode mode = parse_limit_mode(a[0]);
    const int ax = parse_axis(a[1]);
    const double v = parse_number(a[2]);
    if (cmd == ":lim:rate")
      m.set_rate_limit(mode, ax, v);
    else
      m.set_acc_limit(mode, ax, v);
    return "OK";
  }
  if (cmd == ":read:pos?") {
    want_args(a, 1, ":read:pos? <axis>");
    return fmt::format("{:.7f}", m.read_position_deg(parse_axis(a[0])));
  }
  if (cmd == ":read:pos:tag?") {
    // The reading and the controller's clock at it (s): on the virtual rig the model's time,
    // the rig clock the IMU's time tags count (t = n·T0).
    want_args(a, 1, ":read:pos:tag? <axis>");
    const double deg = m.read_position_deg(parse_axis(a[0]));
    return fmt::format("{:.7f},{:.6f}", deg, m.time_s());
  }
  if (cmd == ":read:rate?") {
    want_args(a, 1, ":read:rate? <axis>");
    return fmt::format("{:.7f}", m.read_rate_dps(parse_axis(a[0])));
  }
  if (cmd == ":status?") {
    want_args(a, 1, ":status? <axis>");
    const AxisStatus s = m.status(parse_axis(a[0]));
    const char* w = s.state == AxisState::moving    ? "moving"
                    : s.state == AxisState::settled ? "settled"
                                                    : "fault";
    return fmt::format("{},{}", w, s.code);
  }
  throw TableCommandError(TableErrc::unknown_command, fmt::format("unknown command '{}'", cmd));
}

}  // namespace

std::string execute_turntable_command(TurntableModel& model, std::string_view line) {
  try {
    return run(model, line);
  } catch (const TableCommandError& e) {
    return fmt::format("ERR {} {}", static_cast<int>(e.code()), e.what());
  }
}

}  // namespace fogrig::sim
