// Fleet statistics (docs/acceptance.md "Fleet"): how a part's units spread, per requirement
// target (a requirement and one parameter, e.g. scale_factor / sf_g2), across the latest
// acceptance of each unit.
//
// For n values xᵢ with standard errors uᵢ (each unit's measurement):
//   mean       x̄ ± s/√n
//   std_dev    s (n − 1) ± s/√(2(n − 1))                      (normal model)
//   net_std_dev σ_net = √(s² − ū²), ū² = mean uᵢ²: the units' own spread with the measurement
//              uncertainty taken out; ± s²·√(2/(n − 1)) / (2σ_net) (delta method on s², ū² taken
//              as known). Null, with a note, when s² ≤ ū² (the spread is within the
//              measurements' uncertainty) or a uᵢ is missing.
//   cpk        min(USL − x̄, x̄ − LSL) / (3σ_net) over the limits there are, ±
//              √(s²/(9nσ_net²) + Cpk²·(u(σ_net)/σ_net)²) (delta method; with no measurement
//              uncertainty it is Bissell's √(1/(9n) + Cpk²/(2(n − 1)))). Null when σ_net is.
//   chart      an individuals (X) chart in acceptance order: centre x̄, limits x̄ ± 2.66·MR̄
//              (MR̄ the mean moving range |xᵢ − xᵢ₋₁|), the moving-range limit 3.267·MR̄, and the
//              points outside the X limits or above the MR limit.
// A figure that needs more values than there are (s: 2, chart: 2) is null with a note. Pure.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace fogrig::acceptance {

// One unit's value of a target, from its latest acceptance that judged it.
struct FleetPoint {
  std::string serial;
  std::int64_t acceptance_id = 0;
  std::string created_at;  // the acceptance's, ISO 8601 UTC (the chart's order)
  double estimate = 0.0;
  std::optional<double> std_error;
};

struct FleetTarget {
  std::string requirement;
  std::string parameter;
  std::string unit;                                // the requirement's unit, as the sheet writes it
  std::optional<double> lower_limit, upper_limit;  // null = none
  std::vector<FleetPoint> points;                  // one per unit, in acceptance order
};

struct FleetEstimate {
  double value = 0.0;
  double std_error = 0.0;
};

struct ControlChart {
  double centre = 0.0;
  double mr_bar = 0.0;                      // mean moving range
  double lower = 0.0, upper = 0.0;          // x̄ ∓ 2.66·MR̄
  double mr_upper = 0.0;                    // 3.267·MR̄
  std::vector<double> moving_ranges;        // |xᵢ − xᵢ₋₁|, i ≥ 1
  std::vector<std::size_t> out_of_control;  // indices of points (X beyond limits or MR above)
};

struct FleetStats {
  FleetTarget target;
  std::size_t count = 0;
  std::optional<FleetEstimate> mean, std_dev, net_std_dev, cpk;
  std::optional<double> rms_std_error;  // √ū²; null when a uᵢ is missing
  std::optional<ControlChart> chart;
  std::vector<std::string> notes;  // why a figure is null
};

FleetStats fleet_stats(const FleetTarget& target);

// One acceptance as stored: the unit's serial, the row's id and time, and the record
// (acceptance/record.hpp: its "measurements").
struct StoredAcceptance {
  std::string serial;
  std::int64_t id = 0;
  std::string created_at;
  nlohmann::json record;
};

// The targets of a set of acceptances: for every (requirement, parameter) with a finite
// estimate (a measurement or a turn-on repeatability), each unit's value from its newest acceptance (highest
// id) that judged it; `requirement` (when non-empty) keeps only that requirement. Targets sorted by
// requirement then parameter; points by created_at then id. A record without "measurements"
// throws std::invalid_argument naming the acceptance.
std::vector<FleetTarget> fleet_targets(const std::vector<StoredAcceptance>& acceptances,
                                       const std::string& requirement = "");

nlohmann::json to_json(const FleetStats& s);

}  // namespace fogrig::acceptance
