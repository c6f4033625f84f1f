// libFuzzer target for the FOG FrameDecoder (every unit type of the driver table: the space
// frame FE81FF5A and the launch-vehicle frame FE81FF5B). Properties checked on every input:
//  * byte accounting: bytes == frame_bytes + garbage_bytes + buffered(), buffered() < 44, and
//    frame_bytes == Σ the frame length of each returned frame's unit type + 28 per BIT reply
//    + 44 per identity reply;
//  * every BIT reply (FE81FF5C) and identity reply (FE81FF5D) re-encodes to itself, and an
//    identity reply's text fields are printable ASCII within their lengths;
//  * splitting the input at fuzzer-chosen points gives the same frames and counts as one feed;
//  * every frame returned re-encodes to a frame that decodes to itself (CRC good);
//  * counters never exceed what the input could produce.
// Run: fuzz_frame_decoder fuzz/corpus/fuzz_frame_decoder -max_total_time=60
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <span>
#include <vector>

#include "daq/frame_decoder.hpp"

using namespace fogrig::daq;

namespace {
void check(bool ok) {
  if (!ok) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  // The first byte seeds the split pattern; the rest is the stream.
  const std::uint8_t seed = data[0];
  const std::span<const std::uint8_t> stream(data + 1, size - 1);

  FrameDecoder whole;
  std::vector<BitReply> bits;
  whole.set_bit_callback([&bits](const BitReply& r) { bits.push_back(r); });
  std::vector<IdentityReply> ids;
  whole.set_identity_callback([&ids](const IdentityReply& r) { ids.push_back(r); });
  std::vector<FogFrame> a;
  whole.feed(stream, a);
  const DecoderStats& s = whole.stats();
  check(s.bytes == stream.size());
  check(s.bytes == s.frame_bytes + s.garbage_bytes + whole.buffered());
  check(whole.buffered() < kMaxFrameSize);
  check(s.frames == a.size());
  check(s.bit_replies == bits.size());
  for (const auto& r : bits) {
    const auto w = encode_bit_reply(r);
    BitReply again = parse_bit_reply(w);
    check(again == r);
  }
  check(s.identity_replies == ids.size());
  check(whole.last_identity().has_value() == !ids.empty());
  for (const auto& r : ids) {
    check(valid_identity_text(r.serial, kIdSerialLength));
    check(valid_identity_text(r.part_number, kIdPartNumberLength));
    check(valid_identity_text(r.hardware_revision, kIdHardwareRevisionLength));
    const auto w = encode_identity_reply(r);
    const auto again = parse_identity_reply(w);
    check(again && *again == r);
  }
  // BIT and identity replies count in frame_bytes.
  std::uint64_t frame_bytes = kBitFrameSize * s.bit_replies + kIdFrameSize * s.identity_replies;
  for (const auto& f : a) frame_bytes += unit_driver(f.unit).frame_size;
  check(frame_bytes == s.frame_bytes);
  check(s.status_faults <= s.frames);
  check(s.crc_errors <= s.bytes / 4);
  check(s.sync_losses <= s.frames);
  check(s.lost_samples <= s.frames * 65535u);

  FrameDecoder split;
  std::vector<FogFrame> b;
  std::size_t p = 0;
  std::size_t step = 1 + seed % 53;
  while (p < stream.size()) {
    const std::size_t n = std::min(step, stream.size() - p);
    split.feed(stream.subspan(p, n), b);
    p += n;
    step = (step * 31 + seed) % 97 + 1;
  }
  check(b == a);
  check(split.stats() == whole.stats());
  check(split.buffered() == whole.buffered());

  for (const auto& f : a) {
    const auto wire = encode_frame(f);
    FrameDecoder again;
    std::vector<FogFrame> one;
    again.feed(wire, one);
    check(one.size() == 1 && one[0] == f);
  }

  whole.reset_baseline();
  check(whole.buffered() == 0);
  check(whole.stats().bytes == whole.stats().frame_bytes + whole.stats().garbage_bytes);

  // A decoder configured for one unit type returns only frames of that type.
  FrameDecoder lv_only(DecoderOptions{.unit = UnitType::launch_vehicle});
  std::vector<FogFrame> c;
  lv_only.feed(stream, c);
  for (const auto& f : c) check(f.unit == UnitType::launch_vehicle);
  check(lv_only.stats().bytes ==
        lv_only.stats().frame_bytes + lv_only.stats().garbage_bytes + lv_only.buffered());
  return 0;
}
