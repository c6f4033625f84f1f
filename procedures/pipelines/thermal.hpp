// The thermal pipeline (docs/methods/ground.md §5): per gyro, the paper's two-factor ANOVA (tests F_T,
// F_G, F_TG, suffixed _g1.. on a run) and the unbalanced type-II ANOVA (diagnostics), the
// decision rule, and — when a thermal factor is significant — the cubic drift model fitted on
// cycle 1 and validated on cycle 2. Pure; thread-safe; bad input throws std::invalid_argument
// naming the problem.
#pragma once

#include <span>
#include <string_view>
#include <vector>

#include "core/parallel.hpp"
#include "procedures/pipelines/result.hpp"
#include "procedures/pipelines/segment_data.hpp"
#include "procedures/pipelines/thermal_anova.hpp"

namespace fogrig::pipelines {

struct ThermalOptions {
  std::vector<int> gyros;          // 1-based channels to analyse; empty = all
  double window_s = 10.0;          // averaging window of the drift-model points
  double reference_temp_c = 25.0;  // T_ref of the polynomial
  int degree = 3;                  // Σ_{p+q≤degree}
  // Runs the gyros side by side when given (not owned); the result is the same either way.
  core::Executor* executor = nullptr;
};

// The ANOVA part on cells (Y in °/h). Tests are named F_T, F_G, F_TG + suffix.
Result analyze_thermal_cells(const std::vector<AnovaCell>& cells, const std::string& suffix = "");
Result analyze_thermal_cells(const AnovaSummary& cells, const std::string& suffix = "");

// On a run: cells from segments with temp_level_c and grad_level_c_per_min; Y = ω̃ − ω*, ω* the
// Earth-rate projection on the nominal axis in the segment's setup and azimuth (0° if absent).
// The drift model uses the segments' temp_c series: cycle 1 (or all segments when no cycle is
// marked) for the fit, cycle 2 for the validation.
Result analyze_thermal(const RunData& data, const ThermalOptions& options = {});

// One named column of a table (a CSV's, read by daq/csv_table.hpp): its header and its values.
struct NamedColumn {
  std::string_view name;
  std::span<const double> values;
};

// Table form (fogrig analyze thermal --input FILE.csv): columns temp_level_c,
// grad_level_c_per_min, segment, sample, error_dph (others ignored), all of one length, one row
// per sample; segment is a numeric id; rows of a segment are ordered by sample. Throws
// std::invalid_argument naming a missing column, columns of different lengths or a segment whose
// levels change.
std::vector<AnovaCell> thermal_cells_from_columns(std::span<const NamedColumn> columns);

}  // namespace fogrig::pipelines
