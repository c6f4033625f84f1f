// The built-in procedure library (procedures/library_*.cpp): templates that expand, with their
// parameters, into explicit plans. A Builder appends steps with the rig state the plan has
// reached (setup, shield, table position), so every segment carries its conditions
// (contracts: azimuth_deg, setup, shield, temp_level_c, grad_level_c_per_min, rate_dps,
// turn_deg, cycle). Remounts and the shield are operator prompts with a control `action`
// ({"op":"mount","setup":"X"}, {"op":"shield","fitted":true}) that fogrig demo's virtual
// operator performs on the sim. Internal to the procedures module.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "procedures/catalog.hpp"
#include "procedures/plan.hpp"

namespace fogrig::procedures::library {

class Builder {
 public:
  explicit Builder(const RigInfo& rig);

  // Segment labels get "<part>/" in front and conditions gain {"part": part} when set
  // (ground-calibration composes the parts in one run).
  void set_part(std::string part) { part_ = std::move(part); }

  Step& add(Step s);
  void mount(const std::string& setup);  // prompt (skipped when already in that setup, unless force)
  void mount_force(const std::string& setup);
  void shield(bool fitted);
  // The Helmholtz coil's current (a coil step; skipped when it is already at current_a). From the
  // first one on, static segments read the coil's current (measure coil_current_a), and the
  // cleanup sets it to 0.
  void coil(double current_a);
  void table_position(double position_deg, double rate_dps = 20.0, int axis = 1);
  void table_rate(double rate_dps, int axis = 1);
  void table_stop(int axis = 1);
  // The acquisitions return the fields of the step they added (a caller may adjust them).
  // Static acquisition at the present table position (azimuth measured).
  AcquireStep& static_segment(const std::string& label, double seconds,
                              nlohmann::json extra = nlohmann::json::object(),
                              const std::string& kind = "static");
  AcquireStep& static_samples(const std::string& label, std::int64_t samples, nlohmann::json extra,
                              const std::string& kind);
  // A turn recorded whole, to the absolute table position `to_deg` at rate_dps.
  AcquireStep& turn(const std::string& label, double to_deg, double rate_dps,
                    nlohmann::json extra = nlohmann::json::object());
  // A constant-rate segment (the table already at its rate: rate and azimuth measured).
  AcquireStep& rate_segment(const std::string& label, double seconds,
                            nlohmann::json extra = nlohmann::json::object());
  void wait(double seconds, const std::string& title = "");
  void chamber_set(double set_point_c, double expected_s = 0.0);
  void chamber_ramp(double target_c, double rate_c_per_min, double expected_s = 0.0);
  // One step of back-to-back set-point phases timed on the IMU clock (ChamberStep::phases).
  void chamber_profile(std::vector<ChamberPhase> phases, const std::string& title);
  void wait_temp(double target_c, double band_c, double stable_s, double timeout_s, double expected_s = 0.0,
                 const std::string& title = "");
  // Waits until the IMU temperature has crossed target_c rising (up) or falling.
  void wait_cross(double target_c, bool up, double timeout_s, double expected_s, const std::string& title);
  // Cleanup group: table stopped and back at 0, and (when the plan used it) the chamber
  // terminated at ambient.
  void cleanup();

  // Table position that puts the first horizontal axis at azimuth ψ: θ1 = ψ0 − ψ in (−180, 180].
  double table_for_azimuth(double psi_deg) const;
  double position() const { return position_; }
  const RigInfo& rig() const { return rig_; }
  Plan finish(std::vector<std::string> pipelines);

 private:
  nlohmann::json conditions(nlohmann::json extra) const;
  void add_coil_step(double current_a);
  std::string label(const std::string& l) const { return part_.empty() ? l : part_ + "/" + l; }

  RigInfo rig_;
  Plan plan_;
  int next_id_ = 1;
  std::string setup_;  // "" = not yet asked
  bool shield_known_ = false;
  bool shield_ = false;
  double position_ = 0.0;
  std::optional<double> rate_dps_;  // the rate the table was last commanded to (rate mode), °/s
  bool used_table_ = false;
  bool used_chamber_ = false;
  bool used_coil_ = false;
  double coil_a_ = 0.0;
  std::string part_;
};

// "0.1, 0.5,1" → numbers; throws PlanError naming params.<name>.
std::vector<double> number_list(const nlohmann::json& params, const std::string& name);
// "ZXY" → {"Z","X","Y"}; throws PlanError naming params.<name>.
std::vector<std::string> setup_list(const nlohmann::json& params, const std::string& name);

// The parts, appended to a builder (ground-calibration uses them all).
void append_noise(Builder& b, double seconds, double azimuth_deg);
void append_multiposition(Builder& b, int positions, double dwell_s, const std::vector<std::string>& setups);
void append_rate_ladder(Builder& b, const std::vector<double>& rates_dps, double dwell_s,
                        const std::vector<std::string>& setups);
void append_axes_m1(Builder& b, double static_s, double turn_deg, double rate_dps, bool both_directions);
void append_axes_m2(Builder& b, double static_s, double rate_dps, bool back_turn);
// With coil_current_a > 0 each open azimuth adds a segment at +I and one at −I of coil_dwell_s
// (the order alternating), and the coil is at 0 A for the Earth-field segments.
void append_magnetic(Builder& b, int positions, double step_deg, double start_azimuth_deg, double dwell_s,
                     double coil_current_a = 0.0, double coil_dwell_s = 30.0);

struct ThermalDesign {
  std::string setup = "Z";
  double azimuth_deg = 0.0;
  std::int64_t segment_samples = 240000;
  double grad_c_per_min = 0.25;
  double imu_offset_c = 3.0;           // steady IMU temperature − chamber air (self-heating)
  double air_time_constant_s = 300.0;  // chamber air → set point
  double imu_time_constant_s = 900.0;  // IMU → air
  double max_heat_c_per_min = 3.0;
  double max_cool_c_per_min = 2.0;
  double hold_band_c = 0.3;
  double hold_stable_s = 120.0;
};
void append_thermal(Builder& b, const ThermalDesign& d);

ProcedureSpec noise();
ProcedureSpec multiposition();
ProcedureSpec rate_ladder();
ProcedureSpec axes_m1();
ProcedureSpec axes_m2();
ProcedureSpec magnetic();
ProcedureSpec thermal();
ProcedureSpec ground_calibration();

}  // namespace fogrig::procedures::library
