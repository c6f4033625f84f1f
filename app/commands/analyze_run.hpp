// The `--run ID [--stream K] [--db PATH]` form shared by the `fogrig analyze NAME` commands: runs the
// pipeline on a stored run (procedures::analyze_run), prints the result contract as JSON
// (--json) or a readable table, and stores it with the run unless --no-store is given.
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <memory>
#include <string>

#include "procedures/pipelines/result.hpp"
#include "storage/database_lock.hpp"

namespace fogrig::app {

struct RunAnalysisOptions {
  std::int64_t run = 0;
  int stream = 0;  // the run's stream (unit on the fixture) to judge
  std::string db = "fogrig.db";
  bool json = false;
  bool no_store = false;
};

// Adds --run, --stream, --db, --json and --no-store to `sub`. `run_required` makes --run mandatory.
void add_run_analysis_options(CLI::App& sub, RunAnalysisOptions& o, bool run_required);

// Runs and prints; returns the exit code. Throws CommandError for bad input.
int analyze_stored_run(const std::string& pipeline, const RunAnalysisOptions& o);
// The two halves: run the pipeline (CommandError for bad input), then store and print it.
pipelines::Result run_stored_analysis(const std::string& pipeline, const RunAnalysisOptions& o);
int print_and_store(const std::string& pipeline, const RunAnalysisOptions& o, const pipelines::Result& r);
// The database's writer lock (storage/database_lock.hpp) for a run analysis that stores its
// result, taken before the analysis starts; null with --no-store. A database a daemon holds
// throws CommandError naming it and the holder (and pointing at --no-store).
std::unique_ptr<storage::DatabaseLock> lock_for_store(const RunAnalysisOptions& o);

}  // namespace fogrig::app
