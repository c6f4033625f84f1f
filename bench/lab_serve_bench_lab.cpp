// The lab store of bench/lab_serve_bench.sh: a throwaway PostgreSQL filled fast, and the zero-loss
// check after the bench.
//
//   lab_serve_bench_lab serve RUNS RIGS
//     starts a throwaway cluster (lab/testing/pg_server.hpp), migrates the lab schema and fills it
//     in the server (generate_series) with RUNS runs over RIGS rigs `lab-rig-01`…: each run a
//     completed noise run with 3 segments, 3 events, 1 result, 4 streams and 4 units (4 unit rows
//     and run-unit links: serials of 50 part numbers) and 1 acceptance; no sample chunks (the live
//     rigs of the bench bring real ones). Prints one JSON line {"conninfo", "fill_s", "runs",
//     "deep_cursor", "deep_id"} and serves until SIGTERM or SIGINT, then stops and removes the cluster.
//   lab_serve_bench_lab compare CONNINFO RIG=DB...
//     every row and chunk of each rig database is in the lab under RIG, byte for byte, once
//     (lab/testing/rig_tables.hpp's mirrors of the rig's tables); prints each rig's rows and chunk
//     bytes on both sides, exits 1 on any difference.
#include <fmt/format.h>
#include <pthread.h>
#include <signal.h>

#include <chrono>
#include <cstdlib>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>

#include "lab/lab_schema.hpp"
#include "lab/pg.hpp"
#include "lab/testing/pg_server.hpp"
#include "lab/testing/rig_tables.hpp"

namespace {

using namespace fogrig;

// The runs of rig r (1..rigs) have ids 1..n, one every 10 minutes from 2026-09-01 (rig r offset
// by r seconds, so two rigs' runs never share a created_at).
constexpr const char* kFill = R"sql(
CREATE TEMP TABLE fill AS
  SELECT format('lab-rig-%s', lpad(r::text, 2, '0')) AS rig, i AS id,
         timestamp '2026-09-01' + i * interval '10 minutes' + r * interval '1 second' AS t
  FROM generate_series(1, {rigs}) r, generate_series(1, {per_rig}) i;
INSERT INTO rigs SELECT DISTINCT rig, now() FROM fill;
INSERT INTO runs SELECT rig, id, 'noise', '{{"duration_s":600,"stream":0}}',
  '{{"procedure":"noise","steps":[{{"kind":"warmup","duration_s":60}},{{"kind":"static","duration_s":600}}]}}',
  '{{"imu":{{"port":"/dev/ttyUSB0","baud":921600}},"turntable":{{"port":"/dev/ttyS1"}}}}', 'null', 'completed',
  to_char(t, 'YYYY-MM-DD"T"HH24:MI:SS.MS"Z"'), to_char(t + interval '1 second', 'YYYY-MM-DD"T"HH24:MI:SS.MS"Z"'),
  to_char(t + interval '661 seconds', 'YYYY-MM-DD"T"HH24:MI:SS.MS"Z"'), 'bench', '',
  '{{"fraction":1.0,"step":"static"}}'
  FROM fill;
INSERT INTO segments SELECT rig, (id - 1) * 3 + k, id, 0, (ARRAY['warmup','static','cooldown'])[k],
  (ARRAY['warmup','static','static'])[k], (k - 1) * 40000, k * 40000 - 1,
  '{{"temp_c":25.0,"rate_dps":0.0}}'
  FROM fill, generate_series(1, 3) k;
INSERT INTO events SELECT rig, (id - 1) * 3 + k, id, to_char(t + k * interval '200 seconds', 'YYYY-MM-DD"T"HH24:MI:SS.MS"Z"'),
  k * 40000, 'info', 'engine', (ARRAY['run started','step static','run completed'])[k], '{{}}'
  FROM fill, generate_series(1, 3) k;
INSERT INTO results SELECT rig, id, id, 'allan', 1,
  '{{"arw_dph":0.0021,"bias_instability_dph":0.0009,"tau_s":[1,10,100],"adev_dph":[0.01,0.003,0.001]}}',
  to_char(t + interval '662 seconds', 'YYYY-MM-DD"T"HH24:MI:SS.MS"Z"'), 0
  FROM fill;
INSERT INTO streams SELECT rig, id, s, '{{"unit":"space4","rate_hz":200,"channels":["g1","g2","g3","g4","temp_c"]}}'
  FROM fill, generate_series(0, 3) s;
INSERT INTO units SELECT rig, format('SN-%s-%s-%s', rig, id, s), format('PN-%s', lpad(((id * 4 + s) % 50)::text, 3, '0')),
  'space4', 'B', '2.1', to_char(t, 'YYYY-MM-DD"T"HH24:MI:SS.MS"Z"'), to_char(t, 'YYYY-MM-DD"T"HH24:MI:SS.MS"Z"')
  FROM fill, generate_series(0, 3) s;
INSERT INTO run_units SELECT rig, id, s, format('SN-%s-%s-%s', rig, id, s), format('unit%s', s + 1), 'config'
  FROM fill, generate_series(0, 3) s;
INSERT INTO acceptances SELECT rig, id, to_char(t + interval '1 hour', 'YYYY-MM-DD"T"HH24:MI:SS.MS"Z"'),
  format('SN-%s-%s-0', rig, id), 'space4-acceptance', '1', md5('spec'), '{{"name":"space4-acceptance"}}', 'simple',
  CASE WHEN id % 17 = 0 THEN 'fail' ELSE 'pass' END, format('[%s]', id),
  '{{"measurements":[{{"requirement":"arw","parameter":"arw_dph","value":0.0021}}]}}', 'bench'
  FROM fill;
)sql";

int serve(long runs, int rigs) {
  lab_testing::PgServer server;
  // Blocked once the server runs (its processes keep their own signals): taken by sigwait below.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
  const auto t0 = std::chrono::steady_clock::now();
  std::string deep, deep_id;
  {
    lab::PgConnection pg(server.conninfo());
    lab::migrate_lab(pg);
    pg.exec(fmt::format(fmt::runtime(kFill), fmt::arg("rigs", rigs), fmt::arg("per_rig", runs / rigs)),
            "filling the lab store");
    // As autovacuum leaves a table after inserts: statistics, and the visibility map that lets a
    // part's serials be read from the index alone.
    pg.exec("VACUUM ANALYZE", "vacuuming the lab store");
    // A cursor 90 % down the list across rigs, and a run id 90 % down one rig's list.
    const auto r = pg.exec(fmt::format("SELECT created_at || ',' || rig_id || ',' || id FROM runs ORDER BY "
                                       "created_at DESC, rig_id DESC, id DESC OFFSET {} LIMIT 1",
                                       runs * 9 / 10),
                           "a deep cursor");
    deep = lab::cell(r, 0, 0);
    deep_id = std::to_string(runs / rigs / 10);
  }
  const double fill_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << nlohmann::json{{"conninfo", server.conninfo()},
                              {"fill_s", fill_s},
                              {"runs", runs / rigs * rigs},
                              {"deep_cursor", deep},
                              {"deep_id", deep_id}}
                   .dump()
            << std::endl;
  int sig = 0;
  sigwait(&set, &sig);
  pthread_sigmask(SIG_UNBLOCK, &set, nullptr);
  return 0;
}

int compare(const std::string& conninfo, int argc, char** argv) {
  lab::PgConnection pg(conninfo);
  bool same = true;
  for (int i = 0; i < argc; ++i) {
    const std::string arg = argv[i];
    const auto eq = arg.find('=');
    if (eq == std::string::npos) {
      std::cerr << "compare: '" << arg << "' is not RIG=DB\n";
      return 2;
    }
    const std::string rig = arg.substr(0, eq), db = arg.substr(eq + 1);
    std::size_t rig_rows = 0, lab_rows = 0, rig_bytes = 0, lab_bytes = 0;
    std::string diff;
    for (const auto& m : lab_test::mirrors()) {
      const auto want = lab_test::sqlite_rows(db, m);
      const auto got = lab_test::lab_rows(pg, rig, m);
      rig_rows += want.size();
      lab_rows += got.size();
      if (m.table == "sample_chunks") {
        for (const auto& r : want) rig_bytes += (r[6].size() + r[7].size()) / 2;
        for (const auto& r : got) lab_bytes += (r[6].size() + r[7].size()) / 2;
      }
      if (got != want) diff += fmt::format(" {} (rig {} rows, lab {})", m.table, want.size(), got.size());
    }
    std::cout << fmt::format("{}: rig {} rows, {} chunk bytes; lab {} rows, {} chunk bytes: {}\n", rig,
                             rig_rows, rig_bytes, lab_rows, lab_bytes,
                             diff.empty() ? "identical" : "DIFFERENT in" + diff);
    same = same && diff.empty();
  }
  return same ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string cmd = argc > 1 ? argv[1] : "";
  try {
    if (cmd == "serve" && argc == 4) return serve(std::atol(argv[2]), std::atoi(argv[3]));
    if (cmd == "compare" && argc >= 4) return compare(argv[2], argc - 3, argv + 3);
  } catch (const std::exception& e) {
    std::cerr << "lab_serve_bench_lab " << cmd << ": " << e.what() << "\n";
    return 1;
  }
  std::cerr << "usage: lab_serve_bench_lab serve RUNS RIGS | compare CONNINFO RIG=DB...\n";
  return 2;
}
