// The driver table and the launch-vehicle unit: frame codec, auto-detection of the unit type by
// its sync, the configured-type decoder, the LV CSV (exact round trip) and the acquisition's
// raw samples of LV frames.
#include "daq/unit_driver.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <sstream>
#include <vector>

#include "daq/acquisition.hpp"
#include "daq/crc32.hpp"
#include "daq/frame_decoder.hpp"
#include "daq/sample_csv.hpp"
#include "daq/testing/synthetic_stream.hpp"

namespace fogrig::daq {
namespace {

using testing::make_healthy_frame;
using testing::make_healthy_lv_frame;
using testing::make_synthetic_stream;
using testing::SyntheticStreamOptions;

using Bytes = std::vector<std::uint8_t>;

void append_unit_frame(Bytes& b, const FogFrame& f) {
  const auto w = encode_frame(f);
  b.insert(b.end(), w.begin(), w.end());
}

std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  return out;
}

TEST(UnitDriver, TableHasOneEntryPerUnitType) {
  const auto& t = unit_drivers();
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(&unit_driver(UnitType::space), &t[0]);
  EXPECT_EQ(t[0].frame_size, 44u);
  EXPECT_EQ(t[0].rate_hz, 200.0);
  EXPECT_EQ(t[0].channels.size(), 4u);
  EXPECT_EQ(t[1].type, UnitType::launch_vehicle);
  EXPECT_STREQ(t[1].name, "launch-vehicle");
  EXPECT_STREQ(t[1].storage_type, "lv6");
  EXPECT_EQ(t[1].sync, (std::array<std::uint8_t, 4>{0xFE, 0x81, 0xFF, 0x5B}));
  EXPECT_EQ(t[1].frame_size, 42u);
  EXPECT_EQ(t[1].rate_hz, 800.0);
  ASSERT_EQ(t[1].channels.size(), 6u);
  EXPECT_STREQ(t[1].channels[3].name, "a1");
  EXPECT_EQ(t[1].channels[3].kind, ChannelKind::acceleration);
  EXPECT_EQ(t[1].temps, 1);
  EXPECT_EQ(unit_type_from_name("launch-vehicle"), UnitType::launch_vehicle);
  EXPECT_EQ(unit_type_from_name("space"), UnitType::space);
  EXPECT_FALSE(unit_type_from_name("lv").has_value());
  const std::array<std::uint8_t, 4> s5b{0xFE, 0x81, 0xFF, 0x5B};
  EXPECT_EQ(driver_for_sync(s5b), &t[1]);
  EXPECT_EQ(csv_header(UnitType::launch_vehicle),
            "counter,time_us,g1_dps,g2_dps,g3_dps,a1_mps2,a2_mps2,a3_mps2,t1_c,status");
  EXPECT_EQ(csv_header(UnitType::space), kSampleCsvHeader);
}

TEST(UnitDriver, LvFrameLayoutAndRoundTrip) {
  FogFrame f;
  f.unit = UnitType::launch_vehicle;
  f.counter = 0xBEEF;
  f.time_us = 0xFFFFFFF0u;
  f.rate = {-2147483647 - 1, 2147483647, -1, 123456, -654321, accel_mps2_to_counts(9.80665)};
  f.temp[0] = -1234;
  f.unit_status =
      static_cast<std::uint16_t>((kLvUnitAllValid << 8) | 0x3B);  // sensor bit 2 clear: gyro 3 invalid
  f.gyro_status = lv_channel_status(0x3B);
  const auto w = encode_lv_frame(f);
  EXPECT_EQ(w[0], 0xFE);
  EXPECT_EQ(w[3], 0x5B);
  EXPECT_EQ(w[4], 0xBE);
  EXPECT_EQ(w[5], 0xEF);
  EXPECT_EQ(w[10], 0x80);  // gyro 1 = INT32_MIN, big-endian
  EXPECT_EQ(w[34], static_cast<std::uint8_t>(static_cast<std::uint16_t>(-1234) >> 8));
  EXPECT_EQ(w[36], 0x3B);
  EXPECT_EQ(w[37], kLvUnitAllValid);
  const std::uint32_t crc = crc32_mpeg2(std::span<const std::uint8_t>(w.data(), 38));
  EXPECT_EQ(w[38], crc >> 24);
  EXPECT_EQ(w[41], crc & 0xFF);

  FrameDecoder d;
  std::vector<FogFrame> out;
  d.feed(w, out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(out[0], f);
  EXPECT_EQ(out[0].gyro_status[2], 0);           // sensor bit 2 (gyro 3) clear: not valid
  EXPECT_EQ(out[0].gyro_status[3], kGyroValid);  // accel 1
  EXPECT_FALSE(out[0].healthy());
  EXPECT_EQ(d.stats().status_faults, 1u);
  EXPECT_EQ(d.stats().frame_bytes, 42u);
  EXPECT_EQ(d.unit(), UnitType::launch_vehicle);
  EXPECT_TRUE(make_healthy_lv_frame(1, 2).healthy());
  EXPECT_EQ(accel_counts_to_mps2(1 << 20), 1.0);
}

TEST(UnitDriver, AutoDetectsEitherTypeAndRebaselinesOnAChange) {
  Bytes b;
  for (int i = 0; i < 5; ++i)
    append_unit_frame(b, make_healthy_frame(static_cast<std::uint16_t>(10 + i), 5000u * i));
  for (int i = 0; i < 7; ++i)
    append_unit_frame(b, make_healthy_lv_frame(static_cast<std::uint16_t>(900 + i), 1250u * i));
  FrameDecoder d;
  std::vector<FogFrame> out;
  for (std::size_t p = 0; p < b.size(); p += 5)
    d.feed(std::span(b).subspan(p, std::min<std::size_t>(5, b.size() - p)), out);
  ASSERT_EQ(out.size(), 12u);
  EXPECT_EQ(out[4].unit, UnitType::space);
  EXPECT_EQ(out[5].unit, UnitType::launch_vehicle);
  EXPECT_EQ(out[11].counter, 906);
  EXPECT_EQ(d.stats(), (DecoderStats{.bytes = b.size(), .frames = 12, .frame_bytes = b.size()}));
}

TEST(UnitDriver, ConfiguredTypeTreatsTheOtherSyncAsGarbage) {
  Bytes b;
  for (int i = 0; i < 4; ++i)
    append_unit_frame(b, make_healthy_lv_frame(static_cast<std::uint16_t>(i), 1250u * i));
  append_unit_frame(b, make_healthy_frame(4, 5000));
  for (int i = 5; i < 8; ++i)
    append_unit_frame(b, make_healthy_lv_frame(static_cast<std::uint16_t>(i), 1250u * i));
  FrameDecoder d(DecoderOptions{.unit = UnitType::launch_vehicle});
  std::vector<FogFrame> out;
  d.feed(b, out);
  ASSERT_EQ(out.size(), 7u);
  const auto& s = d.stats();
  EXPECT_EQ(s.garbage_bytes, 44u);
  EXPECT_EQ(s.crc_errors, 0u);  // the space sync is not a candidate
  EXPECT_EQ(s.sync_losses, 1u);
  EXPECT_EQ(s.lost_samples, 1u);  // counter 4 is missing from the LV stream
  FrameDecoder space_only(DecoderOptions{.unit = UnitType::space});
  std::vector<FogFrame> one;
  space_only.feed(b, one);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0].counter, 4);
}

TEST(UnitDriver, LvTortureStreamGivesTheCountsDerivedFromTheBytes) {
  SyntheticStreamOptions o{.unit = UnitType::launch_vehicle,
                           .seed = 77,
                           .frames = 3000,
                           .first_counter = 65000,
                           .period_us = 1250};
  o.garbage_prob = 0.04;
  o.drop_prob = 0.02;
  o.corrupt_payload_prob = 0.03;
  o.corrupt_sync_prob = 0.02;
  o.truncate_prob = 0.02;
  o.fake_sync_prob = 0.15;
  o.fault_prob = 0.03;
  const auto s = make_synthetic_stream(o);
  for (std::size_t chunk : {std::size_t{1}, std::size_t{41}, std::size_t{4096}}) {
    FrameDecoder d;
    std::vector<FogFrame> out;
    for (std::size_t p = 0; p < s.bytes.size(); p += chunk)
      d.feed(std::span(s.bytes).subspan(p, std::min(chunk, s.bytes.size() - p)), out);
    EXPECT_EQ(out, s.frames) << chunk;
    EXPECT_EQ(d.stats(), s.expected) << chunk;
    EXPECT_EQ(d.buffered(), 0u);
  }
  EXPECT_GT(s.expected.crc_errors, 50u);
  EXPECT_GT(s.expected.lost_samples, 100u);
  EXPECT_GT(s.expected.status_faults, 30u);
}

TEST(UnitDriver, LvCsvRoundTripsExactlyToCounts) {
  const std::vector<std::int32_t> values{0,         1,       -1,      2147483647, -2147483647 - 1,
                                         123456789, -987654, 1048576, 3};
  std::ostringstream os;
  CsvSampleSink sink(os, UnitType::launch_vehicle);
  for (std::size_t i = 0; i < values.size(); ++i) {
    core::RawSample s;
    s.counter = static_cast<std::uint16_t>(65530 + i);
    s.time_us = 4294967295u - static_cast<std::uint32_t>(i);
    for (int c = 0; c < 6; ++c) s.rate[c] = values[(i + static_cast<std::size_t>(c)) % values.size()];
    s.temp[0] = static_cast<std::int16_t>(-2561 + static_cast<int>(i));
    s.unit_status = static_cast<std::uint16_t>(0x8000 | (0x3F - i));
    sink.on_sample(s);
  }
  std::istringstream is(os.str());
  std::string line;
  std::getline(is, line);
  EXPECT_EQ(line, "counter,time_us,g1_dps,g2_dps,g3_dps,a1_mps2,a2_mps2,a3_mps2,t1_c,status");
  for (std::size_t i = 0; i < values.size(); ++i) {
    ASSERT_TRUE(std::getline(is, line));
    const auto c = split_csv_line(line);
    ASSERT_EQ(c.size(), 10u) << line;
    EXPECT_EQ(std::stoul(c[0]), (65530 + i) % 65536);
    EXPECT_EQ(std::stoul(c[1]), 4294967295u - i);
    for (int k = 0; k < 6; ++k) {
      const double v = std::strtod(c[2 + k].c_str(), nullptr);
      EXPECT_EQ(std::ldexp(v, k < 3 ? 21 : 20), static_cast<double>(values[(i + k) % values.size()]))
          << c[2 + k];
    }
    EXPECT_EQ(std::strtod(c[8].c_str(), nullptr) * 256.0, -2561.0 + static_cast<double>(i));
    EXPECT_EQ(std::stoul(c[9]), 0x8000 | (0x3F - i));
  }
  core::RawSample s;
  s.rate = {1048576, -2097152, 0, 524288, -1048576, 1};
  s.temp[0] = 6400;
  s.unit_status = 0x803F;
  EXPECT_EQ(sample_csv_row(s, UnitType::launch_vehicle), "0,0,0.5,-1,0,0.5,-1,9.5367431640625e-07,25,32831");
}

TEST(UnitDriver, AutoCsvTakesTheFirstFramesTypeAndRefusesAMix) {
  std::ostringstream os;
  CsvSampleSink sink(os, std::nullopt);
  Acquisition acq(sink, AcquisitionOptions{.rate_hz = 0.0});
  acq.on_frame(make_healthy_lv_frame(7, 0, 100));
  acq.on_frame(make_healthy_lv_frame(9, 2500, 100));
  EXPECT_EQ(os.str().substr(0, os.str().find('\n')), csv_header(UnitType::launch_vehicle));
  const auto st = acq.status();
  EXPECT_EQ(st.samples, 2u);
  EXPECT_EQ(st.last_index, 2);  // counter 8 lost
  acq.on_frame(make_healthy_frame(10, 5000));
  EXPECT_THROW(acq.wait_for_samples(3, std::chrono::milliseconds(0)), std::runtime_error);

  std::ostringstream empty;
  CsvSampleSink none(empty, std::nullopt);
  none.finish();
  EXPECT_EQ(empty.str(), std::string(kSampleCsvHeader) + "\n");
}

TEST(UnitDriver, AcquisitionKeepsAllSixLvChannels) {
  struct Keep : SampleSink {
    std::vector<core::RawSample> samples;
    std::vector<UnitType> units;
    void on_sample(const core::RawSample& s) override { samples.push_back(s); }
    void on_unit(UnitType u) override { units.push_back(u); }
  } keep;
  Acquisition acq(keep, AcquisitionOptions{.rate_hz = 0.0});
  FogFrame f = make_healthy_lv_frame(0, 0, 5);
  f.rate[3] = -77;
  f.rate[4] = 88;
  acq.on_frame(f);
  // After a reconnect the gap comes from the time tag at the LV rate (800 Hz: 1250 µs).
  acq.mark_discontinuity();
  acq.on_frame(make_healthy_lv_frame(500, 10 * 1250));
  ASSERT_EQ(keep.samples.size(), 2u);
  EXPECT_EQ(keep.units, std::vector<UnitType>{UnitType::launch_vehicle});
  EXPECT_EQ(keep.samples[0].rate,
            (std::array<std::int32_t, 6>{5, 6, 7, -77, 88, accel_mps2_to_counts(9.80665)}));
  EXPECT_EQ(keep.samples[0].unit_status, 0x803F);
  EXPECT_EQ(keep.samples[0].status[5], kGyroValid);
  EXPECT_EQ(keep.samples[1].index, 10);
}

}  // namespace
}  // namespace fogrig::daq

namespace fogrig::daq {
namespace {

TEST(BitReply, RoundTripsAndDescribesItself) {
  BitReply r{.unit = UnitType::launch_vehicle,
             .failed = 0x0012,
             .temp = {6400, 0, 0, 0},
             .firmware = 0x01020003,
             .counter = 7};
  const auto w = encode_bit_reply(r);
  EXPECT_EQ(w[3], 0x5C);
  EXPECT_EQ(w[4], 1);
  EXPECT_EQ(w[5], 1);  // fail
  EXPECT_EQ(parse_bit_reply(w), r);
  EXPECT_EQ(r.firmware_string(), "1.2.3");
  EXPECT_FALSE(r.passed());
  EXPECT_EQ(r.describe(), "BIT FAIL: g2 a2 (launch-vehicle unit, firmware 1.2.3, BIT #7, 25.00 °C)");
  const BitReply ok{
      .unit = UnitType::space, .temp = {6400, 6400, 6400, 6400}, .firmware = 0x01020003, .counter = 1};
  EXPECT_EQ(ok.describe(), "BIT pass (space unit, firmware 1.2.3, BIT #1, 25.00 °C)");
  EXPECT_EQ((BitReply{.failed = kBitUnitFailure | 1}).describe().substr(0, 17), "BIT FAIL: g1 unit");
}

TEST(BitReply, IsNeitherASampleNorASyncLoss) {
  Bytes b;
  append_unit_frame(b, make_healthy_frame(1, 0));
  const BitReply r{.unit = UnitType::space, .failed = 0, .firmware = 0x01020003, .counter = 1};
  const auto bw = encode_bit_reply(r);
  b.insert(b.end(), bw.begin(), bw.end());
  append_unit_frame(b, make_healthy_frame(2, 5000));
  auto damaged = bw;
  damaged[10] ^= 0x40;
  b.insert(b.end(), damaged.begin(), damaged.end());  // a damaged BIT reply: CRC error + sync loss
  append_unit_frame(b, make_healthy_frame(3, 10000));
  for (std::size_t chunk : {std::size_t{1}, std::size_t{7}, b.size()}) {
    FrameDecoder d(DecoderOptions{.unit = UnitType::space});
    std::vector<BitReply> bits;
    d.set_bit_callback([&bits](const BitReply& x) { bits.push_back(x); });
    std::vector<FogFrame> out;
    for (std::size_t p = 0; p < b.size(); p += chunk)
      d.feed(std::span(b).subspan(p, std::min(chunk, b.size() - p)), out);
    ASSERT_EQ(out.size(), 3u);
    ASSERT_EQ(bits.size(), 1u);
    EXPECT_EQ(bits[0], r);
    EXPECT_EQ(d.last_bit(), r);
    const auto& s = d.stats();
    EXPECT_EQ(s.bit_replies, 1u);
    EXPECT_EQ(s.lost_samples, 0u);
    EXPECT_EQ(s.crc_errors, 1u);
    EXPECT_EQ(s.sync_losses, 1u);
    EXPECT_EQ(s.garbage_bytes, kBitFrameSize);
    EXPECT_EQ(s.frame_bytes, 3 * kFogFrameSize + kBitFrameSize);
  }
}

TEST(BitReply, SyntheticStreamsWithBitRepliesGiveTheDerivedCounts) {
  for (UnitType u : {UnitType::space, UnitType::launch_vehicle}) {
    SyntheticStreamOptions o{.unit = u, .seed = 5, .frames = 2500};
    o.garbage_prob = 0.05;
    o.corrupt_payload_prob = 0.03;
    o.truncate_prob = 0.02;
    o.drop_prob = 0.02;
    o.bit_prob = 0.05;
    const auto s = make_synthetic_stream(o);
    FrameDecoder d;
    std::vector<BitReply> bits;
    d.set_bit_callback([&bits](const BitReply& x) { bits.push_back(x); });
    std::vector<FogFrame> out;
    for (std::size_t p = 0; p < s.bytes.size(); p += 333)
      d.feed(std::span(s.bytes).subspan(p, std::min<std::size_t>(333, s.bytes.size() - p)), out);
    EXPECT_EQ(out, s.frames);
    EXPECT_EQ(bits, s.bits);
    EXPECT_EQ(d.stats(), s.expected);
    EXPECT_GT(s.expected.bit_replies, 80u);
  }
}

}  // namespace
}  // namespace fogrig::daq
