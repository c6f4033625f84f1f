#include "storage/sample_digest.hpp"

#include <algorithm>
#include <limits>
#include <memory>
#include <stdexcept>

#include "core/sha256.hpp"

namespace fogrig::storage {
namespace {

template <typename T>
void put_le(std::string& out, T value) {
  using U = std::make_unsigned_t<T>;
  auto u = static_cast<U>(value);
  for (std::size_t i = 0; i < sizeof(T); ++i) {
    out.push_back(static_cast<char>(u & 0xFFu));
    if constexpr (sizeof(T) > 1) u = static_cast<U>(u >> 8);
  }
}

}  // namespace

void append_canonical_sample(std::string& out, const core::RawSample& s) {
  put_le<std::int64_t>(out, s.index);
  put_le<std::uint16_t>(out, s.counter);
  put_le<std::uint32_t>(out, s.time_us);
  for (const auto r : s.rate) put_le<std::int32_t>(out, r);
  for (const auto t : s.temp) put_le<std::int16_t>(out, t);
  for (const auto st : s.status) put_le<std::uint8_t>(out, st);
  put_le<std::uint16_t>(out, s.unit_status);
}

RunSamplesDigest run_samples_digest(const SampleReader& reader, std::int64_t run) {
  auto streams = reader.streams(run);
  std::sort(streams.begin(), streams.end(), [](const auto& a, const auto& b) { return a.stream < b.stream; });
  RunSamplesDigest out;
  core::Sha256 sha;
  sha.update("fogrig-samples-v1\n");
  std::string buf;
  constexpr std::int64_t kSlice = 100000;
  for (const auto& info : streams) {
    if (info.samples <= 0) continue;
    StreamDigestInfo d;
    d.stream = info.stream;
    d.unit_name = info.layout.unit_name;
    d.unit_type = info.layout.unit_type;
    d.first_index = info.first_index;
    d.last_index = info.last_index;
    const int temps = std::clamp(info.layout.temp_channels, 0, core::kMaxTempChannels);
    int lo = std::numeric_limits<int>::max(), hi = std::numeric_limits<int>::min();
    buf.clear();
    put_le<std::int32_t>(buf, info.stream);
    put_le<std::int64_t>(buf, info.samples);
    sha.update(buf);
    std::int64_t count = 0;
    for (std::int64_t from = info.first_index; from <= info.last_index; from += kSlice) {
      const auto samples = reader.read(run, info.stream, from, std::min(info.last_index, from + kSlice - 1));
      buf.clear();
      for (const auto& s : samples) {
        append_canonical_sample(buf, s);
        for (int c = 0; c < temps; ++c) {
          lo = std::min<int>(lo, s.temp[static_cast<std::size_t>(c)]);
          hi = std::max<int>(hi, s.temp[static_cast<std::size_t>(c)]);
        }
      }
      count += static_cast<std::int64_t>(samples.size());
      sha.update(buf);
    }
    // The header holds the stored count; a stream whose chunks disagree with it is not hashed.
    if (count != info.samples)
      throw std::runtime_error("sample digest: run " + std::to_string(run) + " stream " +
                               std::to_string(info.stream) + ": read " + std::to_string(count) +
                               " samples, the stream records " + std::to_string(info.samples));
    d.samples = count;
    if (temps > 0 && count > 0) {
      d.temp_min_c = lo * info.layout.temp_lsb_c;
      d.temp_max_c = hi * info.layout.temp_lsb_c;
    }
    out.samples += count;
    out.streams.push_back(std::move(d));
  }
  if (out.samples == 0)
    throw std::invalid_argument("run " + std::to_string(run) + ": no stored samples to digest");
  out.sha256 = sha.hex();
  return out;
}

}  // namespace fogrig::storage
