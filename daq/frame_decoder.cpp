#include "daq/frame_decoder.hpp"

#include <algorithm>
#include <cstring>

#include "daq/crc32.hpp"

namespace fogrig::daq {

namespace {
std::uint32_t get32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}
}  // namespace

void FrameDecoder::feed(std::span<const std::uint8_t> bytes, std::vector<FogFrame>& out) {
  feed_impl(bytes, [&out](const FogFrame& f) { out.push_back(f); });
}

void FrameDecoder::feed(std::span<const std::uint8_t> bytes, const FrameCallback& on_frame) {
  feed_impl(bytes, [&on_frame](const FogFrame& f) { on_frame(f); });
}

void FrameDecoder::reset_baseline() {
  stats_.garbage_bytes += pending_.size();
  pending_.clear();
  locked_ = false;
  have_prev_ = false;
}

template <typename Emit>
void FrameDecoder::feed_impl(std::span<const std::uint8_t> bytes, Emit&& emit) {
  stats_.bytes += bytes.size();
  if (pending_.empty()) {
    const std::size_t used = scan(bytes, emit);
    pending_.assign(bytes.begin() + static_cast<std::ptrdiff_t>(used), bytes.end());
    return;
  }
  // A partial frame is waiting: scan it joined with the new bytes (a copy, but the scan
  // itself — one CRC per frame — costs far more than the memcpy).
  joined_.clear();
  joined_.insert(joined_.end(), pending_.begin(), pending_.end());
  joined_.insert(joined_.end(), bytes.begin(), bytes.end());
  const std::size_t used = scan(joined_, emit);
  pending_.assign(joined_.begin() + static_cast<std::ptrdiff_t>(used), joined_.end());
}

// The driver entries by sync type byte, resolved once (the table is fixed).
const UnitDriver* const kSpaceDriver = &unit_driver(UnitType::space);
const UnitDriver* const kLvDriver = &unit_driver(UnitType::launch_vehicle);

const UnitDriver* FrameDecoder::driver_for(std::uint8_t type_byte) const {
  const UnitDriver* d = type_byte == kFogSync[3]  ? kSpaceDriver
                        : type_byte == kLvSync[3] ? kLvDriver
                                                  : nullptr;
  if (d != nullptr && options_.unit && *options_.unit != d->type) return nullptr;
  return d;
}

template <typename Emit>
std::size_t FrameDecoder::scan(std::span<const std::uint8_t> data, Emit& emit) {
  // Every sync of the table is FE 81 FF <type>; the prefix has no self-overlap with any sync.
  static constexpr std::uint8_t kPrefix[3] = {0xFE, 0x81, 0xFF};
  const std::uint8_t* d = data.data();
  const std::size_t n = data.size();
  std::size_t p = 0;
  while (p < n) {
    if (!locked_) {
      // Hunting: jump to the next possible sync start.
      const void* q = std::memchr(d + p, kPrefix[0], n - p);
      const std::size_t next = q ? static_cast<std::size_t>(static_cast<const std::uint8_t*>(q) - d) : n;
      stats_.garbage_bytes += next - p;
      p = next;
      if (p == n) break;
    }
    const std::size_t rem = n - p;
    const std::size_t m = std::min<std::size_t>(rem, 3);
    const bool prefix = std::memcmp(d + p, kPrefix, m) == 0;
    if (prefix && rem >= 4 && d[p + 3] == kBitSync[3]) {  // a BIT reply (any unit type)
      if (rem < kBitFrameSize) break;
      if (crc32_mpeg2(std::span<const std::uint8_t>(d + p, kBitFrameSize - 4)) ==
          get32(d + p + kBitFrameSize - 4)) {
        const BitReply r =
            parse_bit_reply(std::span<const std::uint8_t, kBitFrameSize>(d + p, kBitFrameSize));
        ++stats_.bit_replies;
        stats_.frame_bytes += kBitFrameSize;
        last_bit_ = r;
        p += kBitFrameSize;  // the lock (or hunt) state is unchanged: a BIT reply is no sync loss
        if (on_bit_) on_bit_(r);
        continue;
      }
      // A damaged BIT reply: a CRC error like any sync-led candidate.
      ++stats_.crc_errors;
      if (locked_) {
        ++stats_.sync_losses;
        locked_ = false;
      }
      ++stats_.garbage_bytes;
      ++p;
      continue;
    }
    if (prefix && rem >= 4 && d[p + 3] == kIdSync[3]) {  // an identity reply (any unit type)
      if (rem < kIdFrameSize) break;
      if (crc32_mpeg2(std::span<const std::uint8_t>(d + p, kIdFrameSize - 4)) ==
          get32(d + p + kIdFrameSize - 4)) {
        auto r = parse_identity_reply(std::span<const std::uint8_t, kIdFrameSize>(d + p, kIdFrameSize));
        p += kIdFrameSize;  // the lock (or hunt) state is unchanged, as for a BIT reply
        if (!r) {
          ++stats_.identity_rejected;
          stats_.garbage_bytes += kIdFrameSize;
          continue;
        }
        ++stats_.identity_replies;
        stats_.frame_bytes += kIdFrameSize;
        last_identity_ = *r;
        if (on_identity_) on_identity_(*r);
        continue;
      }
      ++stats_.crc_errors;
      if (locked_) {
        ++stats_.sync_losses;
        locked_ = false;
      }
      ++stats_.garbage_bytes;
      ++p;
      continue;
    }
    const UnitDriver* drv = rem >= 4 && prefix ? driver_for(d[p + 3]) : nullptr;
    if (!prefix || (rem >= 4 && drv == nullptr)) {
      if (locked_) {
        ++stats_.sync_losses;
        locked_ = false;
      }
      ++stats_.garbage_bytes;
      ++p;
      continue;
    }
    if (drv == nullptr || rem < drv->frame_size) break;  // wait for the rest of this candidate
    const std::size_t size = drv->frame_size;
    if (crc32_mpeg2(std::span<const std::uint8_t>(d + p, size - 4)) != get32(d + p + size - 4)) {
      ++stats_.crc_errors;
      if (locked_) {
        ++stats_.sync_losses;
        locked_ = false;
      }
      // Rescan from the next byte: the sync has no self-overlap, so this is the same as
      // rescanning after the sync, and a real frame inside the candidate is still found.
      ++stats_.garbage_bytes;
      ++p;
      continue;
    }
    // Direct calls (inlined) rather than the driver's parse pointer: this is the hot path.
    const FogFrame f =
        drv == kSpaceDriver
            ? parse_fog_frame(std::span<const std::uint8_t, kFogFrameSize>(d + p, kFogFrameSize))
            : parse_lv_frame(std::span<const std::uint8_t, kLvFrameSize>(d + p, kLvFrameSize));
    accept(f, size);
    locked_ = true;
    p += size;
    emit(f);
  }
  return p;
}

void FrameDecoder::accept(const FogFrame& f, std::size_t size) {
  ++stats_.frames;
  stats_.frame_bytes += size;
  if (have_unit_ && unit_ != f.unit) have_prev_ = false;  // another unit type: a new baseline
  have_unit_ = true;
  unit_ = f.unit;
  if (have_prev_) stats_.lost_samples += static_cast<std::uint16_t>(f.counter - prev_counter_ - 1);
  prev_counter_ = f.counter;
  have_prev_ = true;
  if (!f.healthy()) ++stats_.status_faults;
}

}  // namespace fogrig::daq
