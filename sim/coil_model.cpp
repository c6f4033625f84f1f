#include "sim/coil_model.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <vector>

#include "core/units.hpp"

namespace fogrig::sim {

namespace {

constexpr std::size_t kMaxErrors = 16;

std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t");
  return s.substr(b, e - b + 1);
}

// SCPI keywords in their short and long forms (either is accepted, in any case).
struct Keyword {
  const char* short_form;
  const char* long_form;
};
constexpr Keyword kKeywords[] = {{"SOUR", "SOURCE"},  {"CURR", "CURRENT"}, {"OUTP", "OUTPUT"},
                                 {"MEAS", "MEASURE"}, {"SYST", "SYSTEM"},  {"ERR", "ERROR"},
                                 {"NEXT", "NEXT"},    {"STAT", "STATE"}};

// The header in short forms, ':'-separated, without a leading ':' and the optional SOUR node;
// "" for a keyword that is not one of ours.
std::string short_header(const std::string& header) {
  std::string h = upper(header);
  if (!h.empty() && h[0] == '*') return h;
  if (!h.empty() && h[0] == ':') h.erase(0, 1);
  const bool query = !h.empty() && h.back() == '?';
  if (query) h.pop_back();
  std::vector<std::string> out;
  std::size_t pos = 0;
  while (pos <= h.size()) {
    const std::size_t colon = h.find(':', pos);
    const std::string k = h.substr(pos, colon == std::string::npos ? std::string::npos : colon - pos);
    const Keyword* hit = nullptr;
    for (const auto& kw : kKeywords)
      if (k == kw.short_form || k == kw.long_form) hit = &kw;
    if (hit == nullptr) return "";
    out.emplace_back(hit->short_form);
    if (colon == std::string::npos) break;
    pos = colon + 1;
  }
  if (!out.empty() && out.front() == "SOUR") out.erase(out.begin());
  std::string s;
  for (const auto& k : out) s += (s.empty() ? "" : ":") + k;
  return s + (query ? "?" : "");
}

bool parse_number(const std::string& text, double& v) {
  if (text.empty()) return false;
  char* end = nullptr;
  v = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size() && std::isfinite(v);
}

}  // namespace

core::Vec3 coil_axis_L(double azimuth_deg, double elevation_deg) {
  return core::lab_direction(units::deg_to_rad(azimuth_deg), units::deg_to_rad(elevation_deg));
}

CoilModel::CoilModel(const CoilConfig& config)
    : cfg_(config), axis_L_(coil_axis_L(config.azimuth_deg, config.elevation_deg)) {}

void CoilModel::advance_to(double t_s) {
  if (!(t_s > t_s_)) return;
  const double target = output_ ? set_point_a_ : 0.0;
  const double dt = t_s - t_s_;
  if (cfg_.time_constant_s <= 0.0)
    current_a_ = target;
  else
    current_a_ = target + (current_a_ - target) * std::exp(-dt / cfg_.time_constant_s);
  t_s_ = t_s;
}

core::Vec3 CoilModel::field_L_tesla() const {
  return units::ut_to_tesla(cfg_.ut_per_a * current_a_) * axis_L_;
}

double CoilModel::read_back_a() const {
  if (cfg_.resolution_a <= 0.0) return current_a_;
  return std::round(current_a_ / cfg_.resolution_a) * cfg_.resolution_a;
}

void CoilModel::push_error(int code, const std::string& text) {
  if (errors_.size() >= kMaxErrors) {
    errors_.back() = {-350, "Queue overflow"};
    return;
  }
  errors_.emplace_back(code, text);
}

void CoilModel::reset() {
  output_ = false;
  set_point_a_ = 0.0;
  errors_.clear();
}

std::string CoilModel::execute(const std::string& line) {
  std::string replies;
  std::size_t pos = 0;
  while (pos <= line.size()) {
    const std::size_t semi = line.find(';', pos);
    const std::string cmd =
        trim(line.substr(pos, semi == std::string::npos ? std::string::npos : semi - pos));
    if (!cmd.empty()) {
      const std::string r = one(cmd);
      if (!r.empty()) replies += (replies.empty() ? "" : ";") + r;
    }
    if (semi == std::string::npos) break;
    pos = semi + 1;
  }
  return replies;
}

std::string CoilModel::one(const std::string& command) {
  const std::size_t sp = command.find_first_of(" \t");
  const std::string header = short_header(command.substr(0, sp));
  const std::string arg = sp == std::string::npos ? "" : upper(trim(command.substr(sp)));
  auto no_arg = [&] {
    if (arg.empty()) return true;
    push_error(-108, "Parameter not allowed");
    return false;
  };
  if (header == "*IDN?") return no_arg() ? "FOGRIG,VCS-5,SIM-COIL-1,1.0" : "";
  if (header == "*OPC?") return no_arg() ? "1" : "";
  if (header == "*RST") {
    if (no_arg()) {
      output_ = false;
      set_point_a_ = 0.0;
    }
    return "";
  }
  if (header == "*CLS") {
    if (no_arg()) errors_.clear();
    return "";
  }
  if (header == "CURR") {
    double v = 0;
    if (arg == "MAX" || arg == "MAXIMUM")
      v = cfg_.max_current_a;
    else if (arg == "MIN" || arg == "MINIMUM")
      v = -cfg_.max_current_a;
    else if (!parse_number(arg, v)) {
      push_error(arg.empty() ? -109 : -104, arg.empty() ? "Missing parameter" : "Data type error");
      return "";
    }
    if (std::abs(v) > cfg_.max_current_a + 1e-12) {
      push_error(-222,
                 fmt::format("Data out of range ({} A is beyond the limit {} A)", v, cfg_.max_current_a));
      return "";
    }
    set_point_a_ = v;
    return "";
  }
  if (header == "CURR?") {
    if (arg == "MAX" || arg == "MAXIMUM") return fmt::format("{:.6f}", cfg_.max_current_a);
    if (arg == "MIN" || arg == "MINIMUM") return fmt::format("{:.6f}", -cfg_.max_current_a);
    return no_arg() ? fmt::format("{:.6f}", set_point_a_) : "";
  }
  if (header == "OUTP" || header == "OUTP:STAT") {
    if (arg == "ON" || arg == "1")
      output_ = true;
    else if (arg == "OFF" || arg == "0")
      output_ = false;
    else
      push_error(arg.empty() ? -109 : -224, arg.empty() ? "Missing parameter" : "Illegal parameter value");
    return "";
  }
  if (header == "OUTP?" || header == "OUTP:STAT?") return no_arg() ? (output_ ? "1" : "0") : "";
  if (header == "MEAS:CURR?" || header == "MEAS?")
    return no_arg() ? fmt::format("{:.6f}", read_back_a()) : "";
  if (header == "SYST:ERR?" || header == "SYST:ERR:NEXT?") {
    if (!no_arg()) return "";
    if (errors_.empty()) return "0,\"No error\"";
    const auto e = errors_.front();
    errors_.pop_front();
    return fmt::format("{},\"{}\"", e.first, e.second);
  }
  push_error(-113, "Undefined header");
  return "";
}

}  // namespace fogrig::sim
