#include "app/commands/analyze_run.hpp"

#include <fmt/format.h>

#include <filesystem>
#include <iostream>

#include "app/commands/registry.hpp"
#include "core/parallel.hpp"
#include "daq/compensation.hpp"
#include "procedures/plan.hpp"
#include "procedures/run_analysis.hpp"
#include "storage/run_store.hpp"

namespace fogrig::app {

static const bool analyze_group = register_group("analyze", "Run a calibration pipeline on a run or a file");

void add_run_analysis_options(CLI::App& sub, RunAnalysisOptions& o, bool run_required) {
  auto* run = sub.add_option("--run", o.run, "run id")->check(CLI::PositiveNumber);
  if (run_required) run->required();
  sub.add_option("--stream", o.stream, "the run's stream (unit on the fixture) to judge")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub.add_option("--db", o.db, "database file")->capture_default_str();
  sub.add_flag("--json", o.json, "print the result contract as JSON");
  sub.add_flag("--no-store", o.no_store, "do not store the result with the run");
}

pipelines::Result run_stored_analysis(const std::string& pipeline, const RunAnalysisOptions& o) {
  if (!std::filesystem::exists(o.db)) throw CommandError("no database at " + o.db + " (give --db PATH)");
  try {
    // The command owns the machine: the pipelines' long loops get every core.
    core::ThreadExecutor cores;
    return procedures::analyze_run(pipeline, o.run, o.db, &cores, o.stream);
  } catch (const procedures::PlanError& e) {
    throw CommandError(e.what());
  } catch (const std::invalid_argument& e) {
    throw CommandError(e.what());
  }
}

std::unique_ptr<storage::DatabaseLock> lock_for_store(const RunAnalysisOptions& o) {
  // No database: the analysis says so itself (and no lock file is left for a database that isn't).
  if (o.no_store || !std::filesystem::exists(o.db)) return nullptr;
  try {
    return std::make_unique<storage::DatabaseLock>(o.db, "fogrig analyze");
  } catch (const storage::DatabaseBusyError& e) {
    throw CommandError(std::string(e.what()) + "; `--no-store` analyses without storing");
  }
}

int analyze_stored_run(const std::string& pipeline, const RunAnalysisOptions& o) {
  const auto lock = lock_for_store(o);
  return print_and_store(pipeline, o, run_stored_analysis(pipeline, o));
}

int print_and_store(const std::string& pipeline, const RunAnalysisOptions& o, const pipelines::Result& r) {
  if (!o.no_store) {
    storage::RunStore store(o.db);
    store.put_result(o.run, pipeline, r.version, r.to_json(), r.stream);
  }
  if (o.json) {
    std::cout << r.to_json().dump() << "\n";
    return 0;
  }
  std::cout << fmt::format("{} on run {}{}: {}\n", pipeline, o.run,
                           r.stream == 0 && r.unit_serial.empty()
                               ? std::string()
                               : fmt::format(" stream {}{}", r.stream,
                                             r.unit_serial.empty() ? "" : " (unit " + r.unit_serial + ")"),
                           r.verdict);
  std::cout << fmt::format("  {:<16} {:>14} {:>12} {:>14} {:>12}  {}\n", "parameter", "estimate", "std error",
                           "truth", "error", "unit");
  for (const auto& p : r.parameters) {
    auto opt = [](const std::optional<double>& v) {
      return v ? fmt::format("{:.6g}", *v) : std::string("-");
    };
    std::cout << fmt::format("  {:<16} {:>14.6g} {:>12} {:>14} {:>12}  {}\n", p.name, p.estimate,
                             opt(p.std_error), opt(p.truth), opt(p.error()), p.unit);
  }
  for (const auto& t : r.tests)
    std::cout << fmt::format("  test {:<10} F = {:.4g}  (5 %: {:.4g}, 1 %: {:.4g})  {}\n", t.name,
                             t.statistic, t.critical_5, t.critical_1,
                             t.significant_1   ? "significant at 1 %"
                             : t.significant_5 ? "significant at 5 %"
                                               : "not significant");
  return 0;
}

namespace {

CommandAction stored_run_command(CLI::App& sub, const std::string& pipeline) {
  auto o = std::make_shared<RunAnalysisOptions>();
  add_run_analysis_options(sub, *o, true);
  return [o, pipeline] { return analyze_stored_run(pipeline, *o); };
}

FOGRIG_COMMAND("analyze/noise", "Allan deviation, PSD and noise coefficients of a stored run",
               [](CLI::App& sub) { return stored_run_command(sub, "noise"); });
FOGRIG_COMMAND("analyze/multiposition",
               "Gyro biases from the static positions of a stored run (docs/methods/ground.md §7)",
               [](CLI::App& sub) { return stored_run_command(sub, "multiposition"); });
FOGRIG_COMMAND("analyze/rate-ladder",
               "Scale factor, asymmetry and non-linearity from a rate ladder (docs/methods/ground.md §7)",
               [](CLI::App& sub) { return stored_run_command(sub, "rate-ladder"); });
FOGRIG_COMMAND("analyze/axes-m1",
               "Sensitive-axis angles by method 1, direct measurements (docs/methods/ground.md §6)",
               [](CLI::App& sub) { return stored_run_command(sub, "axes-m1"); });
FOGRIG_COMMAND("analyze/axes-m2",
               "Sensitive-axis angles by method 2, the strapdown algorithm (docs/methods/ground.md §6)",
               [](CLI::App& sub) { return stored_run_command(sub, "axes-m2"); });
FOGRIG_COMMAND("analyze/axes-joint",
               "Joint drift, scale-factor and misalignment estimate from turns and statics",
               [](CLI::App& sub) { return stored_run_command(sub, "axes-joint"); });
FOGRIG_COMMAND("analyze/magnetic",
               "Magnetic sensitivity, open vs shielded, per azimuth (docs/methods/ground.md §4)",
               [](CLI::App& sub) { return stored_run_command(sub, "magnetic"); });

struct GroundArgs {
  RunAnalysisOptions run;
  std::string calibration_out;
};

FOGRIG_COMMAND("analyze/ground-calibration",
               "All ground pipelines on a run, and the calibration file (biases, SF, axes, thermal model)",
               [](CLI::App& sub) -> CommandAction {
                 auto a = std::make_shared<GroundArgs>();
                 add_run_analysis_options(sub, a->run, true);
                 sub.add_option("--calibration-out", a->calibration_out,
                                "write the calibration file (JSON) for the compensation stage here");
                 return [a] {
                   const auto lock = lock_for_store(a->run);
                   const pipelines::Result r = run_stored_analysis("ground-calibration", a->run);
                   if (!a->calibration_out.empty()) try {
                       daq::Calibration::from_json(r.diagnostics.at("calibration")).save(a->calibration_out);
                     } catch (const std::exception& e) {
                       throw CommandError(std::string("--calibration-out: ") + e.what());
                     }
                   if (!a->calibration_out.empty())
                     std::cerr << "calibration file written to " << a->calibration_out << "\n";
                   return print_and_store("ground-calibration", a->run, r);
                 };
               });
}  // namespace

}  // namespace fogrig::app
