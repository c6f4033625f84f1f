// Running a calibration pipeline on a stored run: load the run's segments and samples from
// the database into arrays (SI), call the pure pipeline, and attach the truth of simulated runs
// (from the sim config stored with the run). Used by the engine on completion and by
// `fogrig analyze NAME --run ID`.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/default_init.hpp"
#include "core/parallel.hpp"
#include "procedures/pipelines/result.hpp"
#include "procedures/pipelines/segment_data.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"

namespace fogrig::procedures {

// A run as stored (its records and the decoded SI columns), before to_pipeline_data turns it into
// the pipelines' input (pipelines::RunData / pipelines::SegmentData: conditions parsed, gaps
// filled, unsettled ends trimmed).
struct StoredSegment {
  storage::SegmentRecord segment;
  std::vector<std::int64_t> index;        // sample index of each stored sample (if loaded)
  std::vector<std::vector<double>> rate;  // [channel][sample], SI (rad/s)
  // Instead of rate, with LoadOptions::rate_counts: [channel][sample] the stored counts (SI =
  // count × the layout's rate_lsb(channel)).
  std::vector<core::CountColumn> rate_counts;
  std::vector<std::vector<float>> temp_c;  // [channel][sample], °C (as float: exact for the stored counts)
  std::int64_t missing = 0;                // samples of the segment's range not stored (lost)
};

struct StoredRun {
  storage::RunRecord run;
  storage::StreamLayout layout;
  std::vector<StoredSegment> segments;
};

// What load_run_data decodes: the closed segments of stream `stream` (the run's unit on it; 0 for a
// run of one unit) for which `want` is true (all when unset), and of them the rate channels always, the
// temperatures and the sample indices when asked (a pipeline that needs neither holds only its rate columns).
// The engine records a run's segments on stream 0, its rig clock; every stream of the run counts
// its sample indices from its own first sample after the recording started (on the virtual rig
// the units stay within 128 samples of each other, docs/sim-config.md "Several units"). Another
// stream read on stream 0's segments takes each segment's range at the same rig time: the offset
// of its indices comes from the units' time tags, when they count one clock (the virtual rig's
// do; a real batch's when its units are synchronised) — a tag a whole number of periods from
// stream 0's at the segment's first sample, two samples agreeing, within 512 samples — and the
// encoder readings' times (table_angle_start_s / _end_s) move with it; tags of another clock give
// none and the range is taken by index. The stream whose segment records stream `stream` uses:
// its own when it has any, else stream 0's.
int segments_stream(const std::vector<storage::SegmentRecord>& segments, int stream);

struct LoadOptions {
  int stream = 0;
  std::function<bool(const storage::SegmentRecord&)> want;
  bool temperatures = true;
  bool indices = true;  // needed to fill gaps in motion segments (to_pipeline_data)
  // The rates as the stored counts (StoredSegment::rate_counts; half the memory of SI doubles),
  // for a caller that applies the LSB itself — to_pipeline_data does not (its rates stay empty).
  bool rate_counts = false;
};

// Loads the run and its segments' samples, decoded straight into columns
// (storage::SampleReader::read_columns: one allocation per column, no array of whole samples).
// Throws std::invalid_argument naming the run when it does not exist or has no samples (on the
// stream asked).
StoredRun load_run_data(const std::string& db_path, std::int64_t run, const LoadOptions& options = {});

// The pure pipelines' input (SI, conditions parsed from the segment JSON, the run's site, start
// times from the sample indices). Lost samples: static segments keep the stored samples only;
// in motion segments (turn, rate) a gap is filled by linear interpolation between its
// neighbours, so that integrated angles stay whole. Static and rate segments whose first or last
// samples still see the table moving (0.1 s means of a gyro departing from the segment's median
// by more than 10 robust σ + 5 °/h, or for rates 100 ppm of the rate) are trimmed at both ends —
// at most a quarter of the segment — and counted. A bad conditions JSON throws
// std::invalid_argument naming the segment.
struct LoadStats {
  std::int64_t filled = 0;                                     // samples interpolated in motion segments
  std::int64_t trimmed = 0;                                    // unsettled samples dropped at segment ends
  nlohmann::json trimmed_segments = nlohmann::json::object();  // label -> samples dropped
};
// Takes the columns of `data` (pass an rvalue to move them rather than copy them).
pipelines::RunData to_pipeline_data(StoredRun data, LoadStats* stats = nullptr);

// Runs pipeline `name` on stream `stream` of run `run` (its segments and samples; the truth of a
// simulated run is that stream's unit's, procedures/run_truth.hpp); the result names the stream
// and, when the run links one (run_units) or the layout names it, the unit's serial. The pipelines' long
// loops (the ADEV) run as tasks on `executor` when given (not owned: the CLI passes the machine's cores),
// else on the calling thread (the engine, whose worker pool already runs the pipelines). Throws
// PlanError("pipeline") for an unknown name and std::invalid_argument when the run lacks the data the
// pipeline needs.
pipelines::Result analyze_run(const std::string& name, std::int64_t run, const std::string& db_path,
                              core::Executor* executor = nullptr, int stream = 0);

// The streams of the run that recorded samples, ascending (the engine runs each pipeline on each).
std::vector<int> recorded_streams(const std::string& db_path, std::int64_t run);
// The serial of the unit on stream `stream` of the run: its run_units link, else the stream
// layout's unit name, else "".
std::string stream_unit_serial(const std::string& db_path, std::int64_t run, int stream);

// Procedure names (contract): noise, multiposition, rate-ladder, axes-m1, axes-m2, magnetic,
// thermal, ground-calibration; also axes-joint (the joint drift + SF + misalignment estimate).
// ground-calibration puts the calibration file (daq/compensation.hpp) in
// diagnostics.calibration. For simulated runs parameters carry the truth of the stored sim
// config (procedures/run_truth.hpp).
// Names of the pipelines that analyze_run knows.
std::vector<std::string> run_pipeline_names();

}  // namespace fogrig::procedures
