// The ground calibration file and the compensation stage that applies it to a sample stream
// (live, from the acquisition, or stored, from a run's samples).
//
// Calibration file (JSON, produced by `fogrig analyze ground-calibration --run ID
// --calibration-out FILE`; format "fogrig-calibration", version 1):
//   {"format": "fogrig-calibration", "version": 1, "unit_type": "space4", "run": 17,
//    "created_at": "…", "rate_hz": 200,
//    "gyros": [{"name": "g1", "bias_dph": 0.8, "sf_ppm": 400, "asym_ppm": 15,
//               "thermal": {"reference_temp_c": 25, "coefficients": {"c10": 0.004, …}}}, …],
//    "axes": [[1, 2.9e-4, -1.2e-4], …],          // the 4×3 axis matrix: unit sensitive axes in P
//    "misalignment_arcsec": {"d12": …, …},         // the angles the axes came from (informative)
//    "validity": {"temp_c": [18, 32], "grad_c_per_min": [-0.3, 0.3], "rate_dps": 10}}
// `thermal` is null or absent when the thermal test found no significant factor; its
// polynomial Σ c_pq (T − T_ref)^p G^q has no c00 (the constant is the bias, referred to T_ref).
//
// Model inverted per gyro j (docs/methods/conventions.md): ω̃_j = (1 + k_j + k2_j·sgn)(a_j·ω) + b_j + b_T,j(T,
// G):
//   m_j = (ω̃_j − b_j − b_T,j(T, G)) / (1 + k_j + k2_j·sgn(ω̃_j − b_j − b_T,j)),
//   ω_P = (AᵀA)⁻¹Aᵀ m (least squares over the 4 axes),
// and the compensated gyro outputs are the projections of ω_P on the NOMINAL axes (what an ideal
// unit would read), so downstream code (pipelines, storage, live view) sees the same channels.
// G is the slope of the gyro temperature over a trailing window (least squares over 1 s means),
// in °C/min. Samples outside the validity range are compensated too and counted.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/gyro_model.hpp"
#include "core/raw_sample.hpp"

namespace fogrig::daq {

struct GyroCalibration {
  std::string name;
  double bias_dph = 0.0;
  double sf_ppm = 0.0;
  double asym_ppm = 0.0;
  std::optional<core::ThermalModel> thermal;  // terms without (0, 0)
};

struct CalibrationValidity {
  double temp_min_c = -40.0, temp_max_c = 85.0;
  double grad_min_c_per_min = -1.0, grad_max_c_per_min = 1.0;
  double max_rate_dps = 10.0;
};

struct Calibration {
  std::string unit_type = "space4";
  std::optional<std::int64_t> run;
  std::string created_at;
  double rate_hz = 200.0;
  std::vector<GyroCalibration> gyros;
  Eigen::MatrixXd axes;  // gyros × 3, unit rows
  core::Misalignment misalignment;
  CalibrationValidity validity;

  nlohmann::json to_json() const;
  // Throws std::invalid_argument naming the field ("gyros[2].sf_ppm: …") on a bad document.
  static Calibration from_json(const nlohmann::json& j);
  static Calibration load(const std::string& path);  // std::invalid_argument naming the file
  void save(const std::string& path) const;          // std::runtime_error on I/O failure
};

struct CompensatedSample {
  std::int64_t index = 0;
  core::Vec3 omega_P = core::Vec3::Zero();  // body rate, rad/s
  std::vector<double> rate_rads;            // per gyro: projection of ω_P on the nominal axis, rad/s
  bool valid = true;                        // inside the calibration's validity range
};

class Compensator {
 public:
  // gradient_window_s ≥ 2 (seconds of temperature history for G). Throws std::invalid_argument
  // when the calibration has no gyros or its axes are not gyros × 3 of rank 3.
  explicit Compensator(Calibration calibration, double rate_hz = 200.0, double gradient_window_s = 60.0);

  // One sample: rates (rad/s) and gyro temperatures (°C; may be empty = no thermal term).
  CompensatedSample apply(const std::vector<double>& rate_rads, const std::vector<double>& temp_c,
                          std::int64_t index = 0);
  // One raw sample of the space unit (wire counts).
  CompensatedSample apply(const core::RawSample& raw);

  std::uint64_t samples() const { return samples_; }
  std::uint64_t out_of_validity() const { return out_of_validity_; }
  // Current gradient estimate of gyro j (0-based), °C/min.
  double gradient_c_per_min(std::size_t j) const;
  const Calibration& calibration() const { return cal_; }

 private:
  Calibration cal_;
  double rate_hz_;
  std::size_t window_means_;
  Eigen::MatrixXd pinv_;     // 3 × gyros
  Eigen::MatrixXd nominal_;  // gyros × 3
  struct TempTrack {
    double sum = 0.0;
    int count = 0;
    std::deque<double> means;  // 1 s means, oldest first
    double gradient = 0.0;     // °C/min
  };
  std::vector<TempTrack> temps_;
  std::uint64_t samples_ = 0, out_of_validity_ = 0;
};

}  // namespace fogrig::daq
