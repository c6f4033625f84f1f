#include "daq/acquisition.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <thread>
#include <vector>

#include "daq/testing/synthetic_stream.hpp"

namespace fogrig::daq {
namespace {

using testing::make_healthy_frame;

using namespace std::chrono_literals;

class VectorSink : public SampleSink {
 public:
  void on_sample(const core::RawSample& s) override {
    if (throw_at >= 0 && s.index >= throw_at) throw std::runtime_error("disk full");
    samples.push_back(s);
  }
  std::vector<core::RawSample> samples;
  std::int64_t throw_at = -1;
};

FogFrame frame(std::uint16_t counter) { return make_healthy_frame(counter, 5000u * counter, counter); }

TEST(Acquisition, IndexIsUnwrappedCounterFromZero) {
  VectorSink sink;
  Acquisition acq(sink);
  for (std::uint16_t c : {65530, 65531, 65535, 0, 3, 4}) acq.on_frame(frame(c));
  ASSERT_EQ(sink.samples.size(), 6u);
  std::vector<std::int64_t> idx;
  for (const auto& s : sink.samples) idx.push_back(s.index);
  EXPECT_EQ(idx, (std::vector<std::int64_t>{0, 1, 5, 6, 9, 10}));
  EXPECT_EQ(acq.status().index_gaps, 3u + 2u);
  EXPECT_EQ(acq.status().last_index, 10);
}

TEST(Acquisition, CopiesEveryFieldLosslessly) {
  FogFrame f = frame(9);
  f.rate = {-5, 2147483647, -2147483647 - 1, 77};
  f.temp = {-300, 1, 2, 32767};
  f.gyro_status = {0x80, 0x81, 0x82, 0xC4};
  f.unit_status = 0xA001;
  const auto s = Acquisition::to_raw_sample(f, 42);
  EXPECT_EQ(s.index, 42);
  EXPECT_EQ(s.counter, 9);
  EXPECT_EQ(s.time_us, f.time_us);
  for (int g = 0; g < 4; ++g) {
    EXPECT_EQ(s.rate[g], f.rate[g]);
    EXPECT_EQ(s.temp[g], f.temp[g]);
    EXPECT_EQ(s.status[g], f.gyro_status[g]);
  }
  EXPECT_EQ(s.rate[4], 0);
  EXPECT_EQ(s.unit_status, 0xA001);
}

TEST(Acquisition, ReconnectUsesTimeTagForTheGap) {
  VectorSink sink;
  Acquisition acq(sink, {.rate_hz = 200.0});
  acq.on_frame(frame(10));
  acq.on_frame(frame(11));
  acq.on_link_event({LinkEventKind::reconnected, "/dev/x", ""});
  FogFrame after = frame(0);  // counter restarted, time tag 70 periods later
  after.time_us = 11 * 5000 + 70 * 5000 + 3;
  acq.on_frame(after);
  acq.on_frame(frame(1));  // no discontinuity now: the counter decides, not the time tag
  ASSERT_EQ(sink.samples.size(), 4u);
  EXPECT_EQ(sink.samples[2].index, 1 + 70);
  EXPECT_EQ(sink.samples[3].index, 72);  // counter 0 -> 1, no discontinuity any more
  EXPECT_EQ(acq.status().discontinuities, 1u);
  // A restarted unit (time tag backwards) after a second reconnect advances by one.
  acq.mark_discontinuity();
  acq.on_frame(frame(0));
  EXPECT_EQ(sink.samples.back().index, 73);
}

TEST(Acquisition, WaitForSamplesAndIndexFromAnotherThread) {
  VectorSink sink;
  Acquisition acq(sink);
  std::thread feeder([&] {
    for (std::uint16_t c = 0; c < 50; ++c) {
      acq.on_frame(frame(static_cast<std::uint16_t>(c * 2)));  // every other sample lost
      std::this_thread::sleep_for(200us);
    }
  });
  EXPECT_TRUE(acq.wait_for_index(60, 5s));
  EXPECT_GE(acq.status().samples, 31u);
  EXPECT_TRUE(acq.wait_for_samples(50, 5s));
  feeder.join();
  EXPECT_EQ(acq.status().last_index, 98);
  EXPECT_FALSE(acq.wait_for_samples(51, 20ms));  // times out
}

TEST(Acquisition, StopWakesWaitersAndIgnoresLaterFrames) {
  VectorSink sink;
  Acquisition acq(sink);
  acq.on_frame(frame(0));
  std::thread stopper([&] {
    std::this_thread::sleep_for(20ms);
    acq.stop();
  });
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_FALSE(acq.wait_for_samples(10, 10s));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 5s);
  stopper.join();
  acq.on_frame(frame(1));
  EXPECT_EQ(sink.samples.size(), 1u);
  EXPECT_TRUE(acq.status().stopped);
  EXPECT_TRUE(acq.wait_for_samples(1, 0ms));  // already reached before the stop
}

TEST(Acquisition, SinkErrorStopsAndIsRethrownToWaiters) {
  VectorSink sink;
  sink.throw_at = 3;
  Acquisition acq(sink);
  for (std::uint16_t c = 0; c < 10; ++c) acq.on_frame(frame(c));
  EXPECT_EQ(sink.samples.size(), 3u);
  EXPECT_TRUE(acq.status().stopped);
  EXPECT_THROW(
      {
        try {
          acq.wait_for_samples(5, 1s);
        } catch (const std::runtime_error& e) {
          EXPECT_STREQ(e.what(), "disk full");
          throw;
        }
      },
      std::runtime_error);
}

TEST(Acquisition, MaxSamplesStopsAfterExactlyThatMany) {
  VectorSink sink;
  Acquisition acq(sink, {.max_samples = 5});
  for (std::uint16_t c = 0; c < 9; ++c) acq.on_frame(frame(c));
  EXPECT_EQ(sink.samples.size(), 5u);
  EXPECT_TRUE(acq.status().stopped);
  EXPECT_TRUE(acq.wait_for_samples(5, 0ms));
}

}  // namespace
}  // namespace fogrig::daq
