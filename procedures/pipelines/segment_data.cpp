#include "procedures/pipelines/segment_data.hpp"

#include <cctype>
#include <cmath>
#include <numbers>
#include <stdexcept>

namespace fogrig::pipelines {

using core::Mat3;
using core::Vec3;

Setup parse_setup(std::string_view s) {
  std::string u;
  for (char c : s) u += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (u == "Z" || u == "Z_UP" || u == "+Z") return Setup::z_up;
  if (u == "X" || u == "X_UP" || u == "+X") return Setup::x_up;
  if (u == "Y" || u == "Y_UP" || u == "+Y") return Setup::y_up;
  throw std::invalid_argument("setup '" + std::string(s) + "' is not one of Z, X, Y");
}

std::string_view to_string(Setup s) {
  switch (s) {
    case Setup::z_up:
      return "Z";
    case Setup::x_up:
      return "X";
    case Setup::y_up:
      return "Y";
  }
  return "?";
}

namespace {
Vec3 horizontal(double azimuth_rad) { return Vec3(std::cos(azimuth_rad), -std::sin(azimuth_rad), 0.0); }
}  // namespace

Mat3 R_L_P_setup(Setup setup, double psi) {
  const Vec3 up = Vec3::UnitZ();
  const Vec3 h0 = horizontal(psi);
  const Vec3 h1 = horizontal(psi - std::numbers::pi / 2.0);
  Mat3 r;
  switch (setup) {
    case Setup::z_up:
      r << h0, h1, up;
      break;
    case Setup::x_up:
      r << up, h0, h1;
      break;
    case Setup::y_up:
      r << h1, up, h0;
      break;
  }
  return r;
}

Vec3 up_axis_P(Setup setup) {
  switch (setup) {
    case Setup::z_up:
      return Vec3::UnitZ();
    case Setup::x_up:
      return Vec3::UnitX();
    case Setup::y_up:
      return Vec3::UnitY();
  }
  return Vec3::UnitZ();
}

namespace {
template <typename T>
std::optional<T> get_opt(const nlohmann::json& j, const char* key) {
  if (!j.contains(key) || j.at(key).is_null()) return std::nullopt;
  try {
    return j.at(key).get<T>();
  } catch (const nlohmann::json::exception&) {
    throw std::invalid_argument(std::string("segment conditions: '") + key + "' has the wrong type");
  }
}
}  // namespace

SegmentConditions SegmentConditions::from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw std::invalid_argument("segment conditions: not a JSON object");
  SegmentConditions c;
  c.azimuth_deg = get_opt<double>(j, "azimuth_deg");
  if (auto s = get_opt<std::string>(j, "setup")) c.setup = parse_setup(*s);
  c.shield = get_opt<bool>(j, "shield");
  c.temp_level_c = get_opt<double>(j, "temp_level_c");
  c.grad_level_c_per_min = get_opt<double>(j, "grad_level_c_per_min");
  c.rate_dps = get_opt<double>(j, "rate_dps");
  c.turn_deg = get_opt<double>(j, "turn_deg");
  c.cycle = get_opt<int>(j, "cycle");
  c.table_angle_deg = get_opt<double>(j, "table_angle_deg");
  c.table_angle_start_s = get_opt<double>(j, "table_angle_start_s");
  c.table_angle_end_s = get_opt<double>(j, "table_angle_end_s");
  c.coil_current_a = get_opt<double>(j, "coil_current_a");
  return c;
}

nlohmann::json SegmentConditions::to_json() const {
  nlohmann::json j{{"setup", std::string(to_string(setup))}};
  if (azimuth_deg) j["azimuth_deg"] = *azimuth_deg;
  if (shield) j["shield"] = *shield;
  if (temp_level_c) j["temp_level_c"] = *temp_level_c;
  if (grad_level_c_per_min) j["grad_level_c_per_min"] = *grad_level_c_per_min;
  if (rate_dps) j["rate_dps"] = *rate_dps;
  if (turn_deg) j["turn_deg"] = *turn_deg;
  if (cycle) j["cycle"] = *cycle;
  if (table_angle_deg) j["table_angle_deg"] = *table_angle_deg;
  if (table_angle_start_s) j["table_angle_start_s"] = *table_angle_start_s;
  if (table_angle_end_s) j["table_angle_end_s"] = *table_angle_end_s;
  if (coil_current_a) j["coil_current_a"] = *coil_current_a;
  return j;
}

std::vector<double> segment_start_times(const RunData& data) {
  std::vector<double> t;
  double next = 0.0;
  for (const auto& s : data.segments) {
    const double t0 = s.start_s ? *s.start_s : next;
    t.push_back(t0);
    next = t0 + static_cast<double>(s.samples()) / data.rate_hz;
  }
  return t;
}

double mean_of(const std::vector<double>& v, std::string_view what) {
  if (v.empty()) throw std::invalid_argument(std::string(what) + ": no samples");
  // Pairwise-free but compensated enough: long double accumulation over ≤ 10⁷ samples.
  long double s = 0.0L;
  for (double x : v) s += x;
  return static_cast<double>(s / static_cast<long double>(v.size()));
}

void validate(const RunData& data, int min_gyros) {
  if (!(data.rate_hz > 0.0)) throw std::invalid_argument("run data: rate_hz must be > 0");
  std::size_t gyros = 0;
  for (const auto& s : data.segments) {
    const std::string where = "segment '" + s.label + "'";
    if (static_cast<int>(s.rate_rads.size()) < min_gyros)
      throw std::invalid_argument(where + ": needs at least " + std::to_string(min_gyros) +
                                  " gyro channels, has " + std::to_string(s.rate_rads.size()));
    if (gyros == 0) gyros = s.rate_rads.size();
    if (s.rate_rads.size() != gyros)
      throw std::invalid_argument(where + ": gyro count differs from the first segment");
    for (const auto& ch : s.rate_rads)
      if (ch.size() != s.rate_rads.front().size())
        throw std::invalid_argument(where + ": channels differ in length");
    if (s.samples() == 0) throw std::invalid_argument(where + ": no samples");
  }
}

}  // namespace fogrig::pipelines
