// Lossless chunk codec for raw samples (pure: no I/O; thread-safe, each thread keeps its own
// zstd contexts).
//
// A chunk blob is: format byte (kChunkFormat), rate channel count, temperature channel count,
// sample count (varint), then one zstd frame (level 3 by default) holding the columns one after
// the other: index, counter, time_us, each rate, each temperature, each gyro status, unit status.
// Each column is delta-coded (index and counter as the step minus one, time as delta of delta,
// all modulo their wire width so counter and time-tag wraps cost nothing) and written as its
// first value, a mode byte and zigzag-varint residuals, or no residuals when they are all zero
// (a steady counter or status costs two bytes per chunk); a rate column takes whichever of "delta from the
// previous sample" and "offset from the chunk's first sample" is smaller, so both white noise and ramps code
// tightly. Only the first rate_channels rates/status bytes and temp_channels temperatures are stored; the
// other fields decode as zero. decode(encode(x)) == x for every input whose indices increase.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "core/raw_sample.hpp"

namespace fogrig::storage {

inline constexpr std::uint8_t kChunkFormat = 1;

// Encodes samples (any count >= 1; indices strictly increasing). Throws std::invalid_argument
// naming the problem for out-of-range channel counts, an empty chunk or non-increasing indices.
std::vector<std::uint8_t> encode_chunk(std::span<const core::RawSample> samples, int rate_channels,
                                       int temp_channels, int zstd_level = 3);

// Appends the decoded samples to out. Throws StorageError naming the problem on a corrupt blob.
void decode_chunk(std::span<const std::uint8_t> blob, std::vector<core::RawSample>& out);
std::vector<core::RawSample> decode_chunk(std::span<const std::uint8_t> blob);

// Decodes only the index column and one channel (rate channel `channel`, or temperature channel
// when temp is true), appending to index and value; cheaper than a full decode. Throws
// StorageError on a corrupt blob or a channel the chunk does not hold.
void decode_chunk_channel(std::span<const std::uint8_t> blob, bool temp, int channel,
                          std::vector<std::int64_t>& index, std::vector<std::int64_t>& value);

// The sample count a chunk's header states (cheap: no decompression). Throws StorageError on a
// corrupt header.
std::size_t chunk_sample_count(std::span<const std::uint8_t> blob);

// Where decode_chunk_columns writes: for each channel a destination of at least
// chunk_sample_count() values (nullptr = not wanted) and the factor applied to its counts. The
// temperatures are floats: count × temp_scale is computed in double and rounded once, which is
// exact for int16 counts and a power-of-two LSB (the units' 1/256 °C).
struct ColumnTargets {
  std::int64_t* index = nullptr;  // the sample indices (required)
  std::array<double*, core::kMaxRateChannels> rate{};
  std::array<double, core::kMaxRateChannels> rate_scale{};
  // Rate channels wanted as their raw counts (exclusive with rate[c] for one channel).
  std::array<std::int32_t*, core::kMaxRateChannels> rate_counts{};
  std::array<float*, core::kMaxTempChannels> temp{};
  double temp_scale = 1.0;
};

// Decodes the index column and the wanted channels of a chunk straight into the targets (value =
// count × scale), skipping the rest; returns the sample count. One pass, no per-sample
// allocation. Throws StorageError on a corrupt blob or a wanted channel the chunk does not hold.
std::size_t decode_chunk_columns(std::span<const std::uint8_t> blob, const ColumnTargets& out);

// Per-channel statistics of a chunk in raw counts; lets decimated reads skip decoding.
struct ChannelSummary {
  std::int64_t min = 0;
  std::int64_t max = 0;
  std::int64_t sum = 0;
};

struct ChunkSummary {
  std::vector<ChannelSummary> rate;  // one per stored rate channel
  std::vector<ChannelSummary> temp;  // one per stored temperature channel
};

ChunkSummary summarize_chunk(std::span<const core::RawSample> samples, int rate_channels, int temp_channels);
std::vector<std::uint8_t> encode_summary(const ChunkSummary& s);
// Throws StorageError on a corrupt summary.
ChunkSummary decode_summary(std::span<const std::uint8_t> blob);
// One channel of an encoded summary, without allocating. Throws StorageError when corrupt or
// when the summary lacks the channel.
ChannelSummary decode_summary_channel(std::span<const std::uint8_t> blob, bool temp, int channel);

}  // namespace fogrig::storage
