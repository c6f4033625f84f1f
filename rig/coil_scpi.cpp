#include "rig/coil_scpi.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>

#include "rig/rig_error.hpp"

namespace fogrig::rig {

namespace {

bool to_number(const std::string& r, double& v) {
  const auto [p, ec] = std::from_chars(r.data(), r.data() + r.size(), v);
  return !r.empty() && ec == std::errc() && p == r.data() + r.size() && std::isfinite(v);
}

}  // namespace

ScpiCoilSupply::ScpiCoilSupply(ScpiCoilOptions options)
    : opt_(std::move(options)), link_("coil " + opt_.endpoint.describe(), opt_.endpoint) {}

std::string ScpiCoilSupply::command(const std::string& line) { return query(line); }

std::string ScpiCoilSupply::query(const std::string& line) {
  std::lock_guard lock(mu_);
  return link_.request(line, opt_.request_timeout);
}

double ScpiCoilSupply::query_number(const std::string& line) {
  const std::string r = query(line);
  double v = 0;
  if (!to_number(r, v))
    throw DeviceError(link_.device_name(), -1, r, fmt::format("'{}' -> '{}' is not a number", line, r));
  return v;
}

void ScpiCoilSupply::set(const std::string& line) {
  std::lock_guard lock(mu_);
  const std::string sent = line + ";*OPC?";
  const std::string done = link_.request(sent, opt_.request_timeout);
  if (done != "1")
    throw DeviceError(link_.device_name(), -1, done,
                      fmt::format("'{}' -> unexpected reply '{}'", sent, done));
  const std::string err = link_.request("SYST:ERR?", opt_.request_timeout);
  // <code>,"<text>"
  const std::size_t comma = err.find(',');
  int code = 0;
  const bool parsed =
      comma != std::string::npos && std::from_chars(err.data(), err.data() + comma, code).ec == std::errc();
  if (!parsed)
    throw DeviceError(link_.device_name(), -1, err, fmt::format("'SYST:ERR?' -> unexpected reply '{}'", err));
  if (code == 0) return;
  std::string text = err.substr(comma + 1);
  if (text.size() >= 2 && text.front() == '"' && text.back() == '"') text = text.substr(1, text.size() - 2);
  last_device_error_ = fmt::format("{} {}", code, text);
  throw DeviceError(link_.device_name(), code, text, fmt::format("'{}' -> {} {}", sent, code, text));
}

std::string ScpiCoilSupply::identify() {
  std::string id = query("*IDN?");
  std::lock_guard lock(mu_);
  idn_ = id;
  return id;
}

void ScpiCoilSupply::set_current_a(double a) {
  if (!std::isfinite(a)) throw std::invalid_argument("coil current must be a finite number of amperes");
  set(fmt::format("CURR {:.6f}", a));
  std::lock_guard lock(mu_);
  last_set_point_a_ = a;
}

double ScpiCoilSupply::set_point_a() {
  const double v = query_number("CURR?");
  std::lock_guard lock(mu_);
  last_set_point_a_ = v;
  return v;
}

double ScpiCoilSupply::max_current_a() { return query_number("CURR? MAX"); }

void ScpiCoilSupply::set_output(bool on) {
  set(on ? "OUTP ON" : "OUTP OFF");
  std::lock_guard lock(mu_);
  last_output_ = on;
}

bool ScpiCoilSupply::output() {
  const std::string r = query("OUTP?");
  if (r != "1" && r != "0")
    throw DeviceError(link_.device_name(), -1, r, fmt::format("'OUTP?' -> unexpected reply '{}'", r));
  std::lock_guard lock(mu_);
  last_output_ = r == "1";
  return last_output_;
}

double ScpiCoilSupply::measured_current_a() {
  const double v = query_number("MEAS:CURR?");
  std::lock_guard lock(mu_);
  last_measured_a_ = v;
  return v;
}

nlohmann::json ScpiCoilSupply::status_json() const {
  std::lock_guard lock(mu_);
  const LineStats& s = link_.stats();
  return {{"device", "coil"},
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
          {"set_point_a", last_set_point_a_},
          {"measured_a", last_measured_a_},
          {"output", last_output_}};
}

}  // namespace fogrig::rig
