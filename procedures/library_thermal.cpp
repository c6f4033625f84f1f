// The thermal procedure (methods.md §5): the cyclogram that yields the 10 cells of the
// two-factor design, 4 hold segments (G = 0) per temperature level and 2 ramp segments per
// gradient cell, each `segment_samples` long (240 000 = 20 min at 200 Hz), in two cycles
// (cycle 1 = model fit, cycle 2 = validation).
//
// Ordering (minimises transitions; the passes at ±0.25 °C/min are the bulk of the time):
//   hold 10 (×4) → launch up at 6 → +10, +20, +30 → hold 30 (×4) → hold 40 (×4)
//   → launch down at 44 → −40, −30, −20 → hold 20 (×4) → launch up at 6 → +10, +20, +30
//   → launch down at 44 → −40, −30, −20.
// Temperatures are the IMU's (its stream); the chamber set point is the air, offset by the
// unit's self-heating imu_offset_c. A hold is approached with an overdriven set point (D) that
// falls back to the target when the IMU is within s of it, then waits for the band to be held.
// A ramp is launched from a settled temperature by a set-point boost (air at its power limit for
// the time it needs to lead the IMU by τ_imu·G), then the set point jumps to the steady lead
// (τ_air + τ_imu)·G and ramps at G; the IMU gradient is then within 3 % of G after 5 min. A ramp
// segment starts when the IMU crosses level − 2.5 °C (G·10 min before the level) and lasts
// 20 min, so it is centred on the crossing of the level.
#include <cmath>

#include "procedures/library.hpp"

namespace fogrig::procedures::library {

using nlohmann::json;

namespace {

struct Cyclogram {
  Builder& b;
  const ThermalDesign& d;
  double cur;  // the IMU temperature the plan expects, °C

  double half_span() const {
    return d.grad_c_per_min * (static_cast<double>(d.segment_samples) / b.rig().imu_rate_hz) / 60.0 / 2.0;
  }

  // To a settled temperature T (IMU).
  void approach(double T, double band, double stable_s) {
    const double dT = T - cur;
    const double sg = dT >= 0 ? 1.0 : -1.0;
    const double D = std::min(10.0, 2.0 * std::abs(dT));
    const double s = std::min(D / 2.5, std::abs(dT) / 2.0);
    const double expected = 300.0 + 150.0 * std::abs(dT);
    if (std::abs(dT) > 2 * band) {
      b.chamber_set(T - d.imu_offset_c + sg * D, 0.0);
      b.wait_cross(T - sg * s, sg > 0, 4 * 3600.0, expected * 0.6,
                   "IMU towards " + fmt(T) + " °C (overdrive)");
    }
    b.chamber_set(T - d.imu_offset_c, 0.0);
    b.wait_temp(T, band, stable_s, 4 * 3600.0, expected * 0.4 + stable_s);
    cur = T;
  }

  void hold(double T, int first_cycle_segments, int segments) {
    approach(T, d.hold_band_c, d.hold_stable_s);
    for (int k = 0; k < segments; ++k) {
      const int cycle = k < first_cycle_segments ? 1 : 2;
      b.static_samples("hold" + fmt(T) + "-" + std::to_string(k + 1), d.segment_samples,
                       {{"temp_level_c", T}, {"grad_level_c_per_min", 0.0}, {"cycle", cycle}}, "hold");
    }
  }

  // From a settled start temperature, ramp through `levels` (sign sg), one segment each.
  void pass(double start, double sg, const std::vector<double>& levels, int cycle) {
    approach(start, 0.3, 60.0);
    const double G = d.grad_c_per_min;
    const double lim = sg > 0 ? d.max_heat_c_per_min : d.max_cool_c_per_min;
    const double lead_air = G / 60.0 * d.imu_time_constant_s;  // air ahead of the IMU on the ramp
    const double lead_sp = lead_air + G / 60.0 * d.air_time_constant_s;
    const double boost_s = std::max(1.0, std::round(lead_air / (lim / 60.0)));
    const double air0 = start - d.imu_offset_c;
    b.chamber_set(air0 + sg * 30.0);
    b.wait(boost_s);
    b.chamber_set(air0 + sg * lead_sp);
    const double end = levels.back() + sg * (half_span() + 5.0);
    b.chamber_ramp(end - d.imu_offset_c + sg * lead_sp, G, 0.0);
    double at = start;
    for (double T : levels) {
      const double from = T - sg * half_span();
      b.wait_cross(from, sg > 0, 4 * 3600.0, std::abs(from - at) / G * 60.0,
                   "IMU crossing " + fmt(from) + " °C on the ramp");
      b.static_samples(std::string(sg > 0 ? "ramp+" : "ramp-") + fmt(T) + "-c" + std::to_string(cycle),
                       d.segment_samples,
                       {{"temp_level_c", T}, {"grad_level_c_per_min", sg * G}, {"cycle", cycle}}, "ramp");
      at = T + sg * half_span();
    }
    cur = at;
  }

  static std::string fmt(double x) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", x);
    return buf;
  }
};

}  // namespace

void append_thermal(Builder& b, const ThermalDesign& d) {
  b.mount(d.setup);
  b.table_position(b.table_for_azimuth(d.azimuth_deg));
  Cyclogram c{b, d, b.rig().ambient_c + d.imu_offset_c};
  const double h = c.half_span();
  const double lo = 10.0 - h - 1.5, hi = 40.0 + h + 1.5;  // launch points of the passes
  c.hold(10.0, 2, 4);
  c.pass(lo, +1.0, {10.0, 20.0, 30.0}, 1);
  c.hold(30.0, 2, 4);
  c.hold(40.0, 2, 4);
  c.pass(hi, -1.0, {40.0, 30.0, 20.0}, 1);
  c.hold(20.0, 2, 4);
  c.pass(lo, +1.0, {10.0, 20.0, 30.0}, 2);
  c.pass(hi, -1.0, {40.0, 30.0, 20.0}, 2);
}

ProcedureSpec thermal() {
  ProcedureSpec s;
  s.name = "thermal";
  s.title = "Thermal sensitivity (two-factor cyclogram)";
  s.description =
      "The cyclogram of methods.md §5: levels 10/20/30/40 °C × gradients −0.25/0/+0.25 °C/min, 10 cells, 4 "
      "hold "
      "segments and 2 ramp segments per cell, each segment_samples long, in two cycles; the IMU temperature "
      "(its stream) drives every wait. The chamber parameters shape the set-point profile.";
  s.params = {
      {"setup",
       "string",
       "",
       "the axis up (the gyro under test is vertical)",
       "Z",
       std::nullopt,
       std::nullopt,
       {"Z", "X", "Y"}},
      {"azimuth_deg", "number", "deg", "azimuth of the first horizontal axis", 0.0, -360.0, 360.0, {}},
      {"segment_samples",
       "integer",
       "",
       "samples per segment (240000 = 20 min at 200 Hz)",
       240000,
       200,
       2400000,
       {}},
      {"grad_c_per_min", "number", "°C/min", "the gradient level G", 0.25, 0.05, 1.0, {}},
      {"imu_offset_c",
       "number",
       "°C",
       "steady IMU temperature minus chamber air (self-heating)",
       3.0,
       -10.0,
       20.0,
       {}},
      {"air_time_constant_s", "number", "s", "chamber air time constant", 300.0, 1.0, 7200.0, {}},
      {"imu_time_constant_s", "number", "s", "IMU time constant (to the air)", 900.0, 1.0, 36000.0, {}},
      {"max_heat_c_per_min", "number", "°C/min", "air slope at full heating power", 3.0, 0.1, 50.0, {}},
      {"max_cool_c_per_min", "number", "°C/min", "air slope at full cooling power", 2.0, 0.1, 50.0, {}},
      {"hold_band_c",
       "number",
       "°C",
       "a hold starts when the IMU stays within this band…",
       0.3,
       0.01,
       5.0,
       {}},
      {"hold_stable_s", "number", "s", "…for this long", 120.0, 0.0, 36000.0, {}},
  };
  s.expand = [](const json& p, const RigInfo& rig) {
    ThermalDesign d;
    d.setup = p.at("setup").get<std::string>();
    d.azimuth_deg = p.at("azimuth_deg").get<double>();
    d.segment_samples = p.at("segment_samples").get<std::int64_t>();
    d.grad_c_per_min = p.at("grad_c_per_min").get<double>();
    d.imu_offset_c = p.at("imu_offset_c").get<double>();
    d.air_time_constant_s = p.at("air_time_constant_s").get<double>();
    d.imu_time_constant_s = p.at("imu_time_constant_s").get<double>();
    d.max_heat_c_per_min = p.at("max_heat_c_per_min").get<double>();
    d.max_cool_c_per_min = p.at("max_cool_c_per_min").get<double>();
    d.hold_band_c = p.at("hold_band_c").get<double>();
    d.hold_stable_s = p.at("hold_stable_s").get<double>();
    Builder b(rig);
    append_thermal(b, d);
    return b.finish({"thermal"});
  };
  return s;
}

}  // namespace fogrig::procedures::library
