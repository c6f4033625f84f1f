// The back-fill of a rig database into the lab store (issue 19's goal: a 10 h 200 Hz run in
// ≤ 10 s), against the limit: one plain COPY of the same chunk bytes into a bare table.
// Usage: lab_push_bench [DB]   (default /work/bench/noise10h.db; copied to a temp dir first,
// the original is never written). Needs PostgreSQL's binaries (scripts/install-deps).
#include <fmt/format.h>

#include <chrono>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "lab/pg.hpp"
#include "lab/push.hpp"
#include "lab/testing/pg_server.hpp"
#include "storage/database.hpp"
#include "storage/testing/support.hpp"

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace fogrig;
  const std::string source = argc > 1 ? argv[1] : "/work/bench/noise10h.db";
  if (!std::filesystem::exists(source)) {
    std::cerr << "lab_push_bench: no database at " << source << " (give one: a 10 h 200 Hz run)\n";
    return 2;
  }
  storage::testing::TempDir tmp;
  const auto db = tmp.file("rig.db");
  std::filesystem::copy_file(source, db);
  lab_testing::PgServer server;

  // The limit: the chunks' bytes, already in memory as COPY text, copied into a bare table.
  std::vector<std::string> rows;
  std::int64_t bytes = 0, chunks = 0;
  {
    storage::Database d(db);
    auto st = d.prepare(
        "SELECT run_id, stream, first_index, lower(hex(summary)), lower(hex(data)), "
        "length(summary) + length(data) FROM sample_chunks ORDER BY rowid");
    std::string buf;
    while (st.step()) {
      buf += fmt::format("{}\t{}\t{}\t\\\\x{}\t\\\\x{}\n", st.column_int64(0), st.column_int64(1),
                         st.column_int64(2), st.column_text(3), st.column_text(4));
      bytes += st.column_int64(5);
      ++chunks;
      if (buf.size() > (1u << 20)) rows.push_back(std::move(buf)), buf.clear();
    }
    rows.push_back(std::move(buf));
  }
  double copy_s = 0;
  {
    lab::PgConnection pg(server.conninfo());
    pg.exec(
        "CREATE TABLE bare (run_id bigint, stream bigint, first_index bigint, summary bytea, data bytea);"
        "ALTER TABLE bare ALTER COLUMN summary SET STORAGE EXTERNAL, ALTER COLUMN data SET STORAGE EXTERNAL",
        "bare table");
    const auto t0 = std::chrono::steady_clock::now();
    pg.begin_copy("COPY bare FROM STDIN", "copy");
    for (const auto& r : rows) pg.put_copy(r, "copy");
    pg.end_copy("copy");
    copy_s = seconds_since(t0);
  }

  lab::PushOptions o;
  o.rig_id = "bench";
  const auto t0 = std::chrono::steady_clock::now();
  lab::LabPusher p(db, server.conninfo(), o);
  const auto stats = p.push_all();
  const double push_s = seconds_since(t0);
  const double mb = static_cast<double>(bytes) / 1e6;
  std::cout << fmt::format("lab push of {}: {} chunks, {:.1f} MB in {} batches\n", source, chunks, mb,
                           stats.batches);
  std::cout << fmt::format(
      "  push (SQLite read, COPY to staging, upsert into the partition): {:.2f} s, {:.1f} MB/s "
      "(goal <= 10 s: {})\n",
      push_s, mb / push_s, push_s <= 10.0 ? "met" : "NOT met");
  std::cout << fmt::format(
      "  limit (plain COPY of the same bytes from memory into a bare table): {:.2f} s, "
      "{:.1f} MB/s\n",
      copy_s, mb / copy_s);
  std::cout << fmt::format("  ratio push / limit: {:.2f}\n", push_s / copy_s);
  return 0;
}
