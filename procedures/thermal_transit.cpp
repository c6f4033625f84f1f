#include "procedures/thermal_transit.hpp"

#include <cmath>

namespace fogrig::procedures {

ThermalState advance(const ThermalPlant& p, ThermalState s, double u, double t) {
  const double ti = p.imu_time_constant_s;
  const double a = -std::expm1(-t / ti);  // 1 − e^(−t/τ)
  const double x_inf = u * ti;
  return {s.imu_c + u * t + (s.lead_c - x_inf) * a, x_inf + (s.lead_c - x_inf) * (1.0 - a)};
}

namespace {

// Phase 2 (slope u2) from `mid` must end at lead x1: its duration, or < 0 if unreachable.
double second_phase(const ThermalPlant& p, ThermalState mid, double u2, double x1) {
  const double x_inf = u2 * p.imu_time_constant_s;
  const double num = mid.lead_c - x_inf, den = x1 - x_inf;
  if (den == 0.0 || num / den < 1.0) return -1.0;
  return p.imu_time_constant_s * std::log(num / den);
}

std::optional<Transit> solve(const ThermalPlant& p, ThermalState from, ThermalState to, double u1, double u2,
                             double max_s) {
  // The end temperature as a function of the first phase's duration (NaN where phase 2
  // cannot reach the lead), scanned for the first sign change, then bisected.
  auto miss = [&](double t1, double* t2_out) {
    const ThermalState mid = advance(p, from, u1, t1);
    const double t2 = second_phase(p, mid, u2, to.lead_c);
    if (t2 < 0) return std::nan("");
    if (t2_out) *t2_out = t2;
    return advance(p, mid, u2, t2).imu_c - to.imu_c;
  };
  constexpr double step = 5.0;
  double prev_t = -1, prev_m = std::nan("");
  for (double t1 = 0.0; t1 <= max_s; t1 += step) {
    const double m = miss(t1, nullptr);
    if (std::isnan(m)) continue;
    if (m == 0.0 || (!std::isnan(prev_m) && (prev_m < 0) != (m < 0) && t1 - prev_t <= step * 1.5)) {
      double lo = std::isnan(prev_m) ? t1 : prev_t, hi = t1, mlo = std::isnan(prev_m) ? m : prev_m;
      for (int i = 0; i < 80 && hi - lo > 1e-6; ++i) {
        const double mid_t = 0.5 * (lo + hi);
        const double mm = miss(mid_t, nullptr);
        if (std::isnan(mm) || (mm < 0) == (mlo < 0)) {
          lo = mid_t;
          if (!std::isnan(mm)) mlo = mm;
        } else {
          hi = mid_t;
        }
      }
      Transit tr;
      tr.u1 = u1;
      tr.u2 = u2;
      tr.t1 = hi;
      if (std::isnan(miss(hi, &tr.t2))) return std::nullopt;
      tr.mid = advance(p, from, u1, hi);
      return tr;
    }
    prev_t = t1;
    prev_m = m;
  }
  return std::nullopt;
}

}  // namespace

std::optional<Transit> fastest_transit(const ThermalPlant& p, ThermalState from, ThermalState to,
                                       double max_s) {
  const double h = p.heat_c_per_s, c = -p.cool_c_per_s;
  std::optional<Transit> best;
  for (auto [u1, u2] : {std::pair{h, c}, std::pair{c, h}}) {
    auto t = solve(p, from, to, u1, u2, max_s);
    if (t && (!best || t->duration_s() < best->duration_s())) best = t;
  }
  return best;
}

}  // namespace fogrig::procedures
