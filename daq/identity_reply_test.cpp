// The identity reply frame (FE 81 FF 5D, the answer to ?ID): codec and decoder.
#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

#include "daq/crc32.hpp"
#include "daq/frame_decoder.hpp"
#include "daq/testing/synthetic_stream.hpp"

namespace fogrig::daq {
namespace {

using testing::make_healthy_frame;
using testing::make_healthy_lv_frame;
using testing::make_synthetic_stream;
using testing::SyntheticStreamOptions;

using Bytes = std::vector<std::uint8_t>;

IdentityReply sample_identity() {
  IdentityReply r;
  r.unit = UnitType::launch_vehicle;
  r.serial = "SN-000000142";  // 12 characters: the whole field, no NUL
  r.part_number = "FOG-LV6-800";
  r.hardware_revision = "B02";
  r.firmware = 0x01020003;
  return r;
}

void append_bytes(Bytes& b, std::span<const std::uint8_t> w) { b.insert(b.end(), w.begin(), w.end()); }

// Re-computes the CRC of a 44-byte identity frame after an edit.
void fix_crc(Bytes& b, std::size_t at) {
  const std::uint32_t c = crc32_mpeg2(std::span<const std::uint8_t>(b.data() + at, kIdFrameSize - 4));
  for (int i = 0; i < 4; ++i)
    b[at + 40 + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(c >> (24 - 8 * i));
}

TEST(IdentityReply, RoundTripsEveryFieldWithTheDocumentedLayout) {
  const IdentityReply r = sample_identity();
  const auto w = encode_identity_reply(r);
  ASSERT_EQ(w.size(), 44u);
  EXPECT_EQ(w[0], 0xFE);
  EXPECT_EQ(w[3], 0x5D);
  EXPECT_EQ(w[4], 1);  // unit type
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(&w[6]), 12), r.serial);
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(&w[18]), 11), "FOG-LV6-800");
  EXPECT_EQ(w[29], 0);  // NUL padding
  EXPECT_EQ(std::string(reinterpret_cast<const char*>(&w[30]), 3), "B02");
  EXPECT_EQ(w[33], 0);
  EXPECT_EQ(w[34], 0x01);  // firmware big-endian
  EXPECT_EQ(w[37], 0x03);
  EXPECT_EQ(
      crc32_mpeg2(std::span<const std::uint8_t>(w.data(), 40)),
      (std::uint32_t{w[40]} << 24) | (std::uint32_t{w[41]} << 16) | (std::uint32_t{w[42]} << 8) | w[43]);
  const auto back = parse_identity_reply(w);
  ASSERT_TRUE(back);
  EXPECT_EQ(*back, r);
  EXPECT_EQ(back->firmware_string(), "1.2.3");
  EXPECT_EQ(back->describe(),
            "unit SN-000000142 (part FOG-LV6-800 rev B02, launch-vehicle unit, firmware 1.2.3)");
}

TEST(IdentityReply, EncodeRefusesTooLongOrNonPrintableFieldsNamingThem) {
  IdentityReply r = sample_identity();
  r.serial = "SN-0000001420";  // 13
  try {
    encode_identity_reply(r);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("serial"), std::string::npos) << e.what();
  }
  r = sample_identity();
  r.part_number = std::string("FOG\tX");
  EXPECT_THROW(encode_identity_reply(r), std::invalid_argument);
  r = sample_identity();
  r.hardware_revision = "REV-C";
  EXPECT_THROW(encode_identity_reply(r), std::invalid_argument);
}

TEST(IdentityReply, ParseRejectsNonPrintableBytesAndTextAfterTheNul) {
  auto w = encode_identity_reply(sample_identity());
  auto bad = w;
  bad[8] = 0x07;  // BEL inside the serial
  EXPECT_FALSE(parse_identity_reply(bad));
  bad = w;
  bad[29] = 'X';  // after the part number's NUL
  bad[28] = 0;
  EXPECT_FALSE(parse_identity_reply(bad));
  bad = w;
  bad[31] = 0xC3;  // not ASCII
  EXPECT_FALSE(parse_identity_reply(bad));
  IdentityReply empty;  // a unit that does not know its serial: valid, empty fields
  const auto e = parse_identity_reply(encode_identity_reply(empty));
  ASSERT_TRUE(e);
  EXPECT_TRUE(e->serial.empty());
}

TEST(IdentityReply, DecoderHandsItOnLikeABitReplyWithoutLosingLockOrSamples) {
  Bytes b;
  append_bytes(b, encode_fog_frame(make_healthy_frame(10, 0)));
  append_bytes(b, encode_identity_reply(sample_identity()));
  append_bytes(b, encode_fog_frame(make_healthy_frame(11, 5000)));
  FrameDecoder d;
  std::vector<IdentityReply> got;
  d.set_identity_callback([&](const IdentityReply& r) { got.push_back(r); });
  std::vector<FogFrame> frames;
  d.feed(b, frames);
  ASSERT_EQ(got.size(), 1u);
  EXPECT_EQ(got[0], sample_identity());
  ASSERT_TRUE(d.last_identity());
  EXPECT_EQ(*d.last_identity(), sample_identity());
  const auto& s = d.stats();
  EXPECT_EQ(s.frames, 2u);
  EXPECT_EQ(s.identity_replies, 1u);
  EXPECT_EQ(s.sync_losses, 0u);
  EXPECT_EQ(s.lost_samples, 0u);
  EXPECT_EQ(s.garbage_bytes, 0u);
  EXPECT_EQ(s.frame_bytes, 2 * kFogFrameSize + kIdFrameSize);
  EXPECT_TRUE(d.locked());
}

TEST(IdentityReply, AcceptedByADecoderConfiguredForOneUnitType) {
  Bytes b;
  append_bytes(b, encode_lv_frame(make_healthy_lv_frame(1, 0)));
  append_bytes(b, encode_identity_reply(sample_identity()));
  FrameDecoder d(DecoderOptions{.unit = UnitType::launch_vehicle});
  std::vector<FogFrame> frames;
  d.feed(b, frames);
  EXPECT_EQ(d.stats().identity_replies, 1u);
  EXPECT_EQ(frames.size(), 1u);
}

TEST(IdentityReply, DamagedOneIsACrcErrorAndAMalformedOneIsRejectedAsGarbage) {
  Bytes b;
  append_bytes(b, encode_fog_frame(make_healthy_frame(1, 0)));
  const std::size_t damaged_at = b.size();
  append_bytes(b, encode_identity_reply(sample_identity()));
  b[damaged_at + 10] ^= 0x20;  // payload byte: the CRC fails
  append_bytes(b, encode_fog_frame(make_healthy_frame(2, 5000)));
  const std::size_t malformed_at = b.size();
  append_bytes(b, encode_identity_reply(sample_identity()));
  b[malformed_at + 7] = 0x01;  // non-printable, CRC fixed: a well-formed frame with a bad field
  fix_crc(b, malformed_at);
  append_bytes(b, encode_fog_frame(make_healthy_frame(3, 10000)));
  FrameDecoder d;
  int calls = 0;
  d.set_identity_callback([&](const IdentityReply&) { ++calls; });
  std::vector<FogFrame> frames;
  d.feed(b, frames);
  const auto& s = d.stats();
  EXPECT_EQ(calls, 0);
  EXPECT_FALSE(d.last_identity());
  EXPECT_EQ(s.identity_replies, 0u);
  EXPECT_EQ(s.identity_rejected, 1u);
  EXPECT_EQ(s.crc_errors, 1u);
  EXPECT_EQ(s.sync_losses, 1u);  // the damaged reply broke the lock; the rejected one did not
  EXPECT_EQ(s.frames, 3u);
  EXPECT_EQ(s.lost_samples, 0u);
  EXPECT_EQ(s.garbage_bytes, 2 * kIdFrameSize);
  EXPECT_EQ(s.bytes, s.frame_bytes + s.garbage_bytes + d.buffered());
}

TEST(IdentityReply, TortureStreamOneByteAtATimeGivesTheDerivedCounts) {
  SyntheticStreamOptions o{.seed = 77, .frames = 3000};
  o.garbage_prob = 0.04;
  o.drop_prob = 0.02;
  o.corrupt_payload_prob = 0.03;
  o.corrupt_sync_prob = 0.02;
  o.truncate_prob = 0.02;
  o.fake_sync_prob = 0.1;
  o.bit_prob = 0.01;
  o.id_prob = 0.02;
  const auto s = make_synthetic_stream(o);
  ASSERT_GT(s.ids.size(), 30u);
  for (const bool bytewise : {false, true}) {
    FrameDecoder d;
    std::vector<IdentityReply> ids;
    d.set_identity_callback([&](const IdentityReply& r) { ids.push_back(r); });
    std::vector<FogFrame> frames;
    if (bytewise) {
      for (const auto byte : s.bytes) d.feed(std::span<const std::uint8_t>(&byte, 1), frames);
    } else {
      d.feed(s.bytes, frames);
    }
    EXPECT_EQ(d.stats(), s.expected) << (bytewise ? "bytewise" : "one feed");
    EXPECT_EQ(frames, s.frames);
    EXPECT_EQ(ids, s.ids);
  }
}

}  // namespace
}  // namespace fogrig::daq
