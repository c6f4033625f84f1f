// The time-optimal chamber moves (procedures/thermal_transit.hpp), and the thermal cyclogram
// they build, executed on the simulator's own chamber model (sim/chamber_model.hpp): every
// segment at its level and gradient, and the whole cyclogram's duration.
#include "procedures/thermal_transit.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>

#include "procedures/catalog.hpp"
#include "sim/chamber_model.hpp"

namespace fogrig::procedures {
namespace {

using nlohmann::json;

TEST(ThermalTransit, AdvanceComposesAndMatchesTheOdes) {
  const ThermalPlant p;
  const ThermalState s{20.0, 1.5};
  const auto a = advance(p, advance(p, s, 0.05, 100.0), 0.05, 250.0);
  const auto b = advance(p, s, 0.05, 350.0);
  EXPECT_NEAR(a.imu_c, b.imu_c, 1e-12);
  EXPECT_NEAR(a.lead_c, b.lead_c, 1e-12);
  // Euler integration of dT/dt = x/τ, dx/dt = u − x/τ.
  double T = s.imu_c, x = s.lead_c;
  for (int i = 0; i < 350000; ++i) {
    const double dT = x / p.imu_time_constant_s, dx = 0.05 - x / p.imu_time_constant_s;
    T += dT * 1e-3;
    x += dx * 1e-3;
  }
  EXPECT_NEAR(T, b.imu_c, 1e-5);
  EXPECT_NEAR(x, b.lead_c, 1e-5);
}

TEST(ThermalTransit, ReachesTheTargetStateFromEveryKindOfStart) {
  const ThermalPlant p;
  const double ramp = p.imu_time_constant_s * 0.25 / 60.0;  // lead on a 0.25 °C/min ramp
  const std::vector<std::pair<ThermalState, ThermalState>> cases = {
      {{12.5, ramp}, {17.25, ramp}},   // between two segments of an up pass
      {{17.5, -ramp}, {10.0, 0.0}},    // end of a down pass to the 10 °C hold
      {{10.0, 0.0}, {7.25, ramp}},     // from a hold, dip and come back up on the ramp
      {{32.5, ramp}, {42.75, -ramp}},  // over the top into a down pass
      {{25.0, 0.0}, {30.0, 0.0}},      // hold to hold
      {{30.0, 0.0}, {30.0, 0.0}},      // nothing to do
  };
  for (const auto& [from, to] : cases) {
    const auto t = fastest_transit(p, from, to);
    ASSERT_TRUE(t) << from.imu_c << " → " << to.imu_c;
    EXPECT_GE(t->t1, 0.0);
    EXPECT_GE(t->t2, 0.0);
    const auto end = advance(p, advance(p, from, t->u1, t->t1), t->u2, t->t2);
    EXPECT_NEAR(end.imu_c, to.imu_c, 1e-6) << from.imu_c << " → " << to.imu_c;
    EXPECT_NEAR(end.lead_c, to.lead_c, 1e-6) << from.imu_c << " → " << to.imu_c;
  }
  // Between segments of a pass the move takes well under the 20 min of riding the ramp.
  const auto gap = fastest_transit(p, {12.5, ramp}, {17.25, ramp});
  EXPECT_LT(gap->duration_s(), 9.0 * 60.0);
}

// Runs the chamber steps of a plan on sim::ChamberModel (1 s steps) and records, per segment,
// the IMU temperature and its rate at the start, middle and end.
struct Executed {
  double duration_s = 0;
  struct Seg {
    std::string label;
    double level = 0, grad = 0;
    double t_start = 0, t_mid = 0, t_end = 0;  // IMU °C
    double g_start = 0, g_mid = 0, g_end = 0;  // IMU °C/min
  };
  std::vector<Seg> segs;
};

Executed execute(const Plan& plan, const sim::ChamberModelParams& mp, double rate_hz) {
  sim::ChamberModel m(mp);
  Executed out;
  double t = 0;
  auto run_for = [&](double s) {
    t += s;
    m.advance_to(t);
  };
  for (const Step& s : plan.steps) {
    if (s.group == StepGroup::cleanup) break;
    if (const auto* w = s.get_if<WaitStep>()) {
      run_for(w->duration_s);
    } else if (const auto* chamber = s.get_if<ChamberStep>()) {
      const ChamberStep& c = *chamber;
      if (c.action == ChamberAction::set_point) {
        m.terminate();
        m.set_set_point(*c.set_point_c);
      } else if (c.action == ChamberAction::ramp) {
        m.terminate();
        m.set_ramp_rate(*c.rate_c_per_min);
        m.set_ramp_target(*c.target_c);
        m.start();
      } else if (c.action == ChamberAction::profile) {
        for (const auto& ph : c.phases) {
          m.terminate();
          m.set_set_point(ph.set_point_c);
          if (ph.ramp_to_c) {
            m.set_ramp_rate(*ph.rate_c_per_min);
            m.set_ramp_target(*ph.ramp_to_c);
            m.start();
          }
          run_for(ph.duration_s);
        }
      } else if (c.action == ChamberAction::wait_temp) {
        double in_band = 0;
        for (double waited = 0;; waited += 1.0) {
          const double T = m.imu_temp_c();
          if (c.cross != Crossing::none) {
            if (c.cross == Crossing::up ? T >= *c.target_c : T <= *c.target_c) break;
          } else if (std::abs(T - *c.target_c) <= c.band_c) {
            if ((in_band += 1.0) > c.stable_s) break;
          } else {
            in_band = 0;
          }
          if (waited > c.timeout_s) throw std::runtime_error("timeout in " + s.title);
          run_for(1.0);
        }
      }
    } else if (const auto* a = s.get_if<AcquireStep>()) {
      const double len = static_cast<double>(a->samples) / rate_hz;
      Executed::Seg g;
      g.label = a->label;
      g.level = a->conditions.value("temp_level_c", 0.0);
      g.grad = a->conditions.value("grad_level_c_per_min", 0.0);
      g.t_start = m.imu_temp_c();
      g.g_start = m.imu_temp_rate_c_per_s() * 60;
      run_for(len / 2);
      g.t_mid = m.imu_temp_c();
      g.g_mid = m.imu_temp_rate_c_per_s() * 60;
      run_for(len / 2);
      g.t_end = m.imu_temp_c();
      g.g_end = m.imu_temp_rate_c_per_s() * 60;
      out.segs.push_back(g);
    }
  }
  out.duration_s = t;
  return out;
}

TEST(ThermalCyclogram, EverySegmentAtItsLevelAndGradientAndTheWholeUnder12Point6Hours) {
  RigInfo rig;
  rig.ambient_c = 22.0;
  const Plan plan = Catalog::builtin().expand("thermal", json::object(), rig);
  sim::ChamberModelParams mp;  // the defaults the procedure's parameters describe
  mp.ambient_c = 22.0;
  mp.imu_starts_warm = true;
  const Executed e = execute(plan, mp, 200.0);
  ASSERT_EQ(e.segs.size(), 28u);
  for (const auto& g : e.segs) {
    if (g.grad == 0.0) {
      for (double T : {g.t_start, g.t_mid, g.t_end}) EXPECT_NEAR(T, g.level, 0.3) << g.label;
      for (double r : {g.g_start, g.g_mid, g.g_end}) EXPECT_NEAR(r, 0.0, 0.01) << g.label;
    } else {
      EXPECT_NEAR(g.t_mid, g.level, 0.05) << g.label << ": the segment is centred on the level crossing";
      for (double r : {g.g_start, g.g_mid, g.g_end}) EXPECT_NEAR(r, g.grad, 0.01 * 0.25) << g.label;
    }
  }
  std::printf("[ rig time ] thermal cyclogram on the chamber model: %.0f s (%.2f h; segments alone %.2f h)\n",
              e.duration_s, e.duration_s / 3600, 28 * 20.0 / 60);
  EXPECT_LT(e.duration_s, 12.6 * 3600);  // 12.55 h: the 28 segments are 9.33 h
  EXPECT_GT(e.duration_s, 28 * 1200.0);
}

}  // namespace
}  // namespace fogrig::procedures
