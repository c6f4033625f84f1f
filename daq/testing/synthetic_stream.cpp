#include "daq/testing/synthetic_stream.hpp"

#include <algorithm>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>

namespace fogrig::daq::testing {

namespace {

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : g_(seed) {}
  std::uint64_t next() { return g_(); }
  // Uniform in [0, n).
  std::uint64_t below(std::uint64_t n) { return next() % n; }
  bool chance(double p) { return p > 0.0 && static_cast<double>(next() >> 11) * 0x1.0p-53 < p; }

 private:
  std::mt19937_64 g_;
};

constexpr std::uint8_t kGyroFaults[] = {kGyroAdcSaturation, kGyroOverRange, kGyroLowOpticalPower,
                                        kGyroTempOutOfRange, kGyroStartUp};

// `replies`: (start, length) of every intact BIT or identity reply, ascending.
void add_expected(SyntheticStream& s, const std::vector<std::size_t>& good_starts,
                  const std::vector<std::pair<std::size_t, std::size_t>>& replies, std::size_t size) {
  DecoderStats& e = s.expected;
  e.bytes = s.bytes.size();
  e.frames = s.frames.size();
  e.bit_replies = s.bits.size();
  e.identity_replies = s.ids.size();
  e.frame_bytes = size * e.frames;
  for (const auto& r : replies) e.frame_bytes += r.second;
  e.garbage_bytes = e.bytes - e.frame_bytes;
  std::size_t b = 0;
  for (std::size_t i = 0; i + 1 < good_starts.size(); ++i) {
    std::size_t pos = good_starts[i] + size;
    while (b < replies.size() && replies[b].first < pos) ++b;
    while (b < replies.size() && replies[b].first == pos) pos += replies[b].second, ++b;
    if (good_starts[i + 1] != pos) ++e.sync_losses;
  }
  // Good items (frames of A and replies), by start, with their lengths.
  std::vector<std::pair<std::size_t, std::size_t>> items = replies;
  for (auto g : good_starts) items.emplace_back(g, size);
  std::sort(items.begin(), items.end());
  std::size_t next_good = 0;
  for (std::size_t p = 0; p + 4 <= s.bytes.size(); ++p) {
    while (next_good < items.size() && items[next_good].first + items[next_good].second <= p) ++next_good;
    const bool in_good = next_good < items.size() && items[next_good].first <= p;
    const auto at = s.bytes.begin() + static_cast<std::ptrdiff_t>(p);
    if (!in_good &&
        (std::equal(kFogSync.begin(), kFogSync.end(), at) || std::equal(kLvSync.begin(), kLvSync.end(), at) ||
         std::equal(kBitSync.begin(), kBitSync.end(), at) || std::equal(kIdSync.begin(), kIdSync.end(), at)))
      ++e.crc_errors;
  }
  for (std::size_t i = 0; i < s.frames.size(); ++i) {
    if (i > 0)
      e.lost_samples += static_cast<std::uint16_t>(s.frames[i].counter - s.frames[i - 1].counter - 1);
    if (!s.frames[i].healthy()) ++e.status_faults;
  }
}

}  // namespace

FogFrame make_healthy_frame(std::uint16_t counter, std::uint32_t time_us, std::int32_t rate_counts) {
  FogFrame f;
  f.counter = counter;
  f.time_us = time_us;
  for (int g = 0; g < kFogGyros; ++g) {
    f.rate[g] = rate_counts + g;
    f.temp[g] = static_cast<std::int16_t>(25 * 256 + g);
    f.gyro_status[g] = kGyroValid;
  }
  f.unit_status = kUnitAllValid;
  return f;
}

FogFrame make_healthy_lv_frame(std::uint16_t counter, std::uint32_t time_us, std::int32_t rate_counts) {
  FogFrame f;
  f.unit = UnitType::launch_vehicle;
  f.counter = counter;
  f.time_us = time_us;
  for (int g = 0; g < kLvGyros; ++g) f.rate[g] = rate_counts + g;
  f.rate[5] = accel_mps2_to_counts(9.80665);
  f.temp[0] = static_cast<std::int16_t>(25 * 256);
  f.unit_status = static_cast<std::uint16_t>((kLvUnitAllValid << 8) | kLvSensorsAllValid);
  f.gyro_status = lv_channel_status(kLvSensorsAllValid);
  return f;
}

SyntheticStream make_synthetic_stream(const SyntheticStreamOptions& o) {
  if (o.frames < 1) throw std::invalid_argument("synthetic stream: frames must be >= 1");
  if (o.max_garbage < 1) throw std::invalid_argument("synthetic stream: max_garbage must be >= 1");
  if (o.rate_span_counts < 0) throw std::invalid_argument("synthetic stream: rate_span_counts must be >= 0");
  Rng rng(o.seed);
  SyntheticStream s;
  std::vector<std::size_t> good_starts;
  std::vector<std::pair<std::size_t, std::size_t>> replies;
  for (int i = 0; i < o.frames; ++i) {
    const bool last = i + 1 == o.frames;  // always sent intact, so the stream ends on a frame
    const bool lv = o.unit == UnitType::launch_vehicle;
    FogFrame f;
    f.unit = o.unit;
    f.counter = static_cast<std::uint16_t>(o.first_counter + i);
    f.time_us = o.first_time_us + static_cast<std::uint32_t>(i) * o.period_us;
    const int channels = f.channels();
    for (int g = 0; g < channels; ++g) {  // draws interleaved rate, temperature (space captures unchanged)
      const auto span = static_cast<std::uint64_t>(o.rate_span_counts);
      f.rate[g] = static_cast<std::int32_t>(static_cast<std::int64_t>(o.rate_mean_counts) +
                                            static_cast<std::int64_t>(rng.below(2 * span + 1)) -
                                            static_cast<std::int64_t>(span));
      if (g < f.temps()) f.temp[g] = static_cast<std::int16_t>(20 * 256 + static_cast<int>(rng.below(2048)));
    }
    if (lv) {
      f.unit_status = static_cast<std::uint16_t>((kLvUnitAllValid << 8) | kLvSensorsAllValid);
    } else {
      for (int g = 0; g < kFogGyros; ++g) f.gyro_status[g] = kGyroValid;
      f.unit_status = kUnitAllValid;
    }
    if (rng.chance(o.fake_sync_prob))
      f.rate[rng.below(static_cast<std::uint64_t>(channels))] =
          static_cast<std::int32_t>(lv ? 0xFE81FF5Bu : 0xFE81FF5Au);
    if (rng.chance(o.fault_prob)) {
      if (lv) {
        // A sensor's valid bit cleared, or a command-link error.
        if (rng.below(2) == 0)
          f.unit_status = static_cast<std::uint16_t>(f.unit_status & ~(1u << rng.below(6)));
        else
          f.unit_status = static_cast<std::uint16_t>(f.unit_status | kLvUnitCommandLinkError << 8);
      } else if (rng.below(2) == 0) {
        f.gyro_status[rng.below(kFogGyros)] |= kGyroFaults[rng.below(std::size(kGyroFaults))];
      } else {
        f.unit_status = static_cast<std::uint16_t>(kUnitAllValid | kUnitCommandLinkError);
      }
    }
    if (lv) f.gyro_status = lv_channel_status(static_cast<std::uint8_t>(f.unit_status & 0xFF));
    if (rng.chance(o.garbage_prob)) {
      const auto n = 1 + rng.below(static_cast<std::uint64_t>(o.max_garbage));
      for (std::uint64_t k = 0; k < n; ++k) s.bytes.push_back(static_cast<std::uint8_t>(rng.next()));
    }
    if (!last && rng.chance(o.drop_prob)) continue;
    auto wire = encode_frame(f);
    const std::size_t size = wire.size();
    std::size_t send = size;
    bool damaged = false;
    if (!last && rng.chance(o.corrupt_payload_prob)) {
      wire[4 + rng.below(size - 4)] ^= static_cast<std::uint8_t>(1 + rng.below(255));
      damaged = true;
    }
    if (!last && rng.chance(o.corrupt_sync_prob)) {
      wire[rng.below(kFogSync.size())] ^= static_cast<std::uint8_t>(1 + rng.below(255));
      damaged = true;
    }
    if (!last && rng.chance(o.truncate_prob)) {
      send = 1 + rng.below(size - 1);
      damaged = true;
    }
    if (!damaged) {
      good_starts.push_back(s.bytes.size());
      s.frames.push_back(f);
    }
    s.bytes.insert(s.bytes.end(), wire.begin(), wire.begin() + static_cast<std::ptrdiff_t>(send));
    if (!last && rng.chance(o.bit_prob)) {
      BitReply r;
      r.unit = o.unit;
      r.failed = static_cast<std::uint16_t>(rng.below(4) == 0 ? 1u << rng.below(lv ? 6 : 4) : 0u);
      r.temp[0] = f.temp[0];
      r.firmware = 0x01020003;
      r.counter = static_cast<std::uint16_t>(s.bits.size() + 1);
      const auto bw = encode_bit_reply(r);
      replies.emplace_back(s.bytes.size(), kBitFrameSize);
      s.bits.push_back(r);
      s.bytes.insert(s.bytes.end(), bw.begin(), bw.end());
    }
    if (!last && rng.chance(o.id_prob)) {
      IdentityReply r;
      r.unit = o.unit;
      r.serial = "SN-" + std::to_string(100000 + rng.below(900000));
      r.part_number = lv ? "FOG-LV6-800" : "FOG-S4-200";
      r.hardware_revision = std::string(1, static_cast<char>('A' + rng.below(26)));
      r.firmware = 0x01020003;
      const auto iw = encode_identity_reply(r);
      replies.emplace_back(s.bytes.size(), kIdFrameSize);
      s.ids.push_back(r);
      s.bytes.insert(s.bytes.end(), iw.begin(), iw.end());
    }
  }
  add_expected(s, good_starts, replies, unit_driver(o.unit).frame_size);
  return s;
}

}  // namespace fogrig::daq::testing
