// The thermal drift model of docs/methods/ground.md §5: a polynomial with constant coefficients in the gyro
// temperature T and its rate of change G = dT/dt,
//   b_T(T, G) = Σ_{p+q≤degree} c_pq (T − T_ref)^p G^q        (°/h; T in °C, G in °C/min),
// fitted by generalised least squares on averaged samples (10 s means) of one thermal cycle, with
// coefficient standard errors that allow for the noise's correlation; validated on another cycle the fit did
// not see ("adequacy check"): the bias variation before and after compensation. Pure; thread-safe; errors are
// std::invalid_argument naming the problem.
#pragma once

#include <limits>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <utility>
#include <vector>

namespace fogrig::pipelines {

struct ThermalPoint {
  double temp_c = 0.0;
  double grad_c_per_min = 0.0;
  double error_dph = 0.0;
  // Mid-time of the window from the run start, s; NaN when unknown. With every point's time known,
  // the noise model links points by their time apart (segments with gaps between them); otherwise
  // it takes the points as consecutive windows in the order given.
  double time_s = std::numeric_limits<double>::quiet_NaN();
};

// Window means (window_s, e.g. 10 s) of a temperature and an error series sampled at rate_hz;
// G is the central difference of the window-mean temperatures (one-sided at the ends). A
// trailing partial window is dropped. Series shorter than two windows give no points. start_s,
// the time of the first sample (NaN: unknown), gives the points their time_s.
// The temperatures as floats (a run's stored temperatures) or doubles.
std::vector<ThermalPoint> window_means(std::span<const float> temp_c, std::span<const double> error_dph,
                                       double rate_hz, double window_s = 10.0,
                                       double start_s = std::numeric_limits<double>::quiet_NaN());
std::vector<ThermalPoint> window_means(std::span<const double> temp_c, std::span<const double> error_dph,
                                       double rate_hz, double window_s = 10.0,
                                       double start_s = std::numeric_limits<double>::quiet_NaN());

struct DriftModel {
  double reference_temp_c = 25.0;
  int degree = 3;
  std::vector<std::pair<int, int>> terms;  // (p, q), in coefficient order
  std::vector<double> coeffs;              // c_pq, °/h per (°C^p (°C/min)^q)
  std::vector<double> std_errors;
  double residual_rms_dph = 0.0;
  int points = 0;
  // Terms left out because the design cannot tell them apart (G^q with q ≥ the number of
  // distinct gradient levels: on G ∈ {−g, 0, g}, G³ = g²·G exactly), as "c_pq".
  std::vector<std::string> dropped_terms;
  // The noise: 10 s means of a gyro are not independent (the bias wanders), so the coefficients
  // are a GLS fit with AR(1)-plus-white noise in time (procedures/pipelines/gls_ar1.hpp): φ per
  // window (the points' usual spacing), the white share of the noise variance and the noise's standard
  // deviation, by REML. std_errors carry the Student-t variance of their Satterthwaite degrees of freedom.
  std::string std_error_method = "gls-ar1-white-reml";
  double noise_ar1_phi = 0.0;
  double noise_white_fraction = 1.0;
  double noise_std_dph = 0.0;
  std::vector<double> std_error_dof;  // per coefficient (+inf: exact)
  // Diagnostics: the lag-1 autocorrelation of the plain least-squares residuals, and the reported
  // SE of c_00 over its plain least-squares SE (how much the correlation widened the errors).
  double residual_lag1_autocorrelation = 0.0;
  double std_error_inflation = 1.0;

  double drift_dph(double temp_c, double grad_c_per_min) const;
  static std::string coeff_name(int p, int q);  // "c_pq", e.g. c_10, c_21
  nlohmann::json to_json() const;
};

// Throws when there are fewer points than terms + 3 (the noise model has 2 parameters) or the points do not
// determine the terms. max_grad_power (−1 = degree) drops the terms with a higher power of G: pass the number
// of distinct gradient levels of the design minus one.
DriftModel fit_drift_model(const std::vector<ThermalPoint>& points, double reference_temp_c = 25.0,
                           int degree = 3, int max_grad_power = -1);

struct DriftValidation {
  int points = 0;
  double before_std_dph = 0.0, after_std_dph = 0.0;  // scatter of the error, uncompensated / compensated
  double before_pp_dph = 0.0, after_pp_dph = 0.0;    // peak-to-peak
  double after_mean_dph = 0.0;                       // mean residual (a bias shift between cycles)
  nlohmann::json to_json() const;
};

DriftValidation validate_drift_model(const DriftModel& model, const std::vector<ThermalPoint>& points);

}  // namespace fogrig::pipelines
