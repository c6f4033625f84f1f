#include "procedures/table_encoder.hpp"

#include <cmath>

namespace fogrig::procedures {

double run_clock_s(double reading_s, const ClockPoint& at, double rate_hz) {
  constexpr double kWrapUs = 4294967296.0;  // 2³² µs
  double d_us = std::fmod(reading_s * 1e6 - static_cast<double>(at.time_us), kWrapUs);
  if (d_us < -kWrapUs / 2) d_us += kWrapUs;
  if (d_us >= kWrapUs / 2) d_us -= kWrapUs;
  return static_cast<double>(at.index) / rate_hz + d_us * 1e-6;
}

double turned_deg(double from_deg, double to_deg, double expected_deg) {
  double r = std::fmod(to_deg - from_deg - expected_deg, 360.0);
  if (r > 180.0) r -= 360.0;
  if (r <= -180.0) r += 360.0;
  return expected_deg + r;
}

}  // namespace fogrig::procedures
