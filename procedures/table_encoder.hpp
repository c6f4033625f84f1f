// The table's encoder angle over a rate segment, on the run's sample clock (pure helpers of the
// engine's rate acquisition, procedures/step_acquire.cpp). The rate ladder divides the angle the
// encoder turned between two tagged readings by the readings' interval, so the table's rate
// instability cancels (pipelines/rate_ladder.hpp, docs/methods/ground.md).
//
// Clocks: a tagged reading (rig::TaggedPosition) carries the controller's time of it on the rig's
// common clock, which the IMU frames' time tags count (µs, wrapping at 2³²); the run's sample clock
// is index / rate_hz (the clock the pipelines' segment start times use). A received sample's
// index and time tag (ClockPoint) relate the two.
#pragma once

#include <cstdint>

#include "procedures/imu_recorder.hpp"

namespace fogrig::procedures {

// The run-clock time (s) of a reading at rig time `reading_s`, from the sample `at`. The time
// tag wraps every 2³² µs (71.6 min): the reading must lie within ±35.8 min of that sample, as a
// reading taken while the sample is the last one received does.
double run_clock_s(double reading_s, const ClockPoint& at, double rate_hz);

// The angle (°) turned from a reading `from_deg` to a reading `to_deg`, both wrapped to
// (−180°, 180°], when about `expected_deg` was expected (commanded rate × interval): the expected
// angle plus the wrapped difference, so whole turns come from the expectation and the rest from
// the encoder.
double turned_deg(double from_deg, double to_deg, double expected_deg);

}  // namespace fogrig::procedures
