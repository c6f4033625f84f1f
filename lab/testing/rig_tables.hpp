// Helpers of the lab tests and bench (header-only, test-only): a rig database built with the storage API, and
// every row of a rig's tables read back from SQLite and from the lab store in one comparable form.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <string>
#include <vector>

#include "lab/pg.hpp"
#include "storage/acceptance_store.hpp"
#include "storage/certificate_store.hpp"
#include "storage/database.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "storage/testing/support.hpp"
#include "storage/unit_store.hpp"

namespace fogrig::lab_test {

// The mirrored columns of each table, by the rig's names, with its ORDER BY; blobs are marked.
struct Mirror {
  std::string table;
  std::vector<std::string> cols;
  std::vector<bool> blob;
  std::string order;
};

inline std::vector<Mirror> mirrors() {
  return {
      {"runs",
       {"id", "procedure", "params", "plan", "rig_config", "sim_config", "status", "created_at", "started_at",
        "ended_at", "operator", "reason", "progress"},
       {},
       "id"},
      {"segments",
       {"id", "run_id", "stream", "label", "kind", "first_sample", "last_sample", "conditions"},
       {},
       "id"},
      {"events", {"id", "run_id", "time", "sample", "level", "source", "message", "data"}, {}, "id"},
      {"results", {"id", "run_id", "pipeline", "version", "result", "created_at"}, {}, "id"},
      {"streams", {"run_id", "stream", "layout"}, {}, "run_id, stream"},
      {"sample_chunks",
       {"run_id", "stream", "first_index", "last_index", "count", "encoding", "summary", "data"},
       {false, false, false, false, false, false, true, true},
       "run_id, stream, first_index"},
      {"units",
       {"serial", "part_number", "unit_type", "hardware_revision", "firmware", "first_seen", "last_seen"},
       {},
       "serial"},
      {"run_units", {"run_id", "stream", "serial", "unit_name", "source"}, {}, "run_id, stream"},
      {"acceptances",
       {"id", "created_at", "unit_serial", "spec_name", "spec_version", "spec_sha256", "spec",
        "decision_rule", "outcome", "runs", "record", "authorised_by"},
       {},
       "id"},
      {"certificates", {"id", "certificate_id", "acceptance_id", "issued_at", "document"}, {}, "id"},
  };
}

using Rows = std::vector<std::vector<std::string>>;

inline std::string select_list(const Mirror& m, bool pg) {
  std::string s;
  for (std::size_t i = 0; i < m.cols.size(); ++i) {
    const bool b = i < m.blob.size() && m.blob[i];
    std::string c = m.cols[i];
    if (b)
      c = pg ? "encode(" + c + ", 'hex')" : "lower(hex(" + c + "))";
    else if (pg)
      c = c + "::text";
    s += (i ? ", " : "") + c;
  }
  return s;
}

inline Rows sqlite_rows(const std::string& db_path, const Mirror& m) {
  storage::Database db(db_path);
  auto st = db.prepare("SELECT " + select_list(m, false) + " FROM " + m.table + " ORDER BY " + m.order);
  Rows out;
  while (st.step()) {
    std::vector<std::string> r;
    for (std::size_t i = 0; i < m.cols.size(); ++i) r.push_back(st.column_text(static_cast<int>(i)));
    out.push_back(std::move(r));
  }
  return out;
}

inline Rows lab_rows(lab::PgConnection& pg, const std::string& rig, const Mirror& m) {
  // ORDER BY the table's columns (qualified: the output columns are text casts of the same name).
  std::string order;
  for (std::size_t at = 0; at < m.order.size();) {
    const auto end = std::min(m.order.find(", ", at), m.order.size());
    order += (order.empty() ? "" : ", ") + m.table + "." + m.order.substr(at, end - at);
    at = end + 2;
  }
  const auto r = pg.exec_params(
      "SELECT " + select_list(m, true) + " FROM " + m.table + " WHERE rig_id = $1 ORDER BY " + order, {rig},
      "read");
  Rows out;
  for (int i = 0; i < lab::rows(r); ++i) {
    std::vector<std::string> row;
    for (std::size_t c = 0; c < m.cols.size(); ++c) row.push_back(lab::cell(r, i, static_cast<int>(c)));
    out.push_back(std::move(row));
  }
  return out;
}

// Every row and chunk of the rig database is in the lab under `rig`, byte for byte, once.
inline void expect_lab_equals_rig(lab::PgConnection& pg, const std::string& db_path, const std::string& rig) {
  for (const auto& m : mirrors()) {
    const auto want = sqlite_rows(db_path, m);
    const auto got = lab_rows(pg, rig, m);
    EXPECT_EQ(got.size(), want.size()) << m.table << " of rig " << rig;
    if (got == want) continue;
    std::size_t i = 0;
    while (i < got.size() && i < want.size() && got[i] == want[i]) ++i;
    std::string g, w;
    for (const auto& v : i < got.size() ? got[i] : std::vector<std::string>{}) g += v.substr(0, 40) + "|";
    for (const auto& v : i < want.size() ? want[i] : std::vector<std::string>{}) w += v.substr(0, 40) + "|";
    ADD_FAILURE() << m.table << " of rig " << rig << " differs at row " << i << ":\n lab: " << g
                  << "\n rig: " << w;
  }
}

// A rig database: `runs` noise runs of `samples` samples each (two streams), completed unless
// `leave_running`, with segments, events, a result, a unit each and one acceptance.
struct RigBuilder {
  std::string path;
  storage::RunStore runs;
  storage::UnitStore units;
  explicit RigBuilder(std::string p) : path(p), runs(p), units(p) {}

  std::int64_t add_run(int samples, bool leave_running, std::uint64_t seed = 1) {
    const auto run = runs.create_run("noise", {{"duration_s", samples / 200.0}}, {{"steps", 1}},
                                     {{"rig", "virtual"}}, {{"seed", seed}}, "tester");
    runs.set_status(run, storage::RunStatus::running);
    const auto seg = runs.begin_segment(run, 0, "static", "static", 0, {{"temp_c", 25.0}});
    runs.add_event(run, "info", "engine", "run started\twith a tab\nand a newline \\ backslash", {{"k", 1}});
    {
      storage::SampleWriter w(path);
      storage::StreamLayout lv;
      lv.unit_type = "lv6";
      lv.rate_channels = 6;
      lv.channel_names = {"gx", "gy", "gz", "ax", "ay", "az"};
      w.open_stream(run, 0, storage::StreamLayout{});
      w.open_stream(run, 1, lv);
      storage::testing::RealisticStream s0(seed), s1(seed + 100);
      for (int i = 0; i < samples; ++i) {
        w.push(run, 0, s0.next());
        w.push(run, 1, s1.next());
      }
      w.flush();
    }
    units.link_run_unit(run, 0, "SN-" + std::to_string(run), "imu", "reported");
    if (!leave_running) {
      runs.end_segment(seg, samples - 1);
      runs.put_result(run, "allan", 1, {{"arw_deg_rth", 0.005}});
      runs.add_event(run, "info", "engine", "run completed");
      runs.set_status(run, storage::RunStatus::completed);
    }
    return run;
  }

  void add_acceptance(std::int64_t run) {
    storage::AcceptanceStore a(path);
    storage::NewAcceptance n;
    n.unit_serial = "SN-" + std::to_string(run);
    n.spec_name = "space4";
    n.spec_version = "1";
    n.spec_sha256 = std::string(64, 'a');
    n.spec_text = "name: space4\n";
    n.decision_rule = "simple";
    n.outcome = "pass";
    n.runs = {run};
    n.record = {{"verdict", "pass"}};
    const auto stored = a.add(n);
    // Its certificate as issued (the document's bytes only matter to the mirror: any JSON text).
    storage::CertificateStore c(path);
    c.add({"FRC-test-" + std::to_string(stored.id) + "-20261220T153000Z", stored.id, "2026-12-20T15:30:00Z",
           "{\n  \"acceptance\": {\"id\": " + std::to_string(stored.id) + "},\n  \"tab\": \"a\\tb\"\n}\n"});
  }
};

}  // namespace fogrig::lab_test
