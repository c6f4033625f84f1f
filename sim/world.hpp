// The virtual rig's one world: its clock and physics, advanced sample by sample.
//
// Sample n covers [t_n, t_n + T0) with t_n = n·T0, T0 = 1/imu.rate_hz. The world holds the
// physical state the devices share — the IMU attitude R_L_P, its rotation rate relative to L,
// its temperature and temperature rate, the magnetic field and the shield — and, per sample,
// computes every gyro's output with the error model of docs/methods/conventions.md (core::gyro_output_rads)
// plus seeded noise (core::GyroNoise, one generator per gyro seeded by
// core::channel_seed(seed, gyro 1..4)). A world is reproducible from its config and the calls
// made on it.
//
// Launch-vehicle unit: gyros 1..3 as above (orthogonal X_P, Y_P, Z_P), gyro 4 unused, and three
// accelerometers along X_P, Y_P, Z_P reading the specific force R_L_P^T·(0, 0, g) (level Z up:
// a3 = +g) + bias + white noise (seeded by core::channel_seed(seed, 101..103)).
//
// For now the unit is static and level, Z_P up, at an azimuth (set_level_azimuth). The turntable
// and chamber models of the coupled world drive the state through the setters or, per sample,
// through the pre-sample hook. Threads: step() is called by one thread (the IMU emulator); the
// setters, state() and the counters may be called from any thread (a mutex guards the state).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>

#include "core/frames.hpp"
#include "core/noise.hpp"
#include "daq/fog_frame.hpp"
#include "sim/sim_config.hpp"

namespace fogrig::sim {

struct WorldState {
  core::Mat3 R_L_P = core::Mat3::Identity();           // attitude of the IMU (P) in L (NWU)
  core::Vec3 omega_rel_P = core::Vec3::Zero();         // rotation rate of P relative to L, P axes, rad/s
  double temp_c = 22.0;                                // IMU temperature
  double temp_rate_c_per_s = 0.0;                      // dT/dt, integrated by the world
  bool shielded = false;                               // the magnetic shield divides the field
  core::Vec3 field_L_tesla = core::Vec3::Zero();       // Earth field at the IMU (NWU), unshielded
  core::Vec3 coil_field_L_tesla = core::Vec3::Zero();  // the Helmholtz coil's field there (NWU)

  core::Vec3 field_P_tesla(double shield_attenuation) const;
};

// One sample as emitted, plus its truth.
struct WorldSample {
  std::int64_t index = 0;
  double t_s = 0.0;
  daq::FogFrame frame;                    // counter = index mod 2¹⁶, time_us = t in µs mod 2³²
  std::array<double, 4> ideal_rads{};     // each gyro's deterministic output (errors, no noise)
  std::array<double, 4> measured_rads{};  // with noise, before rounding to the LSB
  std::array<double, 4> true_rads{};      // a_j · ω_P on the gyro's actual (misaligned) axis
  std::array<double, 4> temp_c{};         // gyro temperatures
  // Launch-vehicle unit (imu.unit "launch-vehicle"): the frame is an LV frame (gyros 1..3 in
  // rate[0..2], accelerometers in rate[3..5]); the specific force along X_P, Y_P, Z_P:
  std::array<double, 3> true_accel_mps2{};      // R_mid^T · (0, 0, g) (at rest: gravity reaction)
  std::array<double, 3> measured_accel_mps2{};  // + bias + white noise, before rounding to the LSB
};

// Normal gravity (WGS-84 Somigliana, free-air height correction), m/s².
double normal_gravity_mps2(const core::Site& site);

class World {
 public:
  explicit World(SimConfig config);

  const SimConfig& config() const { return config_; }
  double sample_period_s() const { return dt_s_; }
  double rate_hz() const { return config_.imu.rate_hz; }

  // Sensitive axis and coil direction of gyro j (1..4) in P, as the world uses them.
  const core::Vec3& axis(int gyro) const { return axes_.at(gyro - 1); }
  const core::Vec3& coil(int gyro) const { return coils_.at(gyro - 1); }

  // State setters: thread-safe, effective from the next sample: from sample samples() as read
  // after the setter returns.
  void set_state(const WorldState& s);
  void set_attitude(const core::Mat3& R_L_P);
  void set_level_azimuth(double azimuth_rad);  // level, Z_P up, X_P at ψ (docs/methods/conventions.md)
  void set_rotation_rate(const core::Vec3& omega_rel_P);
  void set_temperature(double temp_c, double temp_rate_c_per_s);
  void set_shielded(bool shielded);
  void set_field_L(const core::Vec3& field_L_tesla);
  WorldState state() const;

  // Called at the start of every sample, with the state locked, to let the table and chamber
  // models move it: hook(n, t_n, state). Set before the emulator starts.
  using PreSampleHook = std::function<void(std::int64_t, double, WorldState&)>;
  void set_pre_sample_hook(PreSampleHook hook);

  // Computes sample n at the current state, then advances the state by T0 (attitude by the
  // rotation rate, temperature by its rate) and n by one.
  WorldSample step();
  // Advances the clock by k samples without computing them (a unit that missed them: its noise
  // generators do not advance). Called by the stepping thread only.
  void skip_samples(std::int64_t k);

  // Power-up of the unit: draws each gyro's turn-on bias, N(0, imu.bias_turn_on_sigma_dph²)
  // °/h, added to its bias_dph from the next sample (all 0 when the σ is 0). The constructor is
  // power-up 0; each call is the next (the IMU emulator's power cycle). The draws are seeded by
  // core::channel_seed(seed, 200 + power-up), so the same config gives the same sequence. Any thread.
  void power_up();
  std::array<double, 4> turn_on_bias_dph() const;
  int power_ups() const;

  // The world clock: samples produced so far (t = samples()·T0). Any thread.
  std::int64_t samples() const { return samples_.load(std::memory_order_acquire); }
  double time_s() const { return static_cast<double>(samples()) * dt_s_; }

 private:
  static void to_lv_frame(WorldSample& s);  // the space frame of s as the LV unit sends it

  SimConfig config_;
  double dt_s_;
  core::Site site_;
  core::Vec3 earth_rate_L_;
  std::array<core::GyroErrorModel, 4> errors_;
  std::array<core::Vec3, 4> axes_;
  std::array<core::Vec3, 4> coils_;
  std::array<core::GyroNoise, 4> noise_;
  std::array<core::GyroNoise, 3> accel_noise_;  // white noise only (launch-vehicle unit)
  double gravity_mps2_;
  mutable std::mutex mutex_;
  WorldState state_;
  std::array<double, 4> turn_on_bias_dph_{};  // guarded by mutex_
  int power_ups_ = 0;                         // guarded by mutex_
  PreSampleHook hook_;
  std::atomic<std::int64_t> samples_{0};
};

// The Earth field the config's magnetic model gives at the site (NWU, tesla; zero for "none").
core::Vec3 model_field_L(const SimConfig& config);

}  // namespace fogrig::sim
