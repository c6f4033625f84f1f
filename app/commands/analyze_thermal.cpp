// fogrig analyze thermal (--input FILE.csv | --run ID [--db PATH]) [--json]
// The thermal pipeline (docs/methods/ground.md §5). --input reads a CSV with the columns
// temp_level_c,grad_level_c_per_min,segment,sample,error_dph (one row per sample, error in °/h)
// and runs the paper's two-factor ANOVA and the type-II ANOVA (tests F_T F_G F_TG); --run runs
// the whole pipeline on a stored run (per gyro, with the drift model).
#include <fstream>
#include <iostream>

#include "app/commands/analyze_run.hpp"
#include "app/commands/registry.hpp"
#include "daq/csv_table.hpp"
#include "procedures/pipelines/thermal.hpp"

namespace fogrig::app {
namespace {

struct ThermalArgs {
  std::string input;
  RunAnalysisOptions run;
};

int run_thermal_file(const ThermalArgs& a) {
  std::ifstream in(a.input, std::ios::binary);
  if (!in) throw CommandError("cannot open --input '" + a.input + "'");
  pipelines::Result r;
  try {
    const daq::CsvTable table = daq::read_csv_table(in);
    std::vector<pipelines::NamedColumn> columns;
    for (std::size_t k = 0; k < table.names.size(); ++k)
      columns.push_back({table.names[k], table.columns[k]});
    r = pipelines::analyze_thermal_cells(pipelines::thermal_cells_from_columns(columns));
  } catch (const daq::CsvError& e) {
    throw CommandError(a.input + ": " + e.what());
  } catch (const std::invalid_argument& e) {
    throw CommandError(a.input + ": " + e.what());
  }
  if (a.run.json) {
    std::cout << r.to_json().dump() << "\n";
    return 0;
  }
  std::cout << "thermal ANOVA of " << a.input << ": " << r.verdict << "\n";
  for (const auto& t : r.tests)
    std::cout << "  " << t.name << " = " << t.statistic << "  dof (" << t.dof[0] << ", " << t.dof[1]
              << ")  5 %: " << t.critical_5 << "  1 %: " << t.critical_1 << "  "
              << (t.significant_1   ? "significant at 1 %"
                  : t.significant_5 ? "significant at 5 %"
                                    : "not significant")
              << "\n";
  return 0;
}

CommandAction setup_analyze_thermal(CLI::App& sub) {
  auto a = std::make_shared<ThermalArgs>();
  auto* input =
      sub.add_option("--input", a->input,
                     "CSV: temp_level_c,grad_level_c_per_min,segment,sample,error_dph (error in deg/h)");
  add_run_analysis_options(sub, a->run, false);
  input->excludes(sub.get_option("--run"));
  return [a] {
    if (!a->input.empty()) return run_thermal_file(*a);
    if (a->run.run > 0) return analyze_stored_run("thermal", a->run);
    throw CommandError("give --input FILE.csv or --run ID");
  };
}

}  // namespace

FOGRIG_COMMAND("analyze/thermal",
               "Thermal ANOVA (paper and type II) and drift model, of a CSV or a stored run",
               setup_analyze_thermal);

}  // namespace fogrig::app
