#include "acceptance/units.hpp"

#include <array>
#include <cmath>
#include <numbers>

namespace fogrig::acceptance {
namespace {

struct Entry {
  UnitInfo info;
  std::array<const char*, 6> aliases;  // nullptr-terminated
};

constexpr double kArcsecPerRad = 180.0 * 3600.0 / std::numbers::pi;
constexpr double kUgPerMps2 = 1.0 / 9.80665e-6;

// Bases: deg/h, deg/rth, deg/h/rth, deg/h/h, arcsec, ppm, deg/h/uT, deg/h/C, deg/h/(C/min), ug, ug/rtHz.
// N [°/√h] = PSD density [°/h/√Hz] / 60, hence deg/h/rtHz = 1/60 deg/rth.
const Entry kTable[] = {
    {{"deg/h", "angular rate", 1.0}, {"°/h", "dph", "deg/hr", nullptr}},
    {{"deg/s", "angular rate", 3600.0}, {"°/s", "dps", nullptr}},
    {{"rad/s", "angular rate", 3600.0 * 180.0 / std::numbers::pi}, {nullptr}},
    {{"mdeg/h", "angular rate", 1e-3}, {"m°/h", nullptr}},
    {{"deg/rth", "angle random walk", 1.0},
     {"°/√h", "deg/sqrt(h)", "deg/√h", "°/sqrt(h)", "deg/rt(h)", nullptr}},
    {{"mdeg/rth", "angle random walk", 1e-3}, {"m°/√h", "mdeg/sqrt(h)", nullptr}},
    {{"deg/h/rtHz", "angle random walk", 1.0 / 60.0}, {"°/h/√Hz", "deg/h/sqrt(Hz)", nullptr}},
    {{"deg/h/rth", "rate random walk", 1.0}, {"°/h/√h", "deg/h/sqrt(h)", "deg/h/√h", nullptr}},
    {{"deg/h/h", "rate ramp", 1.0}, {"°/h/h", "°/h²", "deg/h^2", "deg/h2", nullptr}},
    {{"arcsec", "angle", 1.0}, {"″", "\"", "asec", nullptr}},
    {{"arcmin", "angle", 60.0}, {"′", nullptr}},
    {{"deg", "angle", 3600.0}, {"°", nullptr}},
    {{"rad", "angle", kArcsecPerRad}, {nullptr}},
    {{"mrad", "angle", kArcsecPerRad * 1e-3}, {nullptr}},
    {{"urad", "angle", kArcsecPerRad * 1e-6}, {"µrad", nullptr}},
    {{"ppm", "ratio", 1.0}, {nullptr}},
    {{"ppb", "ratio", 1e-3}, {nullptr}},
    {{"%", "ratio", 1e4}, {"percent", nullptr}},
    {{"1", "ratio", 1e6}, {nullptr}},
    {{"deg/h/uT", "magnetic sensitivity", 1.0}, {"°/h/µT", "deg/h/µT", nullptr}},
    {{"deg/h/nT", "magnetic sensitivity", 1e3}, {"°/h/nT", nullptr}},
    {{"deg/h/mT", "magnetic sensitivity", 1e-3}, {"°/h/mT", nullptr}},
    {{"deg/h/G", "magnetic sensitivity", 1e-2}, {"°/h/G", "deg/h/gauss", nullptr}},
    {{"deg/h/C", "thermal sensitivity", 1.0}, {"°/h/°C", "deg/h/degC", "deg/h/K", "°/h/K", nullptr}},
    {{"deg/h/(C/min)", "thermal gradient sensitivity", 1.0}, {"°/h/(°C/min)", nullptr}},
    {{"deg/h/(C/h)", "thermal gradient sensitivity", 60.0}, {"°/h/(°C/h)", nullptr}},
    // The drift model's higher-order coefficients c_pq (pipelines/thermal_model.hpp): one unit each.
    {{"deg/h/C^2", "thermal sensitivity (T²)", 1.0}, {"°/h/°C²", nullptr}},
    {{"deg/h/C^3", "thermal sensitivity (T³)", 1.0}, {"°/h/°C³", nullptr}},
    {{"deg/h/(C/min)^2", "thermal gradient sensitivity (G²)", 1.0}, {"°/h/(°C/min)²", nullptr}},
    {{"deg/h/(C/min)^3", "thermal gradient sensitivity (G³)", 1.0}, {"°/h/(°C/min)³", nullptr}},
    {{"deg/h/C/(C/min)", "thermal sensitivity (T·G)", 1.0}, {"°/h/°C/(°C/min)", nullptr}},
    {{"deg/h/C^2/(C/min)", "thermal sensitivity (T²·G)", 1.0}, {"°/h/°C²/(°C/min)", nullptr}},
    {{"deg/h/C/(C/min)^2", "thermal sensitivity (T·G²)", 1.0}, {"°/h/°C/(°C/min)²", nullptr}},
    {{"ug", "acceleration", 1.0}, {"µg", nullptr}},
    {{"mg", "acceleration", 1e3}, {nullptr}},
    {{"m/s^2", "acceleration", kUgPerMps2}, {"m/s2", "m/s²", nullptr}},
    {{"ug/rtHz", "acceleration noise density", 1.0}, {"µg/√Hz", "ug/sqrt(Hz)", "ug/rthz", nullptr}},
};

std::string describe(std::string_view name, const UnitInfo* u) {
  std::string s = "'" + std::string(name) + "'";
  if (u) s += std::string(" (") + u->quantity + ")";
  return s;
}

}  // namespace

const UnitInfo* find_unit(std::string_view name) {
  for (const auto& e : kTable) {
    if (name == e.info.canonical) return &e.info;
    for (const char* a : e.aliases) {
      if (a == nullptr) break;
      if (name == a) return &e.info;
    }
  }
  return nullptr;
}

std::vector<std::string> known_units() {
  std::vector<std::string> v;
  for (const auto& e : kTable) v.emplace_back(e.info.canonical);
  return v;
}

bool same_quantity(std::string_view a, std::string_view b) {
  const UnitInfo* ua = find_unit(a);
  const UnitInfo* ub = find_unit(b);
  return ua && ub && std::string_view(ua->quantity) == ub->quantity;
}

double convert(double value, std::string_view from, std::string_view to) {
  const UnitInfo* f = find_unit(from);
  const UnitInfo* t = find_unit(to);
  if (!f || !t) {
    std::string which = !f ? describe(from, nullptr) : describe(to, nullptr);
    throw UnitError("unknown unit " + which +
                    " (known: deg/h, deg/rth, deg/h/rth, deg/h/h, arcsec, deg, ppm, "
                    "deg/h/uT, deg/h/C, deg/h/(C/min), ug, ug/rtHz and their multiples; docs/acceptance.md)");
  }
  if (std::string_view(f->quantity) != t->quantity)
    throw UnitError(describe(from, f) + " and " + describe(to, t) + " measure different quantities");
  if (f == t) return value;
  return value * f->to_base / t->to_base;
}

}  // namespace fogrig::acceptance
