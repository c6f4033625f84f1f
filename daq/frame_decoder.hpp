// Byte-level framing of the FOG unit stream (architecture.md, "FOG unit frame").
//
// FrameDecoder is a pure state machine: feed() takes whatever bytes arrived (any split, one
// byte at a time included), appends every complete frame whose CRC checks, and counts what
// went wrong. It never does I/O and never throws on bad input. Not thread-safe: one decoder
// per link, used from that link's strand.
//
// Unit types (daq/unit_driver.hpp): the decoder accepts the frames of every unit type in the
// driver table (auto-detect by the sync's last byte: 5A space, 5B launch vehicle), or only those
// of one configured type (DecoderOptions::unit; the other syncs are then garbage). The frame
// length comes from the driver entry. A change of unit type on the line resets the counter
// baseline (no loss is counted across it).
//
// Counting rules (each counter is independent; one defect may touch several):
//  * bytes          — every byte fed.
//  * frames         — frames accepted (sync + CRC good), of any unit type.
//  * frame_bytes    — bytes of accepted frames (44 per space frame, 42 per LV frame).
//  * garbage_bytes  — bytes skipped while hunting: not part of an accepted frame. Invariant:
//                     bytes == frame_bytes + garbage_bytes + buffered().
//  * sync_losses    — times the decoder dropped from lock into hunting: after an accepted frame
//                     the next bytes are not the sync, or that frame candidate fails its CRC.
//                     Hunting at start-up (or after reset_baseline()) is not a sync loss.
//  * crc_errors     — sync-led 44-byte candidates rejected by the CRC (locked or hunting). After
//                     a CRC failure the scan restarts at the byte after the sync's first byte, so
//                     a real frame that starts inside the rejected candidate is still found.
//  * lost_samples   — sum over accepted frames of (counter − previous − 1) mod 2¹⁶; a frame
//                     rejected by its CRC therefore shows up as lost. No baseline before the
//                     first frame or after reset_baseline(). A repeated counter counts 65535.
//  * status_faults  — accepted frames whose gyro or unit status is not healthy().
//  * bit_replies    — BIT reply frames (sync FE 81 FF 5C, CRC good; docs/protocols/imu.md),
//                     accepted whatever the configured unit type. A BIT reply is not a sample
//                     (not in `frames`, no effect on the counter baseline) and not a sync loss:
//                     the decoder stays locked; its 28 bytes count in frame_bytes. It goes to
//                     the BIT callback (set_bit_callback) and is kept as last_bit().
//  * identity_replies — identity reply frames (sync FE 81 FF 5D, CRC good, text fields valid;
//                     the answer to `?ID`), handled exactly like a BIT reply: not a sample, no
//                     sync loss, 44 bytes in frame_bytes; to the identity callback and
//                     last_identity(). A damaged one (CRC) is a crc_error like any candidate.
//  * identity_rejected — identity frames whose CRC checks but whose text fields are not
//                     printable NUL-padded ASCII (daq/fog_frame.hpp): not handed on, their 44
//                     bytes counted as garbage, the lock unchanged.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "daq/fog_frame.hpp"
#include "daq/unit_driver.hpp"

namespace fogrig::daq {

struct DecoderStats {
  std::uint64_t bytes = 0;
  std::uint64_t frames = 0;
  std::uint64_t garbage_bytes = 0;
  std::uint64_t sync_losses = 0;
  std::uint64_t crc_errors = 0;
  std::uint64_t lost_samples = 0;
  std::uint64_t status_faults = 0;
  std::uint64_t frame_bytes = 0;
  std::uint64_t bit_replies = 0;
  std::uint64_t identity_replies = 0;
  std::uint64_t identity_rejected = 0;

  bool operator==(const DecoderStats&) const = default;
};

struct DecoderOptions {
  std::optional<UnitType> unit;  // nullopt: every unit type of the driver table (auto-detect)
};

class FrameDecoder {
 public:
  using FrameCallback = std::function<void(const FogFrame&)>;
  using BitCallback = std::function<void(const BitReply&)>;
  using IdentityCallback = std::function<void(const IdentityReply&)>;

  FrameDecoder() = default;
  explicit FrameDecoder(DecoderOptions options) : options_(options) {}

  // Decodes as much as possible; complete frames are appended to `out` in stream order.
  void feed(std::span<const std::uint8_t> bytes, std::vector<FogFrame>& out);
  // Same, calling `on_frame` for each frame (on the caller's thread, before feed returns).
  void feed(std::span<const std::uint8_t> bytes, const FrameCallback& on_frame);

  // For reconnects: forgets the previous counter (no loss is counted across the break), drops
  // a buffered partial frame (its bytes become garbage) and hunts without counting a sync loss.
  void reset_baseline();

  // Called for each BIT reply, on the feeding thread, in stream order with the frames.
  void set_bit_callback(BitCallback cb) { on_bit_ = std::move(cb); }
  const std::optional<BitReply>& last_bit() const { return last_bit_; }
  // Called for each identity reply, on the feeding thread, in stream order with the frames.
  void set_identity_callback(IdentityCallback cb) { on_identity_ = std::move(cb); }
  const std::optional<IdentityReply>& last_identity() const { return last_identity_; }

  const DecoderStats& stats() const { return stats_; }
  // Bytes held back waiting for the rest of a frame (< kMaxFrameSize).
  std::size_t buffered() const { return pending_.size(); }
  bool locked() const { return locked_; }
  // The unit type of the last accepted frame (nullopt before the first).
  std::optional<UnitType> unit() const { return have_unit_ ? std::optional<UnitType>(unit_) : std::nullopt; }

 private:
  template <typename Emit>
  void feed_impl(std::span<const std::uint8_t> bytes, Emit&& emit);
  template <typename Emit>
  std::size_t scan(std::span<const std::uint8_t> data, Emit& emit);
  void accept(const FogFrame& f, std::size_t size);
  // The driver of an accepted sync's type byte (the 4th sync byte), or nullptr.
  const UnitDriver* driver_for(std::uint8_t type_byte) const;

  DecoderOptions options_;
  DecoderStats stats_;
  std::vector<std::uint8_t> pending_;  // unresolved tail of the previous feed(s)
  std::vector<std::uint8_t> joined_;   // scratch: pending_ + new bytes
  bool locked_ = false;
  bool have_prev_ = false;
  std::uint16_t prev_counter_ = 0;
  bool have_unit_ = false;
  UnitType unit_ = UnitType::space;
  BitCallback on_bit_;
  std::optional<BitReply> last_bit_;
  IdentityCallback on_identity_;
  std::optional<IdentityReply> last_identity_;
};

}  // namespace fogrig::daq
