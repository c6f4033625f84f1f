#include "storage/sample_codec.hpp"

#include <fmt/format.h>
#include <zstd.h>

#include <algorithm>
#include <bit>
#include <memory>
#include <stdexcept>

#include "storage/run_store.hpp"  // StorageError

namespace fogrig::storage {
namespace {

using core::RawSample;

std::uint64_t zigzag(std::int64_t v) {
  return (static_cast<std::uint64_t>(v) << 1) ^ static_cast<std::uint64_t>(v >> 63);
}
std::int64_t unzigzag(std::uint64_t u) {
  return static_cast<std::int64_t>(u >> 1) ^ -static_cast<std::int64_t>(u & 1);
}

// Appends varints to a buffer reserved for the worst case (10 bytes a value): no per-byte checks.
class Writer {
 public:
  explicit Writer(std::size_t max_values) : buf_(buffer(max_values * 10 + 16)), p_(buf_.data()) {}
  void varint(std::uint64_t v) {
    while (v >= 0x80) {
      *p_++ = static_cast<std::uint8_t>(v | 0x80);
      v >>= 7;
    }
    *p_++ = static_cast<std::uint8_t>(v);
  }
  void signed_varint(std::int64_t v) { varint(zigzag(v)); }
  void byte(std::uint8_t b) { *p_++ = b; }
  const std::uint8_t* data() const { return buf_.data(); }
  std::size_t size() const { return static_cast<std::size_t>(p_ - buf_.data()); }

 private:
  // One scratch buffer per thread, grown as needed (never shrunk, never re-zeroed).
  static std::vector<std::uint8_t>& buffer(std::size_t n) {
    thread_local std::vector<std::uint8_t> b;
    if (b.size() < n) b.resize(n);
    return b;
  }
  std::vector<std::uint8_t>& buf_;
  std::uint8_t* p_;
};

void put_varint(std::vector<std::uint8_t>& out, std::uint64_t v) {
  while (v >= 0x80) {
    out.push_back(static_cast<std::uint8_t>(v | 0x80));
    v >>= 7;
  }
  out.push_back(static_cast<std::uint8_t>(v));
}
void put_signed(std::vector<std::uint8_t>& out, std::int64_t v) { put_varint(out, zigzag(v)); }

// A blob that does not decode: a StorageError of kind corrupt.
StorageError corrupt(const std::string& what) { return StorageError(what, StorageErrorKind::corrupt); }

int varint_size(std::uint64_t v) { return (std::bit_width(v | 1) + 6) / 7; }

class Reader {
 public:
  Reader(std::span<const std::uint8_t> data, const char* what) : data_(data), what_(what) {}
  [[gnu::always_inline]] std::uint64_t varint() {
    // Fast path, at least 10 bytes (the longest varint) left: no bounds check per byte. The
    // residuals of a gyro's noise are mostly 1–3 bytes.
    if (data_.size() - pos_ >= 10) {
      const std::uint8_t* p = data_.data() + pos_;
      std::uint64_t v = 0;
      for (int k = 0; k < 10; ++k) {
        const std::uint8_t b = p[k];
        v |= static_cast<std::uint64_t>(b & 0x7F) << (7 * k);
        if (!(b & 0x80)) {
          pos_ += static_cast<std::size_t>(k) + 1;
          return v;
        }
      }
      throw corrupt(fmt::format("corrupt {}: varint too long at byte {}", what_, pos_ + 10));
    }
    return varint_tail();
  }
  // The last bytes of a blob, each checked.
  [[gnu::noinline]] std::uint64_t varint_tail() {
    std::uint64_t v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (pos_ >= data_.size()) throw corrupt(fmt::format("corrupt {}: truncated at byte {}", what_, pos_));
      const std::uint8_t b = data_[pos_++];
      v |= static_cast<std::uint64_t>(b & 0x7F) << shift;
      if (!(b & 0x80)) return v;
    }
    throw corrupt(fmt::format("corrupt {}: varint too long at byte {}", what_, pos_));
  }
  std::int64_t signed_varint() { return unzigzag(varint()); }
  void skip_varints(std::size_t n) {
    while (n > 0) {
      if (pos_ >= data_.size()) throw corrupt(fmt::format("corrupt {}: truncated at byte {}", what_, pos_));
      if (!(data_[pos_++] & 0x80)) --n;
    }
  }
  std::uint8_t byte() {
    if (pos_ >= data_.size()) throw corrupt(fmt::format("corrupt {}: truncated at byte {}", what_, pos_));
    return data_[pos_++];
  }
  std::size_t pos() const { return pos_; }
  bool done() const { return pos_ == data_.size(); }

 private:
  std::span<const std::uint8_t> data_;
  std::size_t pos_ = 0;
  const char* what_;
};

struct CCtxDeleter {
  void operator()(ZSTD_CCtx* c) const { ZSTD_freeCCtx(c); }
};
struct DCtxDeleter {
  void operator()(ZSTD_DCtx* c) const { ZSTD_freeDCtx(c); }
};

ZSTD_CCtx* cctx() {
  thread_local std::unique_ptr<ZSTD_CCtx, CCtxDeleter> c(ZSTD_createCCtx());
  return c.get();
}
ZSTD_DCtx* dctx() {
  thread_local std::unique_ptr<ZSTD_DCtx, DCtxDeleter> c(ZSTD_createDCtx());
  return c.get();
}

void check_channels(int rate_channels, int temp_channels) {
  if (rate_channels < 0 || rate_channels > core::kMaxRateChannels) {
    throw std::invalid_argument(
        fmt::format("rate_channels {} out of range 0..{}", rate_channels, core::kMaxRateChannels));
  }
  if (temp_channels < 0 || temp_channels > core::kMaxTempChannels) {
    throw std::invalid_argument(
        fmt::format("temp_channels {} out of range 0..{}", temp_channels, core::kMaxTempChannels));
  }
}

// Every column is: first value, mode byte, then (unless the mode says they are all zero) one
// residual per further sample. A constant column (index step 1, counter +1, status) costs 2 bytes.
enum ColumnMode : std::uint8_t { kResiduals = 0, kAllZero = 1 };
enum RateMode : std::uint8_t { kDeltaPrevious = 0, kOffsetFirst = 1, kConstant = 2 };

template <class Residual>
void put_column(Writer& w, std::int64_t first, std::size_t n, Residual residual) {
  w.signed_varint(first);
  std::size_t i = 1;
  while (i < n && residual(i) == 0) ++i;
  if (i == n) {
    w.byte(kAllZero);
    return;
  }
  w.byte(kResiduals);
  for (i = 1; i < n; ++i) w.signed_varint(residual(i));
}

void encode_rate(std::span<const RawSample> s, int ch, Writer& out) {
  const auto c = static_cast<std::size_t>(ch);
  std::int64_t cost_prev = 0;
  std::int64_t cost_first = 0;
  bool constant = true;
  const std::int64_t first = s[0].rate[c];
  for (std::size_t i = 1; i < s.size(); ++i) {
    cost_prev += varint_size(zigzag(std::int64_t{s[i].rate[c]} - s[i - 1].rate[c]));
    cost_first += varint_size(zigzag(std::int64_t{s[i].rate[c]} - first));
    constant = constant && s[i].rate[c] == first;
  }
  out.signed_varint(first);
  if (constant) {
    out.byte(kConstant);
    return;
  }
  const RateMode mode = cost_first < cost_prev ? kOffsetFirst : kDeltaPrevious;
  out.byte(mode);
  for (std::size_t i = 1; i < s.size(); ++i) {
    const std::int64_t ref = mode == kOffsetFirst ? first : std::int64_t{s[i - 1].rate[c]};
    out.signed_varint(std::int64_t{s[i].rate[c]} - ref);
  }
}

// Reads a column written by put_column: returns the first value, fills res[1..n-1].
std::int64_t get_column(Reader& r, std::size_t n, std::vector<std::int64_t>& res) {
  const std::int64_t first = r.signed_varint();
  const std::uint8_t mode = r.byte();
  res.resize(n);
  if (mode == kAllZero) {
    std::fill(res.begin(), res.end(), 0);
  } else if (mode == kResiduals) {
    for (std::size_t i = 1; i < n; ++i) res[i] = r.signed_varint();
  } else {
    throw corrupt(fmt::format("corrupt sample chunk: column mode {}", mode));
  }
  return first;
}

void skip_column(Reader& r, std::size_t n) {
  r.signed_varint();
  const std::uint8_t mode = r.byte();
  if (mode == kResiduals) r.skip_varints(n - 1);
}

void skip_rate(Reader& r, std::size_t n) {
  r.signed_varint();
  if (r.byte() != kConstant) r.skip_varints(n - 1);
}

// Decodes a rate column written by encode_rate into out[0..n-1] (stride: one value per sample).
template <class Store>
void get_rate(Reader& r, std::size_t n, Store store) {
  const std::int64_t first = r.signed_varint();
  const std::uint8_t mode = r.byte();
  if (mode > kConstant) throw corrupt(fmt::format("corrupt sample chunk: rate mode {}", mode));
  store(0, first);
  // One loop per mode (the mode is the chunk's, not the sample's).
  if (mode == kConstant) {
    for (std::size_t i = 1; i < n; ++i) store(i, std::int64_t{static_cast<std::int32_t>(first)});
  } else if (mode == kOffsetFirst) {
    for (std::size_t i = 1; i < n; ++i)
      store(i, std::int64_t{static_cast<std::int32_t>(first + r.signed_varint())});
  } else {
    std::int64_t prev = first;
    for (std::size_t i = 1; i < n; ++i) {
      prev = static_cast<std::int32_t>(prev + r.signed_varint());
      store(i, prev);
    }
  }
}

}  // namespace

std::vector<std::uint8_t> encode_chunk(std::span<const RawSample> s, int rate_channels, int temp_channels,
                                       int zstd_level) {
  check_channels(rate_channels, temp_channels);
  if (s.empty()) throw std::invalid_argument("cannot encode an empty chunk");
  // Worst case: one varint per sample and column plus each column's first value and mode byte.
  Writer cols((s.size() + 2) *
              (4 + 2 * static_cast<std::size_t>(rate_channels) + static_cast<std::size_t>(temp_channels)));

  const std::size_t n = s.size();
  for (std::size_t i = 1; i < n; ++i) {
    if (s[i].index <= s[i - 1].index) {
      throw std::invalid_argument(
          fmt::format("sample indices must increase: {} follows {}", s[i].index, s[i - 1].index));
    }
  }
  put_column(cols, s[0].index, n, [&](std::size_t i) {
    return static_cast<std::int64_t>(static_cast<std::uint64_t>(s[i].index) -
                                     static_cast<std::uint64_t>(s[i - 1].index) - 1);
  });
  put_column(cols, s[0].counter, n, [&](std::size_t i) -> std::int64_t {
    return static_cast<std::int16_t>(static_cast<std::uint16_t>(s[i].counter - s[i - 1].counter - 1));
  });
  // Delta of delta, both modulo 2^32; the first delta is taken against 0.
  auto delta = [&](std::size_t i) -> std::int64_t {
    return i == 0 ? 0 : static_cast<std::int32_t>(s[i].time_us - s[i - 1].time_us);
  };
  put_column(cols, s[0].time_us, n, [&](std::size_t i) { return delta(i) - delta(i - 1); });
  for (int ch = 0; ch < rate_channels; ++ch) encode_rate(s, ch, cols);
  for (std::size_t ch = 0; ch < static_cast<std::size_t>(temp_channels); ++ch) {
    put_column(cols, s[0].temp[ch], n,
               [&](std::size_t i) { return std::int64_t{s[i].temp[ch]} - s[i - 1].temp[ch]; });
  }
  for (std::size_t ch = 0; ch < static_cast<std::size_t>(rate_channels); ++ch) {
    put_column(cols, s[0].status[ch], n,
               [&](std::size_t i) { return std::int64_t{s[i].status[ch]} - s[i - 1].status[ch]; });
  }
  put_column(cols, s[0].unit_status, n,
             [&](std::size_t i) { return std::int64_t{s[i].unit_status} - s[i - 1].unit_status; });

  std::vector<std::uint8_t> blob;
  blob.reserve(16 + ZSTD_compressBound(cols.size()));
  blob.push_back(kChunkFormat);
  blob.push_back(static_cast<std::uint8_t>(rate_channels));
  blob.push_back(static_cast<std::uint8_t>(temp_channels));
  put_varint(blob, s.size());
  const std::size_t head = blob.size();
  blob.resize(head + ZSTD_compressBound(cols.size()));
  const std::size_t packed =
      ZSTD_compressCCtx(cctx(), blob.data() + head, blob.size() - head, cols.data(), cols.size(), zstd_level);
  if (ZSTD_isError(packed)) throw StorageError(fmt::format("zstd compress: {}", ZSTD_getErrorName(packed)));
  blob.resize(head + packed);
  return blob;
}

namespace {

struct ChunkHeader {
  int rate_channels = 0;
  int temp_channels = 0;
  std::size_t count = 0;
};

// Parses the header and decompresses the columns into a thread-local buffer.
std::span<const std::uint8_t> open_chunk(std::span<const std::uint8_t> blob, ChunkHeader& h) {
  Reader head(blob, "sample chunk header");
  const std::uint8_t format = head.byte();
  if (format != kChunkFormat) throw corrupt(fmt::format("sample chunk has unknown format {}", format));
  h.rate_channels = head.byte();
  h.temp_channels = head.byte();
  if (h.rate_channels > core::kMaxRateChannels || h.temp_channels > core::kMaxTempChannels) {
    throw corrupt(fmt::format("corrupt sample chunk: {} rate / {} temperature channels", h.rate_channels,
                              h.temp_channels));
  }
  const std::uint64_t count = head.varint();
  if (count == 0 || count > (1u << 24)) throw corrupt(fmt::format("corrupt sample chunk: count {}", count));
  h.count = static_cast<std::size_t>(count);
  const auto frame = blob.subspan(head.pos());
  const unsigned long long raw_size = ZSTD_getFrameContentSize(frame.data(), frame.size());
  if (raw_size == ZSTD_CONTENTSIZE_ERROR || raw_size == ZSTD_CONTENTSIZE_UNKNOWN || raw_size > (1ull << 31)) {
    throw corrupt("corrupt sample chunk: bad zstd frame");
  }
  thread_local std::vector<std::uint8_t> cols;
  cols.resize(static_cast<std::size_t>(raw_size));
  const std::size_t n = ZSTD_decompressDCtx(dctx(), cols.data(), cols.size(), frame.data(), frame.size());
  if (ZSTD_isError(n) || n != raw_size) {
    throw corrupt(
        fmt::format("corrupt sample chunk: zstd {}", ZSTD_isError(n) ? ZSTD_getErrorName(n) : "size"));
  }
  return cols;
}

}  // namespace

void decode_chunk(std::span<const std::uint8_t> blob, std::vector<RawSample>& out) {
  ChunkHeader h;
  const auto cols = open_chunk(blob, h);
  const int rate_channels = h.rate_channels;
  const int temp_channels = h.temp_channels;
  const std::size_t count = h.count;
  const std::size_t base = out.size();
  const std::size_t cnt = count;
  out.resize(base + cnt);
  const std::span<RawSample> s(out.data() + base, cnt);
  Reader r(cols, "sample chunk columns");
  thread_local std::vector<std::int64_t> res;
  s[0].index = get_column(r, cnt, res);
  for (std::size_t i = 1; i < cnt; ++i) {
    s[i].index = static_cast<std::int64_t>(static_cast<std::uint64_t>(s[i - 1].index) + 1 +
                                           static_cast<std::uint64_t>(res[i]));
  }
  s[0].counter = static_cast<std::uint16_t>(get_column(r, cnt, res));
  for (std::size_t i = 1; i < cnt; ++i) {
    s[i].counter = static_cast<std::uint16_t>(s[i - 1].counter + 1 + static_cast<std::uint16_t>(res[i]));
  }
  s[0].time_us = static_cast<std::uint32_t>(get_column(r, cnt, res));
  std::int64_t prev_delta = 0;
  for (std::size_t i = 1; i < cnt; ++i) {
    const auto delta = static_cast<std::int32_t>(prev_delta + res[i]);
    s[i].time_us = s[i - 1].time_us + static_cast<std::uint32_t>(delta);
    prev_delta = delta;
  }
  for (std::size_t ch = 0; ch < static_cast<std::size_t>(rate_channels); ++ch) {
    get_rate(r, cnt, [&](std::size_t i, std::int64_t v) { s[i].rate[ch] = static_cast<std::int32_t>(v); });
  }
  for (std::size_t ch = 0; ch < static_cast<std::size_t>(temp_channels); ++ch) {
    std::int64_t v = get_column(r, cnt, res);
    s[0].temp[ch] = static_cast<std::int16_t>(v);
    for (std::size_t i = 1; i < cnt; ++i) s[i].temp[ch] = static_cast<std::int16_t>(v += res[i]);
  }
  for (std::size_t ch = 0; ch < static_cast<std::size_t>(rate_channels); ++ch) {
    std::int64_t v = get_column(r, cnt, res);
    s[0].status[ch] = static_cast<std::uint8_t>(v);
    for (std::size_t i = 1; i < cnt; ++i) s[i].status[ch] = static_cast<std::uint8_t>(v += res[i]);
  }
  std::int64_t v = get_column(r, cnt, res);
  s[0].unit_status = static_cast<std::uint16_t>(v);
  for (std::size_t i = 1; i < cnt; ++i) s[i].unit_status = static_cast<std::uint16_t>(v += res[i]);
  if (!r.done()) throw corrupt("corrupt sample chunk: trailing bytes");
}

void decode_chunk_channel(std::span<const std::uint8_t> blob, bool temp, int channel,
                          std::vector<std::int64_t>& index, std::vector<std::int64_t>& value) {
  ChunkHeader h;
  const auto cols = open_chunk(blob, h);
  if (channel < 0 || channel >= (temp ? h.temp_channels : h.rate_channels)) {
    throw StorageError(
        fmt::format("sample chunk has no {} channel {}", temp ? "temperature" : "rate", channel));
  }
  const std::size_t n = h.count;
  Reader r(cols, "sample chunk columns");
  thread_local std::vector<std::int64_t> res;
  const std::size_t i0 = index.size();
  index.resize(i0 + n);
  index[i0] = get_column(r, n, res);
  for (std::size_t i = 1; i < n; ++i) {
    index[i0 + i] = static_cast<std::int64_t>(static_cast<std::uint64_t>(index[i0 + i - 1]) + 1 +
                                              static_cast<std::uint64_t>(res[i]));
  }
  skip_column(r, n);  // counter
  skip_column(r, n);  // time
  const std::size_t v0 = value.size();
  value.resize(v0 + n);
  if (!temp) {
    for (int ch = 0; ch < channel; ++ch) skip_rate(r, n);
    get_rate(r, n, [&](std::size_t i, std::int64_t v) { value[v0 + i] = v; });
    return;
  }
  for (int ch = 0; ch < h.rate_channels; ++ch) skip_rate(r, n);
  for (int ch = 0; ch < channel; ++ch) skip_column(r, n);
  std::int64_t v = get_column(r, n, res);
  value[v0] = static_cast<std::int16_t>(v);
  for (std::size_t i = 1; i < n; ++i) value[v0 + i] = static_cast<std::int16_t>(v += res[i]);
}

std::size_t chunk_sample_count(std::span<const std::uint8_t> blob) {
  Reader head(blob, "sample chunk header");
  const std::uint8_t format = head.byte();
  if (format != kChunkFormat) throw corrupt(fmt::format("sample chunk has unknown format {}", format));
  head.byte();
  head.byte();
  const std::uint64_t count = head.varint();
  if (count == 0 || count > (1u << 24)) throw corrupt(fmt::format("corrupt sample chunk: count {}", count));
  return static_cast<std::size_t>(count);
}

std::size_t decode_chunk_columns(std::span<const std::uint8_t> blob, const ColumnTargets& out) {
  ChunkHeader h;
  const auto cols = open_chunk(blob, h);
  for (int ch = h.rate_channels; ch < core::kMaxRateChannels; ++ch)
    if (out.rate[static_cast<std::size_t>(ch)] != nullptr ||
        out.rate_counts[static_cast<std::size_t>(ch)] != nullptr)
      throw StorageError(fmt::format("sample chunk has no rate channel {}", ch));
  for (int ch = h.temp_channels; ch < core::kMaxTempChannels; ++ch)
    if (out.temp[static_cast<std::size_t>(ch)] != nullptr)
      throw StorageError(fmt::format("sample chunk has no temperature channel {}", ch));
  const std::size_t n = h.count;
  Reader r(cols, "sample chunk columns");
  thread_local std::vector<std::int64_t> res;
  std::int64_t* index = out.index;
  index[0] = get_column(r, n, res);
  for (std::size_t i = 1; i < n; ++i)
    index[i] = static_cast<std::int64_t>(static_cast<std::uint64_t>(index[i - 1]) + 1 +
                                         static_cast<std::uint64_t>(res[i]));
  skip_column(r, n);  // counter
  skip_column(r, n);  // time
  for (std::size_t ch = 0; ch < static_cast<std::size_t>(h.rate_channels); ++ch) {
    double* dst = out.rate[ch];
    if (std::int32_t* counts = out.rate_counts[ch]; counts != nullptr) {
      get_rate(r, n, [&](std::size_t i, std::int64_t v) { counts[i] = static_cast<std::int32_t>(v); });
      continue;
    }
    if (dst == nullptr) {
      skip_rate(r, n);
      continue;
    }
    const double scale = out.rate_scale[ch];
    get_rate(r, n, [&](std::size_t i, std::int64_t v) { dst[i] = static_cast<double>(v) * scale; });
  }
  // The temperature columns come last: none is parsed beyond the last one wanted.
  std::size_t temps = 0;
  for (std::size_t ch = 0; ch < static_cast<std::size_t>(h.temp_channels); ++ch)
    if (out.temp[ch] != nullptr) temps = ch + 1;
  for (std::size_t ch = 0; ch < temps; ++ch) {
    float* dst = out.temp[ch];
    if (dst == nullptr) {
      skip_column(r, n);
      continue;
    }
    const auto value = [&](std::int64_t c) {
      return static_cast<float>(static_cast<double>(static_cast<std::int16_t>(c)) * out.temp_scale);
    };
    std::int64_t v = get_column(r, n, res);
    dst[0] = value(v);
    for (std::size_t i = 1; i < n; ++i) dst[i] = value(v += res[i]);
  }
  return n;
}

std::vector<RawSample> decode_chunk(std::span<const std::uint8_t> blob) {
  std::vector<RawSample> out;
  decode_chunk(blob, out);
  return out;
}

ChunkSummary summarize_chunk(std::span<const RawSample> s, int rate_channels, int temp_channels) {
  check_channels(rate_channels, temp_channels);
  ChunkSummary sum;
  sum.rate.resize(static_cast<std::size_t>(rate_channels));
  sum.temp.resize(static_cast<std::size_t>(temp_channels));
  if (s.empty()) return sum;
  auto fill = [&](auto&& value, std::vector<ChannelSummary>& v) {
    for (std::size_t ch = 0; ch < v.size(); ++ch) {
      ChannelSummary c{value(s[0], ch), value(s[0], ch), 0};
      for (const auto& x : s) {
        const std::int64_t y = value(x, ch);
        c.min = std::min(c.min, y);
        c.max = std::max(c.max, y);
        c.sum += y;
      }
      v[ch] = c;
    }
  };
  fill([](const RawSample& x, std::size_t ch) { return std::int64_t{x.rate[ch]}; }, sum.rate);
  fill([](const RawSample& x, std::size_t ch) { return std::int64_t{x.temp[ch]}; }, sum.temp);
  return sum;
}

std::vector<std::uint8_t> encode_summary(const ChunkSummary& s) {
  std::vector<std::uint8_t> out;
  out.push_back(static_cast<std::uint8_t>(s.rate.size()));
  out.push_back(static_cast<std::uint8_t>(s.temp.size()));
  for (const auto* v : {&s.rate, &s.temp}) {
    for (const auto& c : *v) {
      put_signed(out, c.min);
      put_signed(out, c.max - c.min);
      put_signed(out, c.sum);
    }
  }
  return out;
}

ChunkSummary decode_summary(std::span<const std::uint8_t> blob) {
  Reader r(blob, "chunk summary");
  ChunkSummary s;
  const int nr = r.byte();
  const int nt = r.byte();
  if (nr > core::kMaxRateChannels || nt > core::kMaxTempChannels)
    throw corrupt("corrupt chunk summary: channels");
  s.rate.resize(static_cast<std::size_t>(nr));
  s.temp.resize(static_cast<std::size_t>(nt));
  for (auto* v : {&s.rate, &s.temp}) {
    for (auto& c : *v) {
      c.min = r.signed_varint();
      c.max = c.min + r.signed_varint();
      c.sum = r.signed_varint();
    }
  }
  if (!r.done()) throw corrupt("corrupt chunk summary: trailing bytes");
  return s;
}

ChannelSummary decode_summary_channel(std::span<const std::uint8_t> blob, bool temp, int channel) {
  Reader r(blob, "chunk summary");
  const int nr = r.byte();
  const int nt = r.byte();
  if (channel < 0 || channel >= (temp ? nt : nr)) {
    throw StorageError(
        fmt::format("chunk summary has no {} channel {}", temp ? "temperature" : "rate", channel));
  }
  r.skip_varints(3 * static_cast<std::size_t>(temp ? nr + channel : channel));
  ChannelSummary c;
  c.min = r.signed_varint();
  c.max = c.min + r.signed_varint();
  c.sum = r.signed_varint();
  return c;
}

}  // namespace fogrig::storage
