// The pure helpers of the rate segments' encoder angle: rig time onto the run's sample clock
// across the time tag's wrap, and the angle turned between two wrapped readings.
#include "procedures/table_encoder.hpp"

#include <gtest/gtest.h>

namespace fogrig::procedures {
namespace {

TEST(TableEncoder, AReadingMapsOntoTheRunClockFromTheLastSample) {
  // Sample 1000 of the run carries time tag 7 s: a reading at 7.0123 s is 12.3 ms after it.
  const ClockPoint at{1000, 7000000};
  EXPECT_NEAR(run_clock_s(7.0123, at, 200.0), 1000 / 200.0 + 0.0123, 1e-9);
  EXPECT_NEAR(run_clock_s(6.99, at, 200.0), 5.0 - 0.01, 1e-9);  // a reading just before it
}

TEST(TableEncoder, TheTimeTagWrapsAt2To32Microseconds) {
  const double wrap_s = 4294.967296;
  // The sample's tag wrapped (the unit has run 1.5 wraps); the controller's clock did not.
  const ClockPoint at{500000, 100};  // tag 100 µs
  EXPECT_NEAR(run_clock_s(wrap_s + 0.0001 + 0.25, at, 200.0), 2500.0 + 0.25, 1e-6);
  // A reading just before the wrap, the sample just after it.
  EXPECT_NEAR(run_clock_s(wrap_s - 0.002, at, 200.0), 2500.0 - 0.0021, 1e-6);
  // A reading 2 wraps later in the controller's clock maps the same.
  EXPECT_NEAR(run_clock_s(3 * wrap_s + 0.0001 + 0.25, at, 200.0), 2500.25, 1e-6);
}

TEST(TableEncoder, TheTurnedAngleTakesWholeTurnsFromTheExpectation) {
  EXPECT_NEAR(turned_deg(10.0, 30.001, 20.0), 20.001, 1e-12);
  // 10 °/s for 100 s: 1000° = 2 turns + 280°; wrapped readings 0° then −80°.
  EXPECT_NEAR(turned_deg(0.0, -80.0 + 0.0003, 1000.0), 1000.0003, 1e-9);
  // Negative rates, across ±180°.
  EXPECT_NEAR(turned_deg(-170.0, 175.0, -15.0), -15.0, 1e-12);
  // A reading off the expectation by more than half a turn is not mistaken for a whole turn
  // more: the remainder is what it is, and the pipeline's tolerance refuses it.
  EXPECT_NEAR(turned_deg(0.0, 90.0, 0.0), 90.0, 1e-12);
}

}  // namespace
}  // namespace fogrig::procedures
