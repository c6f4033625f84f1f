// What bias instability does to a mean, and its estimate from static data (docs/methods/ground.md §7–§8).
// The model is the virtual rig's flicker approximation (core::flicker_terms: Gauss–Markov terms,
// two per decade of correlation time between tau_min_s and tau_max_s, equal variances ∝ B²).
// Static data are cut into blocks (means over ≲ block_s of one segment); under the model the
// block means have the covariance V = D + B²·C (D: white noise of each mean, from the sample
// scatter; C: the flicker covariance of the means for B = 1, exact for the intervals' times).
// B² is estimated by restricted maximum likelihood (REML) with a free mean per group of blocks
// (a group = data sharing one bias) and optional further fixed effects (e.g. the Earth-rate
// projections, whose coefficients are axis and scale-factor errors). Its standard error comes
// from the REML Fisher information. Pure; thread-safe.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace fogrig::pipelines {

struct FlickerModel {
  double tau_min_s = 0.2;  // core::NoiseParams defaults: the virtual rig's flicker model
  double tau_max_s = 3.0e4;
};

// An interval of data: start time and length (s).
struct TimeSpan {
  double start_s = 0.0;
  double duration_s = 0.0;
};

// C for B = 1: the covariance of the means over the intervals (which must not overlap).
Eigen::MatrixXd flicker_mean_covariance(const std::vector<TimeSpan>& intervals, const FlickerModel& model);

struct BlockMeans {
  std::vector<TimeSpan> intervals;
  Eigen::VectorXd means;      // one per interval (any rate unit)
  Eigen::VectorXd white_var;  // variance of each mean from white noise (unit²)
  Eigen::MatrixXd fixed;      // fixed-effect design (rows = intervals): group indicators, regressors
};

struct InstabilityEstimate {
  double bias_instability = 0.0;    // B (unit of the means), ≥ 0
  double std_error = 0.0;           // of B (delta method from the SE of B²; at B = 0: √SE(B²))
  double variance_std_error = 0.0;  // of B² (REML Fisher information)
  int blocks = 0;
  int dof = 0;  // blocks − rank of the fixed effects
};

// Throws std::invalid_argument when sizes mismatch or no degree of freedom is left. Fixed-effect
// columns that are linearly dependent on earlier ones are dropped.
InstabilityEstimate estimate_bias_instability(const BlockMeans& data, const FlickerModel& model);

}  // namespace fogrig::pipelines
