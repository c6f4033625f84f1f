// The Helmholtz coil's current source as the virtual rig models it: a bipolar DC source with a
// set point, an output relay and a read-back, behind the SCPI subset of docs/protocols/coil.md,
// and the coil's field in the lab frame L.
//
// The output current follows its target (the set point with the output on, 0 with it off) to
// first order with the coil's time constant L/R, on the sim clock (advance_to). A set point
// beyond ±max_current_a is refused with SCPI error −222 and changes nothing; every error goes
// to the error queue (SYST:ERR?, oldest first, at most 16 entries, then −350 "Queue overflow").
// Pure model: no I/O, no locking (the emulator guards it).
#pragma once

#include <deque>
#include <string>
#include <utility>

#include "core/frames.hpp"
#include "sim/sim_config.hpp"

namespace fogrig::sim {

// The coil's axis in L (NWU) from its azimuth (from North toward East) and elevation, unit length.
core::Vec3 coil_axis_L(double azimuth_deg, double elevation_deg);

class CoilModel {
 public:
  explicit CoilModel(const CoilConfig& config);

  // Advances to t (s of sim time; never back).
  void advance_to(double t_s);
  double time_s() const { return t_s_; }

  double current_a() const { return current_a_; }  // the true output current
  double set_point_a() const { return set_point_a_; }
  bool output_on() const { return output_; }
  // ut_per_a · I · axis, tesla.
  core::Vec3 field_L_tesla() const;

  // One line of SCPI (commands separated by ';') → the replies of its queries joined by ';'
  // ("" when it holds no query). Errors go to the queue; a line never throws.
  std::string execute(const std::string& line);

  // A line longer than the input buffer: error −112, nothing executed.
  void line_too_long() { push_error(-112, "Program mnemonic too long"); }

  // The power-on state: output off, set point 0, queue empty.
  void reset();

 private:
  std::string one(const std::string& command);  // one command → its reply or ""
  void push_error(int code, const std::string& text);
  double read_back_a() const;

  CoilConfig cfg_;
  core::Vec3 axis_L_;
  double t_s_ = 0.0;
  double current_a_ = 0.0;
  double set_point_a_ = 0.0;
  bool output_ = false;
  std::deque<std::pair<int, std::string>> errors_;
};

}  // namespace fogrig::sim
