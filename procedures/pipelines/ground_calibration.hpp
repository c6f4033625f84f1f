// The ground-calibration pipeline (docs/methods/ground.md): one run of the library's
// ground-calibration procedure cut into its parts, each part's pipeline run on its own segments
// (multiposition → biases, axes-m1 and axes-m2 → misalignment, rate-ladder → scale factors with
// those axes, thermal → drift model, magnetic, noise), their parameters merged into one
// Result, and the calibration file's values (biases referred to T_ref by the drift model,
// validity ranges).
//
// It reads no sample itself: plan_ground_calibration decides from the segments' metadata which
// segments each part takes (and which channels it needs); run_ground_calibration then asks the
// caller's PartLoader for one part at a time, in pipeline order, and drops it once that part's
// pipelines have run — so a caller that loads lazily holds one part of the run at a time.
// Pure apart from the loader and annotator it is given; not thread-safe per call (the callbacks
// run on the calling thread). Errors: std::invalid_argument naming the segment (bad conditions,
// too few gyros) or the run (no bias statics); a part's own failure is reported in
// diagnostics.skipped, not thrown.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "core/gyro_model.hpp"
#include "core/parallel.hpp"
#include "procedures/pipelines/result.hpp"
#include "procedures/pipelines/segment_data.hpp"

namespace fogrig::pipelines {

// What the plan needs of a stored segment, before any of its samples is read.
struct GroundSegment {
  std::int64_t id = 0;
  std::string label;
  std::string kind;
  nlohmann::json conditions = nlohmann::json::object();  // the stored conditions JSON
};

// The parts, in the order run_ground_calibration loads them. other_statics: the static segments
// that are neither bias positions nor thermal cells (noise, magnetic, axes), whose own means
// feed the multiposition bias-instability term.
enum class GroundPart { statics, other_statics, motion, rates, thermal, magnetic, noise };
inline constexpr int kGroundParts = 7;

struct GroundPartPlan {
  std::vector<std::int64_t> segments;  // ids, in the run's order
  bool temperatures = false;           // the part's pipeline (or its bias referencing) reads temp_c
  bool indices = false;                // it holds turn or rate segments (gaps filled from the indices)
};

struct GroundPlan {
  std::array<GroundPartPlan, kGroundParts> parts;
  bool marked_parts = false;          // by the segments' "part" condition (the library's procedure)
  double max_rate_dps = 0.0;          // largest |rate_dps| of any segment, 0 without one
  double grad_min_c_per_min = -0.05;  // the thermal segments' gradient levels, at least ±0.05
  double grad_max_c_per_min = 0.05;
  const GroundPartPlan& operator[](GroundPart p) const { return parts[static_cast<int>(p)]; }
};

// Thermal segments carry temp_level_c, grad_level_c_per_min or cycle.
bool is_thermal_conditions(const nlohmann::json& conditions);

// The parts of a run from its segments (those with stored samples, in run order): by the "part"
// condition where any segment has one, else by kind and conditions (statics for the biases: not
// thermal, the shielded ones when there are any). Throws std::invalid_argument
// "segment 'LABEL': …" for conditions the pipelines cannot read.
GroundPlan plan_ground_calibration(std::span<const GroundSegment> segments);

// Mean gyro temperature (°C) and its slope (°C/min) of gyro g (1-based) over a segment; 25 °C
// and 0 when the segment has no temperature series for it.
std::pair<double, double> segment_temperature(const SegmentData& s, int g, double rate_hz);

struct GroundCalibrationInput {
  std::optional<std::int64_t> run;
  core::Site site;
  double rate_hz = 200.0;
  std::vector<std::string> gyro_names;  // the stream's rate channels (≥ 4; the first 4 are calibrated)
  // The gyros' temperature range over the run's segments (°C), when the caller has it (the
  // store's chunk summaries); the calibration file keeps its default range without it.
  std::optional<std::pair<double, double>> temp_range_c;
  bool simulated = false;              // parameters carry truth: add the accuracy summary
  core::Executor* executor = nullptr;  // for the noise part's ADEV (noise.hpp)
};

// The segments of one part, in the pipelines' shape (the ids of plan[part], in order).
using GroundPartLoader = std::function<RunData(GroundPart part, const GroundPartPlan& plan)>;
// Called with each sub-pipeline's result and the data it ran on, before the result is merged:
// the caller adds what it knows beyond the samples (the truth of a simulated run). Pipeline
// names: multiposition, axes-m1, axes-m2, rate-ladder, thermal, magnetic, noise.
using GroundAnnotator = std::function<void(const std::string& pipeline, Result& result, const RunData& data)>;

// The calibration file's values (the caller writes them as daq::Calibration).
struct GroundGyroCalibration {
  std::string name;
  double bias_dph = 0.0;  // referred to T_ref when a drift model was fitted
  double sf_ppm = 0.0;
  double asym_ppm = 0.0;
  std::optional<core::ThermalModel> thermal;  // terms without (0, 0)
};
struct GroundCalibrationFile {
  double rate_hz = 200.0;
  core::Misalignment misalignment;
  std::vector<GroundGyroCalibration> gyros;  // 4
  std::optional<std::pair<double, double>> temp_range_c;
  double grad_min_c_per_min = -0.05, grad_max_c_per_min = 0.05;
  double max_rate_dps = 10.0;
};

struct GroundCalibration {
  // Parameters (biases, scale factors, axes, thermal, magnetic, noise N and B), the thermal
  // tests, diagnostics pipelines / skipped / axes_source (/ accuracy_summary when simulated),
  // the verdict. The caller adds the calibration file and its own diagnostics.
  Result result;
  GroundCalibrationFile calibration;
};

GroundCalibration run_ground_calibration(const GroundCalibrationInput& input, const GroundPlan& plan,
                                         const GroundPartLoader& load, const GroundAnnotator& annotate = {});

}  // namespace fogrig::pipelines
