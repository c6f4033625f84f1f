// fogrig export --run ID [--db PATH] --format json|csv|html|bundle|hdf5 --out PATH [--segment LABEL |
// --segment-index N]
//
// hdf5:   the whole run, every sample of every stream as raw counts with their LSBs, segments,
//         events, the run record, plan and results (export/hdf5_export.hpp, docs/export.md).
// html:   the report of web/report.hpp (= GET /api/v1/runs/{id}/report.html): self-contained, inline SVG.
// bundle: a new directory PATH with report.html, run.json and results.csv.
//
// json: the whole run record, {format, version, run, plan, segments:[{label, kind, stream,
//       first_sample, last_sample (inclusive; null while open), conditions}], streams, events,
//       results} — web/report.hpp, the same document as GET /api/v1/runs/{id}/report.json.
// csv:  the samples of one segment: "index," + the daq CSV columns (daq/sample_csv.hpp), one row
//       per stored sample, index = the run's stream-0 sample index.
// The file is written beside --out and renamed into place, so a failed export leaves no half
// file; --out - writes to stdout.
#include <fmt/format.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <future>
#include <iostream>
#include <memory>
#include <vector>

#include "app/commands/registry.hpp"
#include "daq/sample_csv.hpp"
#include "daq/unit_driver.hpp"
#include "export/hdf5_export.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "web/report.hpp"

namespace fogrig::app {
namespace {

using nlohmann::json;

struct ExportOptions {
  std::int64_t run = 0;
  std::string db = "fogrig.db";
  std::string format;
  std::string out;
  std::string segment;     // csv: the segment's label
  int segment_index = -1;  // csv: or its position in the run's segments (0-based)
};

storage::SegmentRecord pick_segment(const std::vector<storage::SegmentRecord>& segs, const ExportOptions& o) {
  if (segs.empty()) throw CommandError(fmt::format("--run {}: the run has no segments to export", o.run));
  auto labels = [&] {
    std::string l;
    for (std::size_t i = 0; i < segs.size(); ++i)
      l += fmt::format("{}{}:{}", i ? ", " : "", i, segs[i].label);
    return l;
  };
  if (o.segment_index >= 0) {
    if (static_cast<std::size_t>(o.segment_index) >= segs.size())
      throw CommandError(fmt::format("--segment-index {}: the run has {} segments ({})", o.segment_index,
                                     segs.size(), labels()));
    return segs[static_cast<std::size_t>(o.segment_index)];
  }
  if (o.segment.empty()) {
    if (segs.size() == 1) return segs[0];
    throw CommandError(
        fmt::format("--format csv needs --segment LABEL or --segment-index N (segments: {})", labels()));
  }
  std::vector<const storage::SegmentRecord*> hits;
  for (const auto& s : segs)
    if (s.label == o.segment) hits.push_back(&s);
  if (hits.empty())
    throw CommandError(fmt::format("--segment {}: no such segment (segments: {})", o.segment, labels()));
  if (hits.size() > 1)
    throw CommandError(fmt::format("--segment {}: {} segments have this label; give --segment-index N ({})",
                                   o.segment, hits.size(), labels()));
  return *hits[0];
}

void write_csv(std::ostream& out, const storage::SampleReader& reader, const storage::RunRecord& run,
               const storage::SegmentRecord& seg) {
  if (seg.last_sample < 0)
    throw CommandError(fmt::format("segment {} is still open (the run is recording it)", seg.label));
  // The columns of the unit that recorded the stream (a launch-vehicle unit: 3 gyros, 3 accelerometers).
  daq::UnitType unit = daq::UnitType::space;
  for (const auto& st : reader.streams(run.id))
    if (st.stream == seg.stream)
      for (const auto& d : daq::unit_drivers())
        if (st.layout.unit_type == d.storage_type) unit = d.type;
  out << "index," << daq::csv_header(unit) << '\n';
  // Read in slices so a long segment (a 10 h thermal run) never sits in memory whole. Slices are
  // formatted on two threads (one formatter and one buffer each, the next two slices in flight)
  // while this thread writes the oldest finished one: formatting and the kernel's copy into the
  // page cache, the two halves of the work, run side by side.
  constexpr std::int64_t kSlice = 16384;
  constexpr std::size_t kWorkers = 2;
  struct Worker {
    std::unique_ptr<daq::SampleCsvFormatter> format;
    std::vector<char> bytes;
    std::size_t size = 0;
    std::future<void> done;
  };
  std::array<Worker, kWorkers> workers;
  for (auto& w : workers) {
    w.format = std::make_unique<daq::SampleCsvFormatter>(unit);
    w.bytes.resize(static_cast<std::size_t>(kSlice) * daq::SampleCsvFormatter::kMaxIndexedRowBytes);
  }
  auto start = [&](Worker& w, std::int64_t from) {
    w.done = std::async(std::launch::async, [&w, &reader, &run, &seg, from] {
      const auto samples =
          reader.read(run.id, seg.stream, from, std::min(seg.last_sample, from + kSlice - 1));
      char* at = w.bytes.data();
      for (const auto& s : samples) at = w.format->write_indexed_row(at, s);
      w.size = static_cast<std::size_t>(at - w.bytes.data());
    });
  };
  std::int64_t next = seg.first_sample;
  for (auto& w : workers)
    if (next <= seg.last_sample) {
      start(w, next);
      next += kSlice;
    }
  for (std::size_t turn = 0;; turn = (turn + 1) % kWorkers) {
    Worker& w = workers[turn];
    if (!w.done.valid()) break;
    w.done.get();
    out.write(w.bytes.data(), static_cast<std::streamsize>(w.size));
    if (next <= seg.last_sample) {
      start(w, next);
      next += kSlice;
    }
  }
}

void write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << text;
  f.flush();
  if (!f) throw CommandError("--out: cannot write " + path.string());
}

// A directory: report.html, run.json (the json export) and results.csv (web/report.hpp), built
// beside --out and renamed into place.
int write_bundle(const ExportOptions& o, const storage::RunStore& store, const storage::SampleReader& reader,
                 const storage::RunRecord& run) {
  if (o.out == "-") throw CommandError("--out -: a bundle is a directory, not stdout");
  const std::filesystem::path target(o.out);
  if (std::filesystem::exists(target))
    throw CommandError("--out " + o.out + ": exists (a bundle is a new directory)");
  const std::filesystem::path tmp = target.string() + ".part";
  std::filesystem::remove_all(tmp);
  std::filesystem::create_directories(tmp);
  try {
    write_file(tmp / "report.html", web::run_report_html(store, reader, run));
    write_file(tmp / "run.json", web::run_export_json(store, reader, run).dump(1) + "\n");
    write_file(tmp / "results.csv", web::results_csv(store.results(run.id)));
  } catch (...) {
    std::filesystem::remove_all(tmp);
    throw;
  }
  std::filesystem::rename(tmp, target);
  std::cerr << fmt::format("run {} exported as a bundle (report.html, run.json, results.csv) to {}\n", run.id,
                           o.out);
  return 0;
}

// The whole run as HDF5, written beside --out and renamed into place.
int write_hdf5(const ExportOptions& o, const storage::RunStore& store, const storage::SampleReader& reader,
               const storage::RunRecord& run) {
  if (o.out == "-") throw CommandError("--out -: an HDF5 file is written to a file, not stdout");
  const std::filesystem::path target(o.out);
  if (std::filesystem::is_directory(target)) throw CommandError("--out " + o.out + ": is a directory");
  const std::filesystem::path tmp = target.string() + ".part";
  exports::Hdf5ExportStats stats;
  try {
    stats = exports::write_run_hdf5(store, reader, run.id, tmp.string());
  } catch (const exports::ExportError& e) {
    std::filesystem::remove(tmp);
    throw CommandError(e.what());
  } catch (...) {
    std::filesystem::remove(tmp);
    throw;
  }
  std::filesystem::rename(tmp, target);
  std::cerr << fmt::format("run {} exported as hdf5 ({} samples in {} stream{}) to {}\n", run.id,
                           stats.samples, stats.streams, stats.streams == 1 ? "" : "s", o.out);
  return 0;
}

int run_export(const ExportOptions& o) {
  if (o.format != "json" && o.format != "csv" && o.format != "html" && o.format != "bundle" &&
      o.format != "hdf5")
    throw CommandError(
        "--format " + o.format +
        ": must be json or csv (samples of a segment), html (the report), bundle (a directory) "
        "or hdf5 (the whole run with every sample)");
  if (o.format != "csv" && (!o.segment.empty() || o.segment_index >= 0))
    throw CommandError("--segment/--segment-index: only with --format csv");
  if (!std::filesystem::exists(o.db)) throw CommandError("--db " + o.db + ": no database there");
  storage::RunStore store(o.db);
  const auto run = store.get_run(o.run);
  if (!run) throw CommandError(fmt::format("--run {}: no such run in {}", o.run, o.db));
  storage::SampleReader reader(o.db);

  auto write = [&](std::ostream& out) {
    if (o.format == "json") {
      out << web::run_export_json(store, reader, *run).dump(1) << '\n';
    } else if (o.format == "html") {
      out << web::run_report_html(store, reader, *run);
    } else {
      write_csv(out, reader, *run, pick_segment(store.segments(run->id), o));
    }
  };
  if (o.format == "bundle") return write_bundle(o, store, reader, *run);
  if (o.format == "hdf5") return write_hdf5(o, store, reader, *run);
  if (o.out == "-") {
    write(std::cout);
    std::cout.flush();
    return std::cout ? 0 : 1;
  }
  const std::filesystem::path target(o.out);
  if (std::filesystem::is_directory(target)) throw CommandError("--out " + o.out + ": is a directory");
  const std::filesystem::path tmp = target.string() + ".part";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw CommandError("--out " + o.out + ": cannot create the file");
    try {
      write(f);
    } catch (...) {
      f.close();
      std::filesystem::remove(tmp);
      throw;
    }
    f.flush();
    if (!f) {
      f.close();
      std::filesystem::remove(tmp);
      throw CommandError("--out " + o.out + ": write failed");
    }
  }
  std::filesystem::rename(tmp, target);
  std::cerr << fmt::format("run {} exported as {} to {}\n", run->id, o.format, o.out);
  return 0;
}

FOGRIG_COMMAND(
    "export",
    "Write a stored run (json), the samples of one segment (csv), its report (html), all (bundle) or "
    "the whole run with every sample (hdf5)",
    [](CLI::App& sub) -> CommandAction {
      auto o = std::make_shared<ExportOptions>();
      sub.add_option("--run", o->run, "run id")->required()->check(CLI::PositiveNumber);
      sub.add_option("--db", o->db, "database file")->capture_default_str();
      sub.add_option(
             "--format", o->format,
             "json (the run record), csv (samples of a segment), html (the report), bundle (a directory) or "
             "hdf5 (the whole run, every sample)")
          ->required();
      sub.add_option("--out", o->out, "output file (- = stdout)")->required();
      auto* seg = sub.add_option("--segment", o->segment, "csv: the segment's label");
      sub.add_option("--segment-index", o->segment_index, "csv: the segment's position (0-based)")
          ->check(CLI::NonNegativeNumber)
          ->excludes(seg);
      return [o] { return run_export(*o); };
    });

}  // namespace
}  // namespace fogrig::app
