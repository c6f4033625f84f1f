#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <utility>

#include "storage/column_assembler.hpp"
#include "storage/database.hpp"
#include "storage/decimation.hpp"
#include "storage/sample_codec.hpp"
#include "storage/sample_store.hpp"
#include "storage/schema.hpp"

namespace fogrig::storage {

struct SummaryCache::Impl {
  struct Chunk {
    std::int64_t id, first, last, count;
    std::size_t offset, size;  // of its summary in Stream::bytes
  };
  struct Stream {
    std::mutex mu;              // held while it is refreshed or walked
    std::vector<Chunk> chunks;  // by first_index
    std::vector<std::uint8_t> bytes;
    std::int64_t samples = 0;
  };
  using Key = std::pair<std::int64_t, int>;  // run, stream

  explicit Impl(std::size_t max) : max_chunks(max) {}

  std::shared_ptr<Stream> get(Key key) {
    std::lock_guard lk(mu);
    auto& slot = streams[key];
    if (!slot.stream) slot.stream = std::make_shared<Stream>();
    slot.used = ++tick;
    return slot.stream;
  }

  // `added` summaries were appended to a stream: count them and drop the least recently used
  // other streams while over the bound (a dropped stream in use lives on with its reader).
  void grew(Key key, std::size_t added) {
    std::lock_guard lk(mu);
    auto it = streams.find(key);
    if (it == streams.end()) return;
    it->second.chunks += added;
    total += added;
    while (total > max_chunks && streams.size() > 1) {
      auto lru = streams.end();
      for (auto s = streams.begin(); s != streams.end(); ++s)
        if (s->first != key && (lru == streams.end() || s->second.used < lru->second.used)) lru = s;
      if (lru == streams.end()) break;
      total -= lru->second.chunks;
      streams.erase(lru);
    }
  }

  struct Slot {
    std::shared_ptr<Stream> stream;
    std::size_t chunks = 0;
    std::uint64_t used = 0;
  };
  const std::size_t max_chunks;
  mutable std::mutex mu;
  std::map<Key, Slot> streams;
  std::size_t total = 0;
  std::uint64_t tick = 0;
};

SummaryCache::SummaryCache(std::size_t max_chunks) : impl_(std::make_unique<Impl>(max_chunks)) {}
SummaryCache::~SummaryCache() = default;
std::size_t SummaryCache::chunks() const {
  std::lock_guard lk(impl_->mu);
  return impl_->total;
}

// The chunks overlapping [?3, ?4] of run ?1, stream ?2 start at or after the last chunk that
// starts at or before ?3 (chunks do not overlap and come in index order): a lower bound on
// first_index, so the index seek starts there instead of at the stream's first chunk (a read
// of a segment late in an 18 h run scanned ~50 000 index entries before).
const std::string kOverlapping =
    "run_id = ?1 AND stream = ?2 AND first_index <= ?4 AND last_index >= ?3 AND first_index >= "
    "coalesce((SELECT max(first_index) FROM sample_chunks WHERE run_id = ?1 AND stream = ?2 AND first_index "
    "<= ?3), "
    "?3)";

struct SampleReader::Impl {
  Impl(const std::string& path, std::shared_ptr<SummaryCache> c) : db(path), cache(std::move(c)) {
    migrate(db);
    // Pages come through SQLite's page cache (32 MiB), not a memory map: a map keeps every page a
    // long read touched resident until the reader closes (77 MB of the peak of an 18 h run's
    // ground calibration), and decimation was no faster with one (bench/storage_bench).
    db.exec("PRAGMA mmap_size=0; PRAGMA cache_size=-32768");
    layout_of = db.prepare("SELECT layout FROM streams WHERE run_id = ? AND stream = ?");
    overlapping_data =
        db.prepare("SELECT data FROM sample_chunks WHERE " + kOverlapping + " ORDER BY first_index");
    overlapping_summaries =
        db.prepare("SELECT id, first_index, last_index, count, summary FROM sample_chunks WHERE " +
                   kOverlapping + " ORDER BY first_index");
    data_of = db.prepare("SELECT data FROM sample_chunks WHERE id = ?");
    overlapping_count = db.prepare("SELECT coalesce(sum(count), 0) FROM sample_chunks WHERE " + kOverlapping);
    overlapping_chunks = db.prepare("SELECT first_index, last_index, count, data FROM sample_chunks WHERE " +
                                    kOverlapping + " ORDER BY first_index");
    first_of = db.prepare(
        "SELECT first_index FROM sample_chunks WHERE run_id = ? AND stream = ? ORDER BY first_index LIMIT 1");
    last_of = db.prepare(
        "SELECT last_index FROM sample_chunks WHERE run_id = ? AND stream = ? ORDER BY first_index DESC "
        "LIMIT 1");
    summaries_after = db.prepare(
        "SELECT id, first_index, last_index, count, summary FROM sample_chunks "
        "WHERE run_id = ?1 AND stream = ?2 AND first_index > ?3 ORDER BY first_index");
  }

  // The cached summaries of a stream, brought up to date (its mutex held by the caller).
  void refresh(SummaryCache::Impl::Key key, SummaryCache::Impl::Stream& s) {
    Statement& st = *summaries_after;
    st.bind(1, key.first).bind(2, key.second);
    st.bind(3, s.chunks.empty() ? std::numeric_limits<std::int64_t>::min() : s.chunks.back().first);
    std::size_t added = 0;
    try {
      while (st.step()) {
        const auto blob = st.column_blob(4);
        s.chunks.push_back({st.column_int64(0), st.column_int64(1), st.column_int64(2), st.column_int64(3),
                            s.bytes.size(), blob.size()});
        s.bytes.insert(s.bytes.end(), blob.begin(), blob.end());
        s.samples += s.chunks.back().count;
        ++added;
      }
    } catch (...) {
      st.reset();
      throw;
    }
    st.reset();
    if (added > 0) cache->impl_->grew(key, added);
  }

  std::optional<StreamLayout> layout(std::int64_t run, int stream) {
    Statement& st = *layout_of;
    st.bind(1, run).bind(2, stream);
    std::optional<StreamLayout> l;
    if (st.step()) l = StreamLayout::from_json(nlohmann::json::parse(st.column_text(0)));
    st.reset();
    return l;
  }

  std::optional<std::int64_t> one_index(Statement& st, std::int64_t run, int stream) {
    st.bind(1, run).bind(2, stream);
    std::optional<std::int64_t> v;
    if (st.step()) v = st.column_int64(0);
    st.reset();
    return v;
  }

  mutable std::mutex mu;
  Database db;
  std::shared_ptr<SummaryCache> cache;
  std::optional<Statement> layout_of, overlapping_data, overlapping_count, overlapping_chunks,
      overlapping_summaries, data_of, first_of, last_of, summaries_after;
};

SampleReader::SampleReader(const std::string& db_path, std::shared_ptr<SummaryCache> cache)
    : impl_(std::make_unique<Impl>(db_path, std::move(cache))) {}
SampleReader::~SampleReader() = default;

std::vector<StreamInfo> SampleReader::streams(std::int64_t run) const {
  std::lock_guard lk(impl_->mu);
  auto st = impl_->db.prepare(
      "SELECT s.stream, s.layout, (SELECT coalesce(sum(count), 0) FROM sample_chunks c WHERE c.run_id = "
      "s.run_id "
      "AND c.stream = s.stream) FROM streams s WHERE s.run_id = ? ORDER BY s.stream");
  st.bind(1, run);
  std::vector<StreamInfo> out;
  while (st.step()) {
    StreamInfo info;
    info.stream = st.column_int(0);
    info.layout = StreamLayout::from_json(nlohmann::json::parse(st.column_text(1)));
    info.samples = st.column_int64(2);
    out.push_back(std::move(info));
  }
  for (auto& info : out) {
    if (auto f = impl_->one_index(*impl_->first_of, run, info.stream)) info.first_index = *f;
    if (auto l = impl_->one_index(*impl_->last_of, run, info.stream)) info.last_index = *l;
  }
  return out;
}

std::optional<StreamInfo> SampleReader::stream(std::int64_t run, int stream) const {
  std::lock_guard lk(impl_->mu);
  auto& m = *impl_;
  auto layout = m.layout(run, stream);
  if (!layout) return std::nullopt;
  StreamInfo info;
  info.stream = stream;
  info.layout = std::move(*layout);
  if (m.cache) {
    const SummaryCache::Impl::Key key{run, stream};
    const auto s = m.cache->impl_->get(key);
    std::lock_guard slk(s->mu);
    m.refresh(key, *s);
    info.samples = s->samples;
    if (!s->chunks.empty()) {
      info.first_index = s->chunks.front().first;
      info.last_index = s->chunks.back().last;
    }
    return info;
  }
  auto st = m.db.cached("SELECT coalesce(sum(count), 0) FROM sample_chunks WHERE run_id = ? AND stream = ?");
  (*st).bind(1, run).bind(2, stream);
  if ((*st).step()) info.samples = (*st).column_int64(0);
  if (auto f = m.one_index(*m.first_of, run, stream)) info.first_index = *f;
  if (auto l = m.one_index(*m.last_of, run, stream)) info.last_index = *l;
  return info;
}

std::vector<core::RawSample> SampleReader::read(std::int64_t run, int stream, std::int64_t from,
                                                std::int64_t to) const {
  std::lock_guard lk(impl_->mu);
  std::vector<core::RawSample> out;
  if (from > to) return out;
  Statement& st = *impl_->overlapping_data;
  st.bind(1, run).bind(2, stream).bind(3, from).bind(4, to);
  try {
    while (st.step()) decode_chunk(st.column_blob(0), out);
  } catch (...) {
    st.reset();
    throw;
  }
  st.reset();
  // Only the edge chunks can hold samples outside [from, to].
  const auto first = std::lower_bound(out.begin(), out.end(), from,
                                      [](const core::RawSample& s, std::int64_t i) { return s.index < i; });
  out.erase(out.begin(), first);
  const auto last = std::upper_bound(out.begin(), out.end(), to,
                                     [](std::int64_t i, const core::RawSample& s) { return i < s.index; });
  out.erase(last, out.end());
  return out;
}

SampleColumns SampleReader::read_columns(std::int64_t run, int stream, std::int64_t from, std::int64_t to,
                                         const ChannelSelection& channels, unsigned threads) const {
  std::lock_guard lk(impl_->mu);
  auto& m = *impl_;
  const auto layout = m.layout(run, stream);
  if (!layout) throw std::invalid_argument(fmt::format("run {} has no stream {}", run, stream));
  std::int64_t total = 0;
  if (from <= to) {
    Statement& c = *m.overlapping_count;
    c.bind(1, run).bind(2, stream).bind(3, from).bind(4, to);
    if (c.step()) total = c.column_int64(0);
    c.reset();
  }
  detail::ColumnAssembler out(*layout, channels, from, to, static_cast<std::size_t>(total), threads);
  if (total == 0) return out.finish();
  Statement& st = *m.overlapping_chunks;
  st.bind(1, run).bind(2, stream).bind(3, from).bind(4, to);
  try {
    while (st.step())
      out.add(st.column_int64(0), st.column_int64(1), static_cast<std::size_t>(st.column_int64(2)),
              st.column_blob(3));
  } catch (...) {
    st.reset();
    throw;
  }
  st.reset();
  return out.finish();
}

std::vector<DecimatedPoint> SampleReader::decimate(std::int64_t run, int stream, const std::string& channel,
                                                   std::int64_t from, std::int64_t to, int max_points) const {
  if (max_points < 1) throw std::invalid_argument(fmt::format("max_points {} must be >= 1", max_points));
  std::lock_guard lk(impl_->mu);
  auto& m = *impl_;
  const auto layout = m.layout(run, stream);
  if (!layout) throw std::invalid_argument(fmt::format("run {} has no stream {}", run, stream));
  const DecimationChannel ch = decimation_channel(*layout, channel);
  // With a cache: its summaries of the stream, up to date, held for the walk below.
  std::shared_ptr<SummaryCache::Impl::Stream> cached;
  std::unique_lock<std::mutex> cached_lock;
  std::optional<std::int64_t> first, last;
  if (m.cache) {
    const SummaryCache::Impl::Key key{run, stream};
    cached = m.cache->impl_->get(key);
    cached_lock = std::unique_lock(cached->mu);
    m.refresh(key, *cached);
    if (!cached->chunks.empty()) {
      first = cached->chunks.front().first;
      last = cached->chunks.back().last;
    }
  } else {
    first = m.one_index(*m.first_of, run, stream);
    last = m.one_index(*m.last_of, run, stream);
  }
  if (!first || !last) return {};
  from = std::max(from, *first);
  to = std::min(to, *last);
  if (from > to) return {};

  Decimator dec(ch, from, to, max_points);
  // One overlapping chunk: inside one bucket its summary is enough; across a bucket edge or the
  // range's ends its samples of this channel are decoded.
  auto visit = [&](std::int64_t id, std::int64_t c_first, std::int64_t c_last, std::int64_t count,
                   std::span<const std::uint8_t> summary) {
    if (dec.add_summary(c_first, c_last, count, summary)) return;
    Statement& data = *m.data_of;
    data.bind(1, id);
    try {
      if (data.step()) dec.add_data(data.column_blob(0));
    } catch (...) {
      data.reset();
      throw;
    }
    data.reset();
  };
  if (cached) {
    const auto& chunks = cached->chunks;
    // Chunks do not overlap and come in index order, so their last indices are sorted too.
    auto it = std::lower_bound(chunks.begin(), chunks.end(), from,
                               [](const SummaryCache::Impl::Chunk& c, std::int64_t v) { return c.last < v; });
    for (; it != chunks.end() && it->first <= to; ++it)
      visit(it->id, it->first, it->last, it->count,
            std::span<const std::uint8_t>(cached->bytes.data() + it->offset, it->size));
  } else {
    Statement& st = *m.overlapping_summaries;
    st.bind(1, run).bind(2, stream).bind(3, from).bind(4, to);
    try {
      while (st.step())
        visit(st.column_int64(0), st.column_int64(1), st.column_int64(2), st.column_int64(3),
              st.column_blob(4));
    } catch (...) {
      st.reset();
      throw;
    }
    st.reset();
  }
  return dec.finish();
}

}  // namespace fogrig::storage
