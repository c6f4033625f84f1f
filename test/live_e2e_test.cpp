// End to end: a client reads GET /api/v1/live of `fogrig demo` while a noise run acquires on
// the virtual rig — decimated samples, progress, run events and the final state arrive over a
// real socket with the demo's viewer token; Ctrl-C closes the stream with `event: shutdown`.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>

#include "test/child_process.hpp"
#include "web/testing/sse_reader.hpp"

namespace fogrig {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;

TEST(LiveE2E, StreamOfADemoRun) {
  const auto dir = std::filesystem::temp_directory_path() / ("fogrig_live_e2e_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string token_file = (dir / "tokens.json").string();
  test::ChildProcess demo(FOGRIG_CLI,
                          {"demo", "--param", "duration_s=40", "--speed", "4", "--port", "0", "--db",
                           (dir / "live.db").string(), "--quiet", "--token-file", token_file});
  std::uint16_t port = 0;
  const std::regex api(R"(API (http://127\.0\.0\.1:([0-9]+)))");
  for (int i = 0; i < 50 && port == 0; ++i) {
    auto line = demo.read_line(60s);
    ASSERT_TRUE(line) << "demo ended before printing its API URL";
    std::smatch m;
    if (std::regex_search(*line, m, api)) port = static_cast<std::uint16_t>(std::stoi(m[2]));
  }
  ASSERT_NE(port, 0);
  std::ifstream tf(token_file);
  const std::string viewer = json::parse(tf)["viewer"].get<std::string>();

  web::testing::SseReader none(port, "/api/v1/live");
  ASSERT_TRUE(none.contains("\r\n\r\n", 10s));
  EXPECT_EQ(none.text.rfind("HTTP/1.1 401", 0), 0u) << none.text;

  web::testing::SseReader live(port, "/api/v1/live", "Authorization: Bearer " + viewer + "\r\n");
  ASSERT_TRUE(live.contains("event: state\n", 90s)) << live.text.substr(0, 2000);
  const auto events = web::testing::parse_events(live.text);
  std::map<std::string, int> kinds;
  std::int64_t last_index = -1, last_id = 0;
  // The live index is the acquisition's until the run's stream begins (it goes back to 0), the
  // run's while it records, and the acquisition's again once the run's 40 s × 200 Hz are in
  // (forward by the samples the acquisition saw before the run): the samples that come before
  // the run's final state (its pipelines run meanwhile, seconds under a sanitizer) cross it.
  constexpr std::int64_t kRunSamples = 40 * 200;
  int index_restarts = 0, index_returns = 0;
  for (const auto& e : events) {
    ++kinds[e.event];
    const auto id = std::stoll(e.id);
    EXPECT_GT(id, last_id) << "ids increase";
    last_id = id;
    const json d = json::parse(e.data);
    if (e.event == "samples") {
      EXPECT_EQ(d["n"], 20) << "200 Hz averaged to 10 points/s";
      if (last_index >= 0 && d["index"].get<std::int64_t>() < last_index) {
        ++index_restarts;
      } else if (last_index >= kRunSamples - 20 && d["index"].get<std::int64_t>() - last_index != 20) {
        ++index_returns;
      } else if (last_index >= 0) {
        EXPECT_EQ(d["index"].get<std::int64_t>() - last_index, 20) << e.data;
      }
      last_index = d["index"].get<std::int64_t>();
      for (const char* g : {"g1", "g2", "g3", "g4"}) {
        ASSERT_TRUE(d["rate_dps"][g].is_number()) << e.data;
        EXPECT_LT(std::abs(d["rate_dps"][g].get<double>()), 1.0) << "a static unit: earth rate and bias only";
      }
      EXPECT_NEAR(d["temp_c"]["t1"].get<double>(), 25.0, 20.0) << e.data;
    }
    if (e.event == "state") {
      EXPECT_EQ(d["status"], "completed") << e.data;
    }
  }
  // 40 s of rig time at 10 points/s; the stream opened a little after the run started.
  EXPECT_GT(kinds["samples"], 250) << live.text.substr(0, 2000);
  EXPECT_GT(kinds["progress"], 0);
  EXPECT_GT(kinds["event"], 0);
  EXPECT_EQ(kinds["dropped"], 0) << "a reading client loses nothing";
  EXPECT_LE(index_restarts, 1) << "only when the run's stream began";
  EXPECT_LE(index_returns, 1) << "only when the run's stream ended";

  demo.signal(SIGINT);
  EXPECT_TRUE(live.contains("event: shutdown\n", 20s));
  live.read_until([](const std::string&) { return false; }, 5s);
  EXPECT_TRUE(live.eof);
  EXPECT_EQ(demo.wait(20s), std::optional<int>(0));
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace fogrig
