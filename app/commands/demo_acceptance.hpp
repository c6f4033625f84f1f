// `fogrig demo --procedure acceptance --param spec=FILE [--param serial=SN] [--param key=KEY.pem]
// [--param out=DIR] [--param authorised_by=NAME] [--param PROC.NAME=VALUE ...]`: not a catalogue
// procedure but a mode of the demo (docs/acceptance.md "On the virtual rig"). It runs each
// procedure the sheet needs ONCE on the virtual rig for the whole table — as many times as the
// sheet's turn-on repeatability asks, power-cycling the units between them — every run recording
// every unit on its own stream and its pipelines judging each stream; then it judges every unit
// on the table (or only `serial`, then the runs' unit, stream 0) against the sheet from its
// stream of those runs, stores each acceptance, prints each verdict table, and with `key` writes
// each unit's certificate as JSON, HTML and PDF
// into `out` (default "."). `PROC.NAME=VALUE` sets a parameter of one of the sheet's procedures
// (e.g. `noise.duration_s=36000`); otherwise the procedures run with their defaults.
//
// Exit code of run(): 0 every unit passes, 1 a unit fails, 3 an error (a run that did not
// complete, an acceptance that is `error`, an interruption). prepare() throws CommandError for
// bad params (an unknown or malformed sheet, a serial not on the table, a part number the sheet
// does not cover, an unknown procedure parameter), before the rig starts.
#pragma once

#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <vector>

#include "acceptance/spec.hpp"
#include "app/runtime/daemon.hpp"
#include "app/runtime/signals.hpp"
#include "procedures/catalog.hpp"
#include "sim/sim_config.hpp"

namespace fogrig::app {

// The virtual rig as a plan sees it before the daemon starts (to validate parameters and give
// the planned time): its IMU rate and its coil source's limit.
inline procedures::RigInfo demo_rig_info(const sim::SimConfig& config) {
  procedures::RigInfo r;
  r.imu_rate_hz = config.imu.rate_hz;
  r.coil_max_current_a = config.coil.max_current_a;
  return r;
}

struct DemoAcceptance {
  acceptance::Spec spec;
  std::string spec_path;
  std::vector<std::string> serials;  // the units to judge, in table order
  std::string key;                   // "" = no certificates
  std::string out_dir = ".";
  std::string authorised_by = "fogrig demo";
  bool batch = false;  // several units on the table (one `serial` judged: the runs name it, params.unit)
  struct Step {
    std::string procedure;
    nlohmann::json params;  // validated against the catalogue
    int turn_ons = 1;       // runs of it, the units power-cycled between them
    double rig_s = 0.0;     // planned rig time of one run
  };
  std::vector<Step> steps;  // in the sheet's procedure order

  // Reads `--param k=v` of the acceptance mode against the units of `config`.
  static DemoAcceptance prepare(const std::vector<std::string>& params, const sim::SimConfig& config);

  // Runs the steps on the daemon (perform = the rig's control endpoint), then judges.
  int run(Daemon& daemon, const std::function<nlohmann::json(const nlohmann::json&)>& perform,
          const std::string& db, SignalWatcher& signals, std::ostream& out) const;
};

}  // namespace fogrig::app
