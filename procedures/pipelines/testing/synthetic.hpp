// Synthetic segment data from the core sensor model (docs/methods/conventions.md), for accuracy tests and
// benches: a level unit on an ideal turntable at a site, gyros with the errors of
// core::GyroErrorModel, misaligned axes, a uniform magnetic field (optionally shielded) and a
// prescribed temperature. Noise comes from one core::GyroNoise per gyro that persists across
// segments, so bias instability carries over as in a real run. Reproducible from its seed.
// Not thread-safe (one generator per thread).
#pragma once

#include <cstdint>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "core/earth.hpp"
#include "core/gyro_model.hpp"
#include "core/noise.hpp"
#include "procedures/pipelines/segment_data.hpp"

namespace fogrig::pipelines {

struct SyntheticConfig {
  core::Site site = core::kharkiv_site();
  double rate_hz = 200.0;
  std::uint64_t seed = 1;
  std::vector<core::GyroErrorModel> gyros = std::vector<core::GyroErrorModel>(4);
  core::Misalignment misalignment;
  core::Vec3 field_L_tesla = core::Vec3::Zero();
  double shield_attenuation = 30.0;
  bool noise = true;
  // The table of kind "rate" segments (turns stay exact): its rate is the demand·(1 + ε), ε a
  // Gauss–Markov process (σ table_rate_stability_ppm, correlation table_rate_tau_s) as the
  // virtual rig's table. rate_dps in the conditions: the demand, or with rate_readback_at_start
  // the table's rate at the first sample (as the engine reads it). With
  // table_encoder_noise_arcsec ≥ 0 the conditions also carry the encoder's angle over the
  // segment (two readings of that σ, at its first and its end sample) on a clock that runs
  // through the generated segments (start_s is set).
  double table_rate_stability_ppm = 0.0;
  double table_rate_tau_s = 1.0;
  bool rate_readback_at_start = false;
  double table_encoder_noise_arcsec = -1.0;
};

class SyntheticRig {
 public:
  explicit SyntheticRig(const SyntheticConfig& config);

  // A static segment at azimuth ψ (deg) in a setup; temperature and gradient are held.
  SegmentData static_segment(const std::string& label, Setup setup, double azimuth_deg, double duration_s,
                             bool shield = false, double temp_c = 25.0, double grad_c_per_min = 0.0);
  // A constant-rate table motion from ψ0 (deg) at rate (deg/s, signed) for |angle| (deg), the
  // angle signed like the rate. kind "turn" or "rate"; conditions carry rate_dps and turn_deg.
  SegmentData motion_segment(const std::string& label, const std::string& kind, Setup setup, double psi0_deg,
                             double rate_dps, double angle_deg, double temp_c = 25.0);
  // A static segment whose gyro temperature follows temp_c(t) (t from the segment start, s);
  // the gradient is its derivative. Conditions carry the given levels.
  SegmentData thermal_segment(const std::string& label, double duration_s,
                              const std::function<double(double)>& temp_c, double temp_level_c,
                              double grad_level_c_per_min);

  const SyntheticConfig& config() const { return config_; }
  // The uniform field of the segments generated from now on (an applied coil field on top of
  // the Earth's, say).
  void set_field_L_tesla(const core::Vec3& b) { config_.field_L_tesla = b; }
  // The true sensitive axes and coil directions (P frame).
  const std::vector<core::Vec3>& axes() const { return axes_; }

 private:
  // One sample of every gyro for attitude R_L_P, body rate ω_P and field in P.
  void sample(SegmentData& seg, const core::Vec3& omega_P, const core::Vec3& field_P, double temp_c,
              double grad);

  SyntheticConfig config_;
  std::vector<core::Vec3> axes_;
  std::vector<core::Vec3> coils_;
  std::vector<core::GyroNoise> noise_;
  std::mt19937_64 table_rng_;
  double table_eps_ = 0.0;  // the rate-stability process, carried between rate segments
  double clock_s_ = 0.0;    // end of the last rate segment on the encoder's clock
};

}  // namespace fogrig::pipelines
