// The run record in SQLite: runs, segments, events, results (architecture.md "Storage").
//
// A RunStore owns one SQLite connection (WAL, busy timeout) on the database file; it applies
// the schema migrations when it opens. Its calls serialise on an internal mutex, so one RunStore
// may be shared between threads; several may be open on the same file (the sample writer has
// its own connection). Every call commits before it returns, so what a
// call wrote survives a crash. Errors throw storage::StorageError (never swallowed: a storage
// error fails the run loudly; its kind() says why: storage/storage_error.hpp).
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "storage/storage_error.hpp"

namespace fogrig::storage {

enum class RunStatus { planned, running, paused, completed, stopped, aborted, halted, failed, interrupted };

std::string_view to_string(RunStatus s);
// Throws std::invalid_argument naming the value when it is not a status.
RunStatus run_status_from_string(std::string_view s);
// True for completed, stopped, aborted, halted, failed.
bool is_final(RunStatus s);

struct RunRecord {
  std::int64_t id = 0;
  std::string procedure;
  nlohmann::json params = nlohmann::json::object();
  nlohmann::json plan = nlohmann::json::object();
  nlohmann::json rig_config = nlohmann::json::object();
  nlohmann::json sim_config;  // null for a real rig; the truth for simulated runs
  RunStatus status = RunStatus::planned;
  std::string created_at;  // ISO 8601 UTC, e.g. 2026-12-12T17:03:00.123Z
  std::string started_at;  // empty until started
  std::string ended_at;    // empty until final
  std::string operator_name;
  std::string reason;                                  // why it stopped, aborted, failed or was interrupted
  nlohmann::json progress = nlohmann::json::object();  // engine's last progress snapshot
};

struct SegmentRecord {
  std::int64_t id = 0;
  std::int64_t run_id = 0;
  int stream = 0;
  std::string label;
  std::string kind;               // static | turn | rate | ramp | hold | ...
  std::int64_t first_sample = 0;  // sample index, inclusive
  std::int64_t last_sample = -1;  // inclusive; -1 while the segment is open
  nlohmann::json conditions = nlohmann::json::object();
};

struct EventRecord {
  std::int64_t id = 0;
  std::int64_t run_id = 0;
  std::string time;          // ISO 8601 UTC wall time
  std::int64_t sample = -1;  // rig clock: sample index of the run's stream 0, or -1
  std::string level;         // debug | info | warning | error
  std::string source;        // engine | daq | turntable | chamber | operator | pipeline | ...
  std::string message;
  nlohmann::json data = nlohmann::json::object();
};

// clang-tidy 14 flags the implicit members of an aggregate holding nlohmann::json; they do not throw.
// NOLINTNEXTLINE(bugprone-exception-escape)
struct ResultRecord {
  std::int64_t id = 0;
  std::int64_t run_id = 0;
  int stream = 0;  // the run's stream (unit) the result judges (storage/unit_store.hpp run_units)
  std::string pipeline;
  int version = 1;
  nlohmann::json result;
  std::string created_at;
};

struct RunFilter {
  std::optional<RunStatus> status;
  std::optional<std::string> procedure;
  int limit = 100;                     // 1..1000
  std::optional<std::int64_t> before;  // ids < before (paging, newest first)
  // Runs whose id, procedure, status, operator or reason contain this text (ASCII case-insensitive).
  std::optional<std::string> text;
  // Summary rows only, for lists: params, plan and rig_config are left null and sim_config is
  // {} for a simulated run (null otherwise) — a thermal plan is ~100 KB of JSON not parsed
  // per listed run.
  bool summary = false;
};

class RunStore {
 public:
  // Opens (creating if needed) the database and migrates it to the current schema.
  explicit RunStore(const std::string& path);
  ~RunStore();
  RunStore(const RunStore&) = delete;
  RunStore& operator=(const RunStore&) = delete;

  std::int64_t create_run(const std::string& procedure, const nlohmann::json& params,
                          const nlohmann::json& plan, const nlohmann::json& rig_config,
                          const nlohmann::json& sim_config, const std::string& operator_name);
  // Sets the status and reason; sets started_at on the first `running`, ended_at on a final
  // status. A final status is terminal: setting it again is a no-op, any other status throws
  // StorageError naming both. An unknown run throws StorageError.
  void set_status(std::int64_t run, RunStatus status, const std::string& reason = "");
  void set_plan(std::int64_t run, const nlohmann::json& plan);
  void set_progress(std::int64_t run, const nlohmann::json& progress);
  // Runs found running or paused become interrupted (called at daemon start), each with a
  // warning event "run interrupted: <reason>"; returns their ids, ascending.
  std::vector<std::int64_t> mark_interrupted(const std::string& reason);

  std::optional<RunRecord> get_run(std::int64_t run) const;
  // Newest first (id descending). A limit outside 1..1000 throws std::invalid_argument.
  std::vector<RunRecord> list_runs(const RunFilter& filter) const;
  // The number of runs in each status (index: RunStatus), one COUNT query.
  std::vector<std::int64_t> count_by_status() const;

  std::int64_t begin_segment(std::int64_t run, int stream, const std::string& label, const std::string& kind,
                             std::int64_t first_sample, const nlohmann::json& conditions);
  void end_segment(std::int64_t segment, std::int64_t last_sample);
  // The same, replacing the segment's conditions in the same statement (a condition measured
  // over the segment, such as the table's encoder angle of a rate segment).
  void end_segment(std::int64_t segment, std::int64_t last_sample, const nlohmann::json& conditions);
  std::vector<SegmentRecord> segments(std::int64_t run) const;

  std::int64_t add_event(std::int64_t run, const std::string& level, const std::string& source,
                         const std::string& message, const nlohmann::json& data = nlohmann::json::object(),
                         std::int64_t sample = -1);
  // Events with id > after_id, oldest first, at most `limit`.
  std::vector<EventRecord> events(std::int64_t run, std::int64_t after_id = 0, int limit = 10000) const;

  // `stream`: the run's stream whose samples the result judges (0 for a run of one unit).
  std::int64_t put_result(std::int64_t run, const std::string& pipeline, int version,
                          const nlohmann::json& result, int stream = 0);
  // The latest result of each pipeline of each stream of the run, by stream then pipeline; with
  // `stream`, that stream's only.
  std::vector<ResultRecord> results(std::int64_t run, std::optional<int> stream = std::nullopt) const;

  // PRAGMA integrity_check == "ok".
  bool integrity_ok() const;
  const std::string& path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fogrig::storage
