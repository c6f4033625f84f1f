#include "app/commands/demo_acceptance.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <map>
#include <thread>
#include <vector>

#include "app/commands/acceptance_steps.hpp"
#include "app/commands/registry.hpp"
#include "procedures/catalog.hpp"
#include "storage/run_store.hpp"
#include "storage/unit_store.hpp"

namespace fogrig::app {

using nlohmann::json;

namespace {

// Runs of `procedure` the sheet needs: the most turn-ons a repeatability requirement on it asks.
int turn_ons_needed(const acceptance::Spec& spec, const std::string& procedure) {
  int n = 1;
  for (const auto& r : spec.requirements) {
    if (r.kind != acceptance::RequirementKind::turn_on_repeatability) continue;
    bool scoped = r.procedure ? *r.procedure == procedure : false;
    for (const auto& t : r.targets)
      scoped = scoped || (!r.procedure &&
                          std::find(t.pipelines.begin(), t.pipelines.end(), procedure) != t.pipelines.end());
    if (scoped) n = std::max(n, r.min_runs);
  }
  return n;
}

// Power-cycles the unit `serial` and waits until it streams to the daemon again.
void power_cycle_unit(const std::function<json(const json&)>& perform, const std::string& serial) {
  auto unit_state = [&]() -> json {
    const json state = perform({{"op", "state"}});
    for (const auto& u : state.at("units"))
      if (u.value("serial", std::string()) == serial) return u;
    throw std::runtime_error("power cycle: no unit " + serial + " on the fixture");
  };
  const json before = unit_state();
  perform({{"op", "power_cycle"}, {"device", "imu"}, {"unit_serial", serial}});
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  std::int64_t booted = -1;  // frames written once it has restarted
  while (true) {
    const json now = unit_state();
    if (booted < 0 && now.value("power_cycles", 0) > before.value("power_cycles", 0))
      booted = now.value("frames_written", std::int64_t{0});
    if (booted >= 0 && now.value("frames_written", std::int64_t{0}) > booted) return;  // streaming again
    if (std::chrono::steady_clock::now() > deadline)
      throw std::runtime_error("power cycle: unit " + serial + " did not stream again within 30 s");
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

}  // namespace

DemoAcceptance DemoAcceptance::prepare(const std::vector<std::string>& params, const sim::SimConfig& config) {
  DemoAcceptance a;
  std::string serial;
  bool has_out = false;
  std::map<std::string, std::vector<std::string>> proc_params;
  for (const auto& kv : params) {
    const auto eq = kv.find('=');
    if (eq == std::string::npos || eq == 0)
      throw CommandError(fmt::format("--param {}: give name=value", kv));
    const std::string k = kv.substr(0, eq), v = kv.substr(eq + 1);
    if (k == "spec") {
      a.spec_path = v;
    } else if (k == "serial") {
      serial = v;
    } else if (k == "key") {
      a.key = v;
    } else if (k == "out") {
      a.out_dir = v;
      has_out = true;
    } else if (k == "authorised_by") {
      a.authorised_by = v;
    } else if (const auto dot = k.find('.'); dot != std::string::npos && dot > 0) {
      proc_params[k.substr(0, dot)].push_back(k.substr(dot + 1) + "=" + v);
    } else {
      throw CommandError(fmt::format(
          "--param {}: the acceptance mode takes spec, serial, key, out, authorised_by and PROCEDURE.NAME",
          k));
    }
  }
  if (a.spec_path.empty()) throw CommandError("--procedure acceptance: give the sheet, --param spec=FILE");
  try {
    a.spec = acceptance::load_spec(a.spec_path);
  } catch (const acceptance::SpecError& e) {
    throw CommandError("--param spec=" + a.spec_path + ": " + e.what());
  }
  if (has_out && a.key.empty()) throw CommandError("--param out: certificates need --param key=KEY.pem");
  if (!a.key.empty() && !std::filesystem::is_regular_file(a.key))
    throw CommandError("--param key=" + a.key + ": no such file (fogrig keygen --out FILE makes one)");
  if (!a.key.empty() && !std::filesystem::is_directory(a.out_dir))
    throw CommandError("--param out=" + a.out_dir + ": not a directory");

  std::vector<std::string> on_table;
  for (std::size_t k = 0; k < config.unit_count(); ++k) on_table.push_back(config.unit_config(k).imu.serial);
  if (!serial.empty()) {
    if (std::find(on_table.begin(), on_table.end(), serial) == on_table.end())
      throw CommandError(fmt::format("--param serial={}: no such unit on the table (units: {})", serial,
                                     fmt::join(on_table, ", ")));
    a.serials = {serial};
  } else {
    a.serials = on_table;
  }
  a.batch = config.unit_count() > 1;
  for (std::size_t k = 0; k < config.unit_count(); ++k) {
    const sim::ImuConfig& imu = config.unit_config(k).imu;
    if (std::find(a.serials.begin(), a.serials.end(), imu.serial) == a.serials.end()) continue;
    if (imu.serial.empty())
      throw CommandError(
          fmt::format("unit {} on the table has no serial (it does not answer ?ID): give it "
                      "one, or judge another with --param serial=SN",
                      k + 1));
    if (std::find(a.spec.part_numbers.begin(), a.spec.part_numbers.end(), imu.part_number) ==
        a.spec.part_numbers.end())
      throw CommandError(fmt::format("unit {} (part number {}): the sheet {} applies to {}", imu.serial,
                                     imu.part_number, a.spec.name, fmt::join(a.spec.part_numbers, ", ")));
  }

  const auto& catalog = procedures::Catalog::builtin();
  for (const auto& [proc, kvs] : proc_params)
    if (std::find(a.spec.procedures.begin(), a.spec.procedures.end(), proc) == a.spec.procedures.end())
      throw CommandError(fmt::format("--param {}.{}: {} is not a procedure of the sheet {} ({})", proc,
                                     kvs.front(), proc, a.spec.name, fmt::join(a.spec.procedures, ", ")));
  for (const auto& p : a.spec.procedures) {
    Step s;
    s.procedure = p;
    s.turn_ons = turn_ons_needed(a.spec, p);
    try {
      const auto it = proc_params.find(p);
      s.params =
          catalog.params_from_strings(p, it == proc_params.end() ? std::vector<std::string>{} : it->second);
      s.rig_s = catalog.expand(p, s.params, demo_rig_info(config)).duration_s();
    } catch (const procedures::PlanError& e) {
      throw CommandError(fmt::format("--param {}.…: {}", p, e.what()));
    }
    a.steps.push_back(std::move(s));
  }
  return a;
}

int DemoAcceptance::run(Daemon& daemon, const std::function<json(const json&)>& perform,
                        const std::string& db, SignalWatcher& signals, std::ostream& out) const {
  // One set of runs for the whole table: every run records every unit (one stream each) and its
  // pipelines judge each stream, so each unit is judged from its stream of the same runs.
  double planned_s = 0;
  int runs_planned = 0;
  for (const auto& s : steps) {
    planned_s += s.rig_s * s.turn_ons;
    runs_planned += s.turn_ons;
  }
  out << fmt::format("acceptance: sheet {} {} ({}) for unit(s) {}: {} runs, {:.0f} s of rig time\n",
                     spec.name, spec.version, spec_path, fmt::join(serials, ", "), runs_planned, planned_s)
      << std::flush;
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<std::int64_t> ids;  // the runs every judged unit is judged from
  bool all_completed = true;
  for (const auto& s : steps) {
    json params = s.params;
    // One unit judged of a batch: it is the run's unit (stream 0); the others are recorded beside it.
    if (batch && serials.size() == 1) params["unit"] = serials.front();
    for (int k = 0; k < s.turn_ons; ++k) {
      if (k > 0) {  // the next turn-on of every judged unit
        for (const auto& serial : serials) power_cycle_unit(perform, serial);
        out << fmt::format("  power cycle of {}, turn-on {} of {}\n", fmt::join(serials, ", "), k + 1,
                           s.turn_ons)
            << std::flush;
      }
      const auto run_t0 = std::chrono::steady_clock::now();
      const std::int64_t id = daemon.start_run(s.procedure, params, "demo");
      ids.push_back(id);
      std::thread watch([&] {
        while (daemon.engine().active_run() == id) {
          if (signals.wait_for(std::chrono::milliseconds(200))) {
            try {
              daemon.engine().control(id, procedures::Control::stop);
            } catch (const procedures::StateError&) {
            }
            return;
          }
        }
      });
      const storage::RunStatus status = daemon.engine().wait(id);
      watch.join();
      const double run_wall =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - run_t0).count();
      std::vector<std::string> recorded;
      for (const auto& u : storage::UnitStore(db).units_of_run(id))
        recorded.push_back(fmt::format("{} (stream {})", u.serial, u.stream));
      out << fmt::format("  run {} ({}{}) {}: {:.0f} s of rig time in {:.1f} s; recorded {}\n", id,
                         s.procedure, s.turn_ons > 1 ? fmt::format(", turn-on {}", k + 1) : std::string(),
                         storage::to_string(status), s.rig_s, run_wall, fmt::join(recorded, ", "))
          << std::flush;
      if (status != storage::RunStatus::completed) all_completed = false;
      if (signals.triggered()) {
        out << "interrupted: no acceptance\n";
        return 3;
      }
    }
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out << fmt::format("acceptance runs done in {:.1f} s ({})\n", wall,
                     all_completed ? "all completed" : "not all completed")
      << std::flush;

  bool any_fail = false, any_error = !all_completed;
  std::vector<std::string> summary;
  for (const auto& serial : serials) {
    try {
      const StoredAcceptance a = judge_and_store(db, spec, serial, ids, authorised_by);
      print_acceptance_table(out, a.record);
      any_fail = any_fail || a.outcome == acceptance::Outcome::fail;
      any_error = any_error || a.outcome == acceptance::Outcome::error;
      summary.push_back(fmt::format("{} {} (acceptance {})", serial, acceptance::to_string(a.outcome), a.id));
      if (!key.empty()) {
        for (const char* format : {"json", "html", "pdf"}) {
          const auto path =
              (std::filesystem::path(out_dir) / fmt::format("{}-acceptance-{}.{}", serial, a.id, format))
                  .string();
          const std::string cert = issue_certificate(db, a.id, key, format, path);
          out << fmt::format("  certificate {} ({}) written to {}\n", cert, format, path);
        }
      }
    } catch (const CommandError& e) {
      out << fmt::format("unit {}: no acceptance: {}\n", serial, e.what());
      summary.push_back(serial + " error");
      any_error = true;
    }
  }
  out << fmt::format("acceptance: {}\n", fmt::join(summary, ", ")) << std::flush;
  return any_fail ? 1 : any_error ? 3 : 0;
}

}  // namespace fogrig::app
