// fogrig replay --input CAPTURE (--out FILE.csv | --db PATH) [--unit auto|space|launch-vehicle]
//
// Replays a raw byte capture (as `fogrig sim --record` writes it) through the frame decoder and
// the acquisition, into a CSV (daq/sample_csv.hpp) or into a new run of a database (procedure
// "replay", stream 0, status completed). Prints the decoder summary as the last stdout line.
// The unit type is detected by its sync (--unit auto, the default) or fixed; the CSV columns
// and the stored stream layout (daq::stream_layout_json) follow it.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>

#include "app/commands/registry.hpp"
#include "daq/capture_replay.hpp"
#include "daq/fog_frame.hpp"
#include "daq/sample_csv.hpp"
#include "daq/unit_driver.hpp"
#include "storage/database_lock.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"

namespace fogrig::app {
namespace {

struct ReplayOptions {
  std::string input;
  std::string out;
  std::string db;
  std::string unit = "auto";
};

std::optional<daq::UnitType> unit_option(const std::string& name) {
  if (name == "auto") return std::nullopt;
  if (auto u = daq::unit_type_from_name(name)) return u;
  throw CommandError("--unit: \"" + name + "\" is not one of auto, space, launch-vehicle");
}

// The storage writer behind the daq sink interface: stream 0 is opened with the layout of the
// unit type found on the line (before its first sample).
class WriterSink : public daq::SampleSink {
 public:
  WriterSink(storage::SampleWriter& w, std::int64_t run) : writer_(w), run_(run) {}
  void on_unit(daq::UnitType unit) override {
    if (opened_)
      throw std::runtime_error(std::string("replay: the capture changes to ") + daq::to_string(unit) +
                               " frames; a stream holds one unit type");
    writer_.open_stream(run_, 0, storage::StreamLayout::from_json(daq::stream_layout_json(unit)));
    opened_ = true;
  }
  void on_sample(const core::RawSample& s) override { writer_.push(run_, 0, s); }
  bool opened() const { return opened_; }

 private:
  storage::SampleWriter& writer_;
  std::int64_t run_;
  bool opened_ = false;
};

std::ifstream open_capture(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CommandError("cannot read --input " + path);
  return in;
}

int replay_to_csv(const ReplayOptions& o) {
  auto in = open_capture(o.input);
  std::ofstream csv(o.out, std::ios::binary | std::ios::trunc);
  if (!csv) throw CommandError("cannot create --out " + o.out);
  const auto unit = unit_option(o.unit);
  daq::CsvSampleSink sink(csv, unit);
  const auto r = daq::replay_capture(in, sink, 65536, {.unit = unit});
  sink.finish();
  csv.flush();
  if (!csv) throw CommandError("write failed on --out " + o.out);
  std::cout << daq::summary_json(r.decoder) << std::endl;
  return 0;
}

int replay_to_db(const ReplayOptions& o) {
  auto in = open_capture(o.input);
  std::unique_ptr<storage::DatabaseLock> lock;
  try {
    lock = std::make_unique<storage::DatabaseLock>(o.db, "fogrig replay");
  } catch (const storage::DatabaseBusyError& e) {
    throw CommandError(e.what());
  }
  std::int64_t run = 0;
  {
    storage::RunStore store(o.db);
    run = store.create_run("replay", {{"input", std::filesystem::absolute(o.input).string()}},
                           nlohmann::json::object(), nlohmann::json::object(), nullptr, "replay");
    store.set_status(run, storage::RunStatus::running);
  }
  daq::ReplayResult r;
  try {
    const auto unit = unit_option(o.unit);
    storage::SampleWriter writer(o.db);
    WriterSink sink(writer, run);
    r = daq::replay_capture(in, sink, 65536, {.unit = unit});
    if (!sink.opened()) sink.on_unit(unit.value_or(daq::UnitType::space));  // no frame: an empty stream
    writer.flush();
  } catch (const std::exception& e) {
    storage::RunStore(o.db).set_status(run, storage::RunStatus::failed, e.what());
    throw;
  }
  storage::RunStore store(o.db);
  store.add_event(run, "info", "daq", "replayed " + o.input,
                  nlohmann::json::parse(daq::summary_json(r.decoder)));
  store.set_status(run, storage::RunStatus::completed);
  std::cout << "run " << run << " stored in " << o.db << "\n";
  std::cout << daq::summary_json(r.decoder) << std::endl;
  return 0;
}

FOGRIG_COMMAND("replay", "Replay a recorded serial capture through the decoder into a CSV or a database",
               [](CLI::App& sub) -> CommandAction {
                 auto o = std::make_shared<ReplayOptions>();
                 sub.add_option("--input", o->input, "raw byte capture (fogrig sim --record)")->required();
                 auto* out = sub.add_option("--out", o->out, "CSV file to write");
                 auto* db = sub.add_option("--db", o->db, "database to store the replay in as a new run");
                 out->excludes(db);
                 sub.add_option("--unit", o->unit, "unit type: auto (by sync), space, launch-vehicle")
                     ->capture_default_str();
                 return [o] {
                   if (o->out.empty() && o->db.empty())
                     throw CommandError("give --out FILE.csv or --db PATH");
                   return o->out.empty() ? replay_to_db(*o) : replay_to_csv(*o);
                 };
               });

}  // namespace
}  // namespace fogrig::app
