// Inputs of the ground-calibration pipelines, shaped like what a stored run provides: a list of
// segments, each with a label, its conditions (the `segments.conditions` JSON of storage) and
// per-gyro rate samples, plus the site. The lead's run loader fills these from storage; tests
// fill them from pipelines/testing/synthetic.hpp. Value types, no I/O.
//
// Attitude of a setup (docs/methods/ground.md §6, cyclic roles, all right-handed; ψ = azimuth_deg):
//   "Z" up: X_P at azimuth ψ, Y_P at ψ − 90°;   "X" up: Y_P at ψ, Z_P at ψ − 90°;
//   "Y" up: Z_P at ψ, X_P at ψ − 90°.
// A positive table rate (right-handed about up, counter-clockwise from above) makes
// ψ(t) = ψ0 − ω_t·t; for turn and rate segments azimuth_deg is ψ0, the azimuth at the first
// sample.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/earth.hpp"
#include "core/frames.hpp"

namespace fogrig::pipelines {

enum class Setup { z_up, x_up, y_up };

// "Z" | "X" | "Y" (case-insensitive; "Z_up" etc. also accepted). Throws std::invalid_argument
// naming the value.
Setup parse_setup(std::string_view s);
std::string_view to_string(Setup s);

// R_L_P of the unit in a setup with its first horizontal axis at azimuth ψ (rad).
core::Mat3 R_L_P_setup(Setup setup, double azimuth_rad);
// The P axis that points up in a setup (unit vector in P).
core::Vec3 up_axis_P(Setup setup);

struct SegmentConditions {
  std::optional<double> azimuth_deg;           // ψ (static) or ψ0 (turn, rate)
  Setup setup = Setup::z_up;                   // which P axis is up
  std::optional<bool> shield;                  // magnetic shield fitted
  std::optional<double> temp_level_c;          // thermal: temperature level T
  std::optional<double> grad_level_c_per_min;  // thermal: gradient level G
  std::optional<double> rate_dps;              // table rate (signed, right-handed about up)
  std::optional<double> turn_deg;              // measured turn angle Θ_T* (signed like the rate)
  std::optional<int> cycle;                    // thermal: temperature cycle (1 = fit, 2 = validation)
  // Rate segments: the angle the table's encoder says it turned (°, unwrapped, signed like the
  // rate) between two position readings at rig times table_angle_start_s / table_angle_end_s
  // (s on the run's clock, sample index / rate_hz, like SegmentData::start_s).
  std::optional<double> table_angle_deg;
  std::optional<double> table_angle_start_s;
  std::optional<double> table_angle_end_s;
  // The Helmholtz coil's current during the segment (A, signed: the mean of the source's read-back
  // at both ends); absent or 0 = no applied field.
  std::optional<double> coil_current_a;

  // From the storage conditions JSON (keys as above, "setup": "Z"|"X"|"Y", "cycle": int; unknown keys are
  // ignored). Throws std::invalid_argument naming a key of the wrong type or a bad setup.
  static SegmentConditions from_json(const nlohmann::json& j);
  nlohmann::json to_json() const;
};

struct SegmentData {
  std::string label;
  std::string kind;  // static | turn | rate | ramp | hold | ...
  SegmentConditions conditions;
  std::vector<std::vector<double>> rate_rads;  // [gyro 0..][sample], rad/s (one value per T0)
  // optional [gyro][sample] gyro temperature, °C, as float (exact for the stored 1/256 °C counts)
  std::vector<std::vector<float>> temp_c;
  std::optional<double> start_s;  // time of the first sample from the run start, s

  std::size_t samples() const { return rate_rads.empty() ? 0 : rate_rads.front().size(); }
};

struct RunData {
  std::optional<std::int64_t> run;
  core::Site site;
  double rate_hz = 200.0;  // sample rate; T0 = 1 / rate_hz
  std::vector<SegmentData> segments;
};

// Start time (s) of every segment: start_s where given, else the end of the previous segment
// (segments taken as contiguous, in list order, from 0).
std::vector<double> segment_start_times(const RunData& data);

// Mean of a sample vector; throws std::invalid_argument naming `what` when it is empty.
double mean_of(const std::vector<double>& v, std::string_view what);

// Checks a RunData: rate_hz > 0, every segment has the same number of gyros ≥ min_gyros and
// equally long channels. Throws std::invalid_argument naming the segment and the problem.
void validate(const RunData& data, int min_gyros);

}  // namespace fogrig::pipelines
