// The engine's completion on a fixture of several units: every pipeline of the plan runs once
// per stream that recorded samples and each result is stored with its stream. A recorder of two
// units writes real samples (white rate noise of a different level on each stream) through the
// SampleWriter, as the StreamRecorder does.
#include <gtest/gtest.h>

#include <atomic>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <random>
#include <set>
#include <thread>

#include "core/units.hpp"
#include "daq/fog_frame.hpp"
#include "procedures/engine.hpp"
#include "procedures/pipelines/result.hpp"
#include "storage/sample_store.hpp"

namespace fogrig::procedures {
namespace {

using nlohmann::json;
using storage::RunStatus;

// Two units on one clock: stream 0 with rate noise sigma0 (rad/s per sample), stream 1 with sigma1.
class TwoUnitImu : public ImuRecorder {
 public:
  TwoUnitImu(std::string db, double sigma0, double sigma1) : writer_(db), sigma_{sigma0, sigma1} {
    thread_ = std::thread([this] {
      std::mt19937_64 rng(7);
      std::normal_distribution<double> n(0.0, 1.0);
      while (!quit_) {
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
        std::lock_guard lk(mu_);
        if (!recording_) continue;
        for (int k = 0; k < 20; ++k) {
          ++index_;
          for (int s = 0; s < 2; ++s) {
            core::RawSample r;
            r.index = index_;
            r.counter = static_cast<std::uint16_t>(index_ & 0xFFFF);
            r.time_us = static_cast<std::uint32_t>(index_ * 5000);
            for (std::size_t j = 0; j < 4; ++j) {
              r.rate[j] = daq::rate_rads_to_counts(sigma_[s] * n(rng));
              r.temp[j] = daq::temp_c_to_counts(25.0);
              r.status[j] = daq::kGyroValid;
            }
            r.unit_status = daq::kUnitAllValid;
            writer_.push(run_, s, r);
          }
        }
        cv_.notify_all();
      }
    });
  }
  ~TwoUnitImu() override {
    quit_ = true;
    thread_.join();
  }
  void start_recording(std::int64_t run, std::int64_t first_index) override {
    std::lock_guard lk(mu_);
    storage::StreamLayout layout;
    layout.rate_hz = 200.0;
    for (int s = 0; s < 2; ++s) {
      layout.unit_name = s == 0 ? "left" : "right";
      writer_.open_stream(run, s, layout);
    }
    run_ = run;
    index_ = first_index - 1;
    recording_ = true;
  }
  void stop_recording() override {
    {
      std::lock_guard lk(mu_);
      recording_ = false;
    }
    writer_.flush();
  }
  std::int64_t last_index() const override {
    std::lock_guard lk(mu_);
    return index_;
  }
  bool wait_for_index(std::int64_t index, std::chrono::milliseconds timeout) override {
    std::unique_lock lk(mu_);
    return cv_.wait_for(lk, timeout, [&] { return index_ >= index; });
  }
  double rate_hz() const override { return 200.0; }

 private:
  storage::SampleWriter writer_;
  double sigma_[2];
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::int64_t index_ = -1;
  std::int64_t run_ = 0;
  bool recording_ = false;
  std::atomic<bool> quit_{false};
  std::thread thread_;
};

TEST(EngineStreams, EveryStreamThatRecordedGetsEachPipelinesResult) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("fogrig_engine_streams_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string db = (dir / "runs.db").string();
  { storage::RunStore init(db); }
  const double sigma0 = 1e-5, sigma1 = 4e-5;  // rad/s per sample: stream 1 four times noisier
  TwoUnitImu imu(db, sigma0, sigma1);
  EngineOptions o;
  o.db_path = db;
  o.pipeline_threads = 2;
  Engine engine(o, imu);
  const auto run = engine.start_plan(Plan::from_json(
      {{"procedure", "custom"},
       {"steps", json::array({{{"id", "a"}, {"type", "acquire"}, {"label", "still"}, {"samples", 24000}}})},
       {"pipelines", {"noise"}}}));
  ASSERT_EQ(engine.wait(run), RunStatus::completed);
  storage::RunStore store(db);
  const auto results = store.results(run);
  ASSERT_EQ(results.size(), 2u);
  std::set<int> streams;
  double n_g1[2] = {0, 0};
  for (const auto& r : results) {
    EXPECT_EQ(r.pipeline, "noise");
    streams.insert(r.stream);
    EXPECT_EQ(r.result["stream"], r.stream);
    EXPECT_EQ(r.result["unit_serial"], r.stream == 0 ? "left" : "right") << "the stream layout's unit name";
    const auto res = pipelines::Result::from_json(r.result);
    ASSERT_NE(res.find("N_g1"), nullptr) << r.result.dump();
    n_g1[r.stream] = res.find("N_g1")->estimate;
  }
  EXPECT_EQ(streams, (std::set<int>{0, 1}));
  // The ARW of white noise scales with its sigma: each stream judged from its own samples.
  EXPECT_NEAR(n_g1[1] / n_g1[0], sigma1 / sigma0, 0.15 * sigma1 / sigma0) << n_g1[0] << " " << n_g1[1];
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace fogrig::procedures
