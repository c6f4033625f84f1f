#include "export/hdf5_export.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstddef>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>
#include <vector>

#include "export/hdf5_file.hpp"

namespace fogrig::exports {
namespace {

using nlohmann::json;

json run_record_json(const storage::RunRecord& r) {
  return {{"id", r.id},
          {"procedure", r.procedure},
          {"params", r.params},
          {"rig_config", r.rig_config},
          {"sim_config", r.sim_config},
          {"status", std::string(storage::to_string(r.status))},
          {"created_at", r.created_at},
          {"started_at", r.started_at},
          {"ended_at", r.ended_at},
          {"operator", r.operator_name},
          {"reason", r.reason},
          {"progress", r.progress}};
}

// The segments as a compound table (label, kind, stream, first_sample, last_sample inclusive
// (-1 while open), conditions as JSON).
void write_segments(hid_t file, const std::vector<storage::SegmentRecord>& segs) {
  struct Row {
    std::int64_t id;
    const char* label;
    const char* kind;
    std::int32_t stream;
    std::int64_t first_sample, last_sample;
    const char* conditions;
  };
  const h5::Handle str = h5::string_type();
  h5::Handle t(H5Tcreate(H5T_COMPOUND, sizeof(Row)), H5Tclose, "segment type");
  h5::check(H5Tinsert(t.get(), "id", HOFFSET(Row, id), H5T_NATIVE_INT64), "segment type");
  h5::check(H5Tinsert(t.get(), "label", HOFFSET(Row, label), str.get()), "segment type");
  h5::check(H5Tinsert(t.get(), "kind", HOFFSET(Row, kind), str.get()), "segment type");
  h5::check(H5Tinsert(t.get(), "stream", HOFFSET(Row, stream), H5T_NATIVE_INT32), "segment type");
  h5::check(H5Tinsert(t.get(), "first_sample", HOFFSET(Row, first_sample), H5T_NATIVE_INT64), "segment type");
  h5::check(H5Tinsert(t.get(), "last_sample", HOFFSET(Row, last_sample), H5T_NATIVE_INT64), "segment type");
  h5::check(H5Tinsert(t.get(), "conditions", HOFFSET(Row, conditions), str.get()), "segment type");
  std::vector<std::string> conditions;
  conditions.reserve(segs.size());
  for (const auto& s : segs) conditions.push_back(s.conditions.dump());
  std::vector<Row> rows;
  for (std::size_t i = 0; i < segs.size(); ++i)
    rows.push_back({segs[i].id, segs[i].label.c_str(), segs[i].kind.c_str(), segs[i].stream,
                    segs[i].first_sample, segs[i].last_sample, conditions[i].c_str()});
  const hsize_t n[1] = {rows.size()};
  h5::Handle space(H5Screate_simple(1, n, nullptr), H5Sclose, "segments space");
  const h5::Handle dcpl = h5::untimed_dataset_list();
  h5::Handle d(H5Dcreate2(file, "segments", t.get(), space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
               H5Dclose, "dataset segments");
  if (!rows.empty())
    h5::check(H5Dwrite(d.get(), t.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, rows.data()), "write segments");
}

// The events as a compound table (id, time, sample, level, source, message, data as JSON).
void write_events(hid_t file, const std::vector<storage::EventRecord>& events) {
  struct Row {
    std::int64_t id;
    const char* time;
    std::int64_t sample;
    const char *level, *source, *message, *data;
  };
  const h5::Handle str = h5::string_type();
  h5::Handle t(H5Tcreate(H5T_COMPOUND, sizeof(Row)), H5Tclose, "event type");
  h5::check(H5Tinsert(t.get(), "id", HOFFSET(Row, id), H5T_NATIVE_INT64), "event type");
  h5::check(H5Tinsert(t.get(), "time", HOFFSET(Row, time), str.get()), "event type");
  h5::check(H5Tinsert(t.get(), "sample", HOFFSET(Row, sample), H5T_NATIVE_INT64), "event type");
  h5::check(H5Tinsert(t.get(), "level", HOFFSET(Row, level), str.get()), "event type");
  h5::check(H5Tinsert(t.get(), "source", HOFFSET(Row, source), str.get()), "event type");
  h5::check(H5Tinsert(t.get(), "message", HOFFSET(Row, message), str.get()), "event type");
  h5::check(H5Tinsert(t.get(), "data", HOFFSET(Row, data), str.get()), "event type");
  std::vector<std::string> data;
  data.reserve(events.size());
  for (const auto& e : events) data.push_back(e.data.dump());
  std::vector<Row> rows;
  for (std::size_t i = 0; i < events.size(); ++i)
    rows.push_back({events[i].id, events[i].time.c_str(), events[i].sample, events[i].level.c_str(),
                    events[i].source.c_str(), events[i].message.c_str(), data[i].c_str()});
  const hsize_t n[1] = {rows.size()};
  h5::Handle space(H5Screate_simple(1, n, nullptr), H5Sclose, "events space");
  const h5::Handle dcpl = h5::untimed_dataset_list();
  h5::Handle d(H5Dcreate2(file, "events", t.get(), space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
               H5Dclose, "dataset events");
  if (!rows.empty())
    h5::check(H5Dwrite(d.get(), t.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, rows.data()), "write events");
}

// One stream: /streams/<n>/{index, counter, time_us, <channel>…, t<k>…, status_<channel>…, unit_status}.
std::int64_t write_stream(hid_t streams, const Hdf5RunSource& reader, std::int64_t run,
                          const storage::StreamInfo& info, const Hdf5ExportOptions& o) {
  const storage::StreamLayout& L = info.layout;
  h5::Handle g = h5::create_group(streams, std::to_string(info.stream));
  h5::attr_string(g.get(), "unit_type", L.unit_type);
  h5::attr_string(g.get(), "unit_name", L.unit_name);
  h5::attr_double(g.get(), "rate_hz", L.rate_hz);
  h5::attr_int(g.get(), "samples", info.samples);
  h5::attr_int(g.get(), "first_index", info.first_index);
  h5::attr_int(g.get(), "last_index", info.last_index);
  h5::attr_string(g.get(), "layout", L.to_json().dump());
  const auto n = static_cast<std::uint64_t>(info.samples);
  const std::uint64_t chunk = std::max<std::uint64_t>(1, o.chunk_samples);
  const int level = std::clamp(o.deflate_level, 0, 9);
  std::vector<std::unique_ptr<h5::Column>> cols;  // before the pool: it stops first on an error
  auto column = [&](const std::string& name, hid_t type, std::size_t size,
                    h5::ChunkPool& pool) -> h5::Column& {
    cols.push_back(std::make_unique<h5::Column>(g.get(), name, type, size, n, chunk, level, pool));
    return *cols.back();
  };
  std::optional<h5::ChunkPool> pool_slot;
  pool_slot.emplace(
      o.threads > 0 ? o.threads : std::clamp(static_cast<int>(std::thread::hardware_concurrency()), 1, 4),
      level);
  h5::ChunkPool& pool = *pool_slot;
  h5::Column& index = column("index", H5T_STD_I64LE, 8, pool);
  h5::attr_string(index.id(), "unit",
                  "sample (the stream's index: the unwrapped counter, 0 at the run's start)");
  h5::Column& counter = column("counter", H5T_STD_U16LE, 2, pool);
  h5::Column& time_us = column("time_us", H5T_STD_U32LE, 4, pool);
  h5::attr_string(time_us.id(), "unit", "us (the unit's time tag, wrapping at 2^32)");
  std::vector<h5::Column*> rate, status, temp;
  for (int c = 0; c < L.rate_channels; ++c) {
    const std::string name = L.rate_channel_name(c);
    rate.push_back(&column(name, H5T_STD_I32LE, 4, pool));
    const bool accel = L.unit_type == "lv6" && c >= 3;
    h5::attr_double(rate.back()->id(), "lsb", L.rate_lsb(c));
    h5::attr_string(rate.back()->id(), "unit", accel ? "m/s^2" : "rad/s");
    h5::attr_int(rate.back()->id(), "channel", c);
    status.push_back(&column("status_" + name, H5T_STD_U8LE, 1, pool));
  }
  for (int c = 0; c < L.temp_channels; ++c) {
    temp.push_back(&column("t" + std::to_string(c + 1), H5T_STD_I16LE, 2, pool));
    h5::attr_double(temp.back()->id(), "lsb", L.temp_lsb_c);
    h5::attr_string(temp.back()->id(), "unit", "degC");
  }
  h5::Column& unit_status = column("unit_status", H5T_STD_U16LE, 2, pool);

  std::vector<std::int64_t> idx;
  std::vector<std::uint16_t> cnt, ust;
  std::vector<std::uint32_t> tus;
  std::vector<std::vector<std::int32_t>> r(rate.size());
  std::vector<std::vector<std::uint8_t>> st(status.size());
  std::vector<std::vector<std::int16_t>> tc(temp.size());
  std::uint64_t at = 0;
  for (std::int64_t from = info.first_index; from <= info.last_index;
       from += static_cast<std::int64_t>(chunk)) {
    const auto samples = reader.read(run, info.stream, from,
                                     std::min(info.last_index, from + static_cast<std::int64_t>(chunk) - 1));
    const std::size_t m = samples.size();
    if (at + m > n)
      throw ExportError(
          fmt::format("run {} stream {}: more samples than the stream's count ({})", run, info.stream, n));
    idx.resize(m), cnt.resize(m), ust.resize(m), tus.resize(m);
    for (auto& v : r) v.resize(m);
    for (auto& v : st) v.resize(m);
    for (auto& v : tc) v.resize(m);
    for (std::size_t i = 0; i < m; ++i) {
      const core::RawSample& s = samples[i];
      idx[i] = s.index, cnt[i] = s.counter, tus[i] = s.time_us, ust[i] = s.unit_status;
      for (std::size_t c = 0; c < r.size(); ++c) r[c][i] = s.rate[c], st[c][i] = s.status[c];
      for (std::size_t c = 0; c < tc.size(); ++c) tc[c][i] = s.temp[c];
    }
    index.append(idx.data(), m);
    counter.append(cnt.data(), m);
    time_us.append(tus.data(), m);
    unit_status.append(ust.data(), m);
    for (std::size_t c = 0; c < r.size(); ++c) {
      rate[c]->append(r[c].data(), m);
      status[c]->append(st[c].data(), m);
    }
    for (std::size_t c = 0; c < tc.size(); ++c) temp[c]->append(tc[c].data(), m);
    at += m;
  }
  if (at != n)
    throw ExportError(
        fmt::format("run {} stream {}: read {} samples of the {} stored", run, info.stream, at, n));
  for (auto& c : cols) c->finish();
  pool.finish();
  pool_slot.reset();
  return info.samples;
}

// The rig's stores as a source.
class StoreSource final : public Hdf5RunSource {
 public:
  StoreSource(const storage::RunStore& store, const storage::SampleReader& reader)
      : store_(store), reader_(reader) {}
  std::optional<storage::RunRecord> run(std::int64_t id) const override { return store_.get_run(id); }
  std::vector<storage::StreamInfo> streams(std::int64_t run) const override { return reader_.streams(run); }
  std::vector<storage::ResultRecord> results(std::int64_t run) const override { return store_.results(run); }
  std::vector<storage::SegmentRecord> segments(std::int64_t run) const override {
    return store_.segments(run);
  }
  std::vector<storage::EventRecord> events(std::int64_t run, std::int64_t after_id,
                                           int limit) const override {
    return store_.events(run, after_id, limit);
  }
  std::vector<core::RawSample> read(std::int64_t run, int stream, std::int64_t from,
                                    std::int64_t to) const override {
    return reader_.read(run, stream, from, to);
  }

 private:
  const storage::RunStore& store_;
  const storage::SampleReader& reader_;
};

}  // namespace

Hdf5ExportStats write_run_hdf5(const storage::RunStore& store, const storage::SampleReader& reader,
                               std::int64_t run, const std::string& path, const Hdf5ExportOptions& options) {
  return write_run_hdf5(StoreSource(store, reader), run, path, options);
}

Hdf5ExportStats write_run_hdf5(const Hdf5RunSource& store, std::int64_t run, const std::string& path,
                               const Hdf5ExportOptions& options) {
  const Hdf5RunSource& reader = store;
  const auto record = store.run(run);
  if (!record) throw ExportError(fmt::format("run {}: no such run", run));
  const auto streams = reader.streams(run);
  std::int64_t total = 0;
  for (const auto& s : streams) total += s.samples;
  if (total == 0) throw ExportError(fmt::format("run {} has no stored samples to export", run));
  Hdf5ExportStats stats;
  try {
    h5::Handle file = h5::create_file(path);
    h5::attr_string(file.get(), "format", kHdf5Format);
    h5::attr_int(file.get(), "format_version", kHdf5FormatVersion);
    h5::attr_int(file.get(), "run_id", run);
    h5::attr_string(file.get(), "procedure", record->procedure);
    h5::attr_string(file.get(), "status", std::string(storage::to_string(record->status)));
    {
      h5::Handle g = h5::create_group(file.get(), "run");
      h5::string_dataset(g.get(), "record", run_record_json(*record).dump());
      h5::string_dataset(g.get(), "plan", record->plan.dump());
      json results = json::array();
      for (const auto& r : store.results(run))
        results.push_back({{"pipeline", r.pipeline},
                           {"stream", r.stream},
                           {"version", r.version},
                           {"created_at", r.created_at},
                           {"result", r.result}});
      h5::string_dataset(g.get(), "results", results.dump());
    }
    write_segments(file.get(), store.segments(run));
    std::vector<storage::EventRecord> events;
    for (std::int64_t after = 0;;) {
      auto page = store.events(run, after, 10000);
      if (page.empty()) break;
      after = page.back().id;
      events.insert(events.end(), std::make_move_iterator(page.begin()), std::make_move_iterator(page.end()));
    }
    write_events(file.get(), events);
    h5::Handle g = h5::create_group(file.get(), "streams");
    for (const auto& s : streams) {
      stats.samples += write_stream(g.get(), reader, run, s, options);
      ++stats.streams;
    }
    g.close("close /streams");
    file.close("close (flush) " + path);
  } catch (const h5::Hdf5Error& e) {
    throw ExportError(fmt::format("run {}: {} ({})", run, e.what(), path));
  }
  return stats;
}

}  // namespace fogrig::exports
