// The thermal procedure (docs/methods/ground.md §5): the cyclogram that yields the 10 cells of the
// two-factor design, 4 hold segments (G = 0) per temperature level and 2 ramp segments per
// gradient cell, each `segment_samples` long (240 000 = 20 min at 200 Hz), in two cycles
// (cycle 1 = model fit, cycle 2 = validation).
//
// The cyclogram is made of eight tasks: four holds (10, 20, 30, 40 °C; 4 segments each) and
// four passes (up through 10, 20, 30 and down through 40, 30, 20, twice each; a ramp segment
// is centred on the IMU crossing its level). Between tasks, and between the segments of a
// pass, the IMU is moved by the time-optimal two-phase (full heating / full cooling) set-point
// profile of procedures/thermal_transit.hpp, which lands it settled at a hold level, or on the
// ramp at exactly the gradient G (air lead τ_imu·G) a little before a ramp segment starts. The
// order of the eight tasks is the one with the least transit time from the start state (IMU
// settled at ambient + self-heating), found by trying all of them at expansion.
// Temperatures are the IMU's (its stream). Closed-loop checks keep it honest on a real chamber
// whose time constants differ from the parameters: a hold starts only when the IMU has stayed in
// its band, and a ramp segment starts on the IMU's crossing of level − 2.5 °C (at G, 10 min
// before the level), whatever the open-loop phases achieved.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>

#include "procedures/library.hpp"
#include "procedures/thermal_transit.hpp"

namespace fogrig::procedures::library {

using nlohmann::json;

namespace {

std::string fmt(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf;
}

struct Task {
  bool pass = false;
  double sign = 0.0;           // passes: +1 up, −1 down
  std::vector<double> levels;  // holds: one level
  ThermalState entry, exit;    // IMU state at the start of the first / end of the last segment
};

struct Cyclogram {
  Builder& b;
  const ThermalDesign& d;
  ThermalPlant plant;
  ThermalState cur;  // the IMU state the plan expects

  static constexpr double kEntryMarginC = 0.25;  // land on the ramp this far before the segment

  double G() const { return d.grad_c_per_min / 60.0; }  // °C/s
  double ramp_lead() const { return d.imu_time_constant_s * G(); }
  double half_span() const {
    return d.grad_c_per_min * (static_cast<double>(d.segment_samples) / b.rig().imu_rate_hz) / 60.0 / 2.0;
  }
  // Where a ramp segment at `level` (direction sg) starts and ends, and where we land before it.
  ThermalState seg_start(double level, double sg) const {
    return {level - sg * half_span(), sg * ramp_lead()};
  }
  ThermalState landing(double level, double sg) const {
    return {level - sg * (half_span() + kEntryMarginC), sg * ramp_lead()};
  }
  ThermalState seg_end(double level, double sg) const { return {level + sg * half_span(), sg * ramp_lead()}; }

  Task hold_task(double T) const { return {false, 0.0, {T}, {T, 0.0}, {T, 0.0}}; }
  Task pass_task(double sg, std::vector<double> levels) const {
    Task t{true, sg, levels, landing(levels.front(), sg), seg_end(levels.back(), sg)};
    return t;
  }

  // The time a move costs in the plan (transit, or the fallback's estimate).
  double move_cost(ThermalState from, ThermalState to) const {
    if (auto t = fastest_transit(plant, from, to)) return t->duration_s();
    return 1800.0 + 300.0 * std::abs(to.imu_c - from.imu_c);
  }
  // Set point (chamber air, °C) that gives full power in a phase ending with IMU-equivalent air a_end.
  double full_power_sp(double u, double a_end) const {
    const double a = a_end - d.imu_offset_c;
    return u > 0 ? a + plant.heat_c_per_s * d.air_time_constant_s + 1.0
                 : a - plant.cool_c_per_s * d.air_time_constant_s - 1.0;
  }

  // The phases that move the IMU to `to` (open loop, full power one way then the other);
  // empty when no transit was found or none is needed.
  std::vector<ChamberPhase> transit_phases(ThermalState to, bool& found) {
    std::vector<ChamberPhase> out;
    const auto t = fastest_transit(plant, cur, to);
    found = t.has_value();
    if (!t) return out;
    const ThermalState end = advance(plant, t->mid, t->u2, t->t2);
    const std::array<std::pair<double, double>, 2> phases{{{t->u1, t->t1}, {t->u2, t->t2}}};
    const std::array<double, 2> a_end{t->mid.imu_c + t->mid.lead_c, end.imu_c + end.lead_c};
    for (std::size_t i = 0; i < 2; ++i) {
      const auto [u, secs] = phases[i];
      if (secs < 0.5) continue;
      out.push_back({std::round(full_power_sp(u, a_end[i]) * 10.0) / 10.0, std::round(secs * 10.0) / 10.0,
                     std::nullopt, std::nullopt});
    }
    cur = end;
    return out;
  }

  void hold(double T, int first_cycle_segments, int segments) {
    const double dT = T - cur.imu_c;
    bool found = false;
    auto phases = transit_phases({T, 0.0}, found);
    if (found) {
      // Land settled: the set point at the air the IMU needs, in the same step.
      phases.push_back({T - d.imu_offset_c, 0.0, std::nullopt, std::nullopt});
      b.chamber_profile(std::move(phases), "IMU to " + fmt(T) + " °C (full power, then the hold set point)");
    } else {
      // Closed-loop fallback: an overdriven set point, back to the target near it.
      const double sg = dT >= 0 ? 1.0 : -1.0;
      const double D = std::min(10.0, 2.0 * std::abs(dT));
      b.chamber_set(T - d.imu_offset_c + sg * D, 0.0);
      b.wait_cross(T - sg * std::min(D / 2.5, std::abs(dT) / 2.0), sg > 0, 4 * 3600.0, 180.0 * std::abs(dT),
                   "IMU towards " + fmt(T) + " °C (overdrive)");
      b.chamber_set(T - d.imu_offset_c, 0.0);
    }
    b.wait_temp(T, d.hold_band_c, d.hold_stable_s, 4 * 3600.0, d.hold_stable_s);
    cur = {T, 0.0};
    for (int k = 0; k < segments; ++k) {
      const int cycle = k < first_cycle_segments ? 1 : 2;
      b.static_samples("hold" + fmt(T) + "-" + std::to_string(k + 1), d.segment_samples,
                       {{"temp_level_c", T}, {"grad_level_c_per_min", 0.0}, {"cycle", cycle}}, "hold");
    }
  }

  // Ramp through `levels` (direction sg), one segment each.
  void pass(double sg, const std::vector<double>& levels, int cycle) {
    const double Gm = d.grad_c_per_min;
    const double end_target = levels.back() + sg * (half_span() + 5.0);
    for (double T : levels) {
      const ThermalState land = landing(T, sg);
      const std::string onto = "IMU onto the " + std::string(sg > 0 ? "+" : "−") + fmt(Gm) +
                               " °C/min ramp before " + fmt(T) + " °C";
      bool found = false;
      auto phases = transit_phases(land, found);
      if (!found) {
        b.chamber_set(land.imu_c - d.imu_offset_c + sg * 10.0, 0.0);
        b.wait_cross(land.imu_c, sg > 0, 4 * 3600.0, 600.0, "IMU towards " + fmt(land.imu_c) + " °C");
      }
      // On the ramp: the air at its lead, the set point a further τ_air·G ahead, ramping at G.
      const double air = land.imu_c + land.lead_c - d.imu_offset_c;
      phases.push_back({std::round((air + sg * d.air_time_constant_s * G()) * 100.0) / 100.0, 0.0,
                        end_target - d.imu_offset_c + sg * (ramp_lead() + d.air_time_constant_s * G()), Gm});
      b.chamber_profile(std::move(phases), onto + (found ? " (full power, then the ramp)" : " (the ramp)"));
      const double from = seg_start(T, sg).imu_c;
      b.wait_cross(from, sg > 0, 4 * 3600.0, kEntryMarginC / Gm * 60.0,
                   "IMU crossing " + fmt(from) + " °C on the ramp");
      AcquireStep& seg = b.static_samples(
          std::string(sg > 0 ? "ramp+" : "ramp-") + fmt(T) + "-c" + std::to_string(cycle), d.segment_samples,
          {{"temp_level_c", T}, {"grad_level_c_per_min", sg * Gm}, {"cycle", cycle}}, "ramp");
      seg.from_crossing = true;
      cur = seg_end(T, sg);
    }
  }
};

}  // namespace

void append_thermal(Builder& b, const ThermalDesign& d) {
  b.mount(d.setup);
  b.table_position(b.table_for_azimuth(d.azimuth_deg));
  Cyclogram c{b, d, {}, {b.rig().ambient_c + d.imu_offset_c, 0.0}};
  c.plant.air_time_constant_s = d.air_time_constant_s;
  c.plant.imu_time_constant_s = d.imu_time_constant_s;
  c.plant.heat_c_per_s = d.max_heat_c_per_min / 60.0;
  c.plant.cool_c_per_s = d.max_cool_c_per_min / 60.0;

  // Tasks 0–3 holds, 4/5 the up passes, 6/7 the down passes (cycles 1 then 2).
  std::vector<Task> tasks{c.hold_task(10),
                          c.hold_task(20),
                          c.hold_task(30),
                          c.hold_task(40),
                          c.pass_task(+1, {10, 20, 30}),
                          c.pass_task(+1, {10, 20, 30}),
                          c.pass_task(-1, {40, 30, 20}),
                          c.pass_task(-1, {40, 30, 20})};
  // Move costs between the few distinct states, then the order with the least total.
  std::map<std::pair<int, int>, double> cost;  // (from task or −1 = start, to task)
  auto move = [&](int from, int to) {
    auto [it, fresh] = cost.try_emplace({from, to}, 0.0);
    if (fresh) it->second = c.move_cost(from < 0 ? c.cur : tasks[from].exit, tasks[to].entry);
    return it->second;
  };
  std::vector<int> order(tasks.size()), best;
  std::iota(order.begin(), order.end(), 0);
  double best_cost = 0;
  do {
    // The two passes of a direction are identical: keep the cycle-1 one first.
    if (std::find(order.begin(), order.end(), 4) > std::find(order.begin(), order.end(), 5)) continue;
    if (std::find(order.begin(), order.end(), 6) > std::find(order.begin(), order.end(), 7)) continue;
    double total = 0;
    int prev = -1;
    for (int t : order) {
      total += move(prev, t);
      if (!best.empty() && total >= best_cost) break;
      prev = t;
    }
    if (best.empty() || total < best_cost) {
      best = order;
      best_cost = total;
    }
  } while (std::next_permutation(order.begin(), order.end()));

  for (int t : best) {
    const Task& task = tasks[static_cast<std::size_t>(t)];
    if (task.pass)
      c.pass(task.sign, task.levels, (t == 4 || t == 6) ? 1 : 2);
    else
      c.hold(task.levels.front(), 2, 4);
  }
}

ProcedureSpec thermal() {
  ProcedureSpec s;
  s.name = "thermal";
  s.title = "Thermal sensitivity (two-factor cyclogram)";
  s.description =
      "The cyclogram of docs/methods/ground.md §5: levels 10/20/30/40 °C × gradients −0.25/0/+0.25 °C/min, "
      "10 cells, 4 "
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
