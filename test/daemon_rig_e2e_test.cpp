// End to end: `fogrig sim` (the virtual rig alone) and `fogrigd --config` with its IMU pty,
// turntable (TCP) and chamber (Modbus TCP) — two processes, real sockets and a real pty.
// GET /api/v1/rig shows the devices' live state without waiting for them; a device that is
// absent at start is a warning, not a failure; a bad config names the key.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <thread>

#include "rig/chamber_watlow.hpp"
#include "rig/turntable_acutrol.hpp"
#include "sim/control_client.hpp"
#include "test/child_process.hpp"
#include "web/client.hpp"

namespace fogrig {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

class DaemonRigTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("fogrig_daemon_rig_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::string write_config(const json& config) {
    const auto path = (dir_ / "fogrigd.json").string();
    std::ofstream(path) << config.dump(2);
    return path;
  }

  // Starts `fogrig sim` on free ports and returns its endpoints line.
  json start_sim() {
    sim_ = std::make_unique<test::ChildProcess>(
        FOGRIG_CLI, std::vector<std::string>{"sim", "--free-ports", "--speed", "1"});
    auto line = sim_->read_line(30s);
    if (!line) throw std::runtime_error("fogrig sim printed no endpoints line");
    return json::parse(*line);
  }

  // Starts fogrigd and returns its API URL (from its JSON start line).
  std::string start_daemon(const json& config) {
    daemon_ = std::make_unique<test::ChildProcess>(
        FOGRIGD, std::vector<std::string>{"--config", write_config(config)});
    for (int i = 0; i < 200; ++i) {
      auto line = daemon_->read_line(30s);
      if (!line) break;
      log_ += *line + "\n";
      if (!line->empty() && line->front() == '{') return json::parse(*line).at("url").get<std::string>();
    }
    throw std::runtime_error("fogrigd printed no start line:\n" + log_);
  }

  json base_config(const json& endpoints) const {
    return {
        {"db", (dir_ / "rig.db").string()},
        {"imu", {{"device", endpoints["imu"]["device"]}, {"baud", endpoints["imu"].value("baud", 921600)}}},
        {"http", {{"port", 0}}},
        {"poll_interval_ms", 100}};
  }

  // Polls GET /api/v1/rig until `ok(rig)` or the deadline; returns the last answer.
  static json rig_until(web::HttpClient& c, const std::function<bool(const json&)>& ok,
                        std::chrono::seconds limit) {
    json rig;
    const auto deadline = Clock::now() + limit;
    do {
      auto r = c.get("/api/v1/rig");
      EXPECT_EQ(r.status, 200) << r.body;
      rig = r.json();
      if (ok(rig)) return rig;
      std::this_thread::sleep_for(50ms);
    } while (Clock::now() < deadline);
    return rig;
  }

  std::filesystem::path dir_;
  std::unique_ptr<test::ChildProcess> sim_, daemon_;
  std::string log_;
};

// A TCP port on loopback that nothing listens on (bound, then closed).
unsigned short dead_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  ::close(fd);
  return ntohs(a.sin_port);
}

TEST_F(DaemonRigTest, RigEndpointShowsLiveTurntableAndChamberState) {
  const json ep = start_sim();
  ASSERT_TRUE(ep.contains("turntable") && ep.contains("chamber")) << ep.dump();
  json config = base_config(ep);
  config["turntable"] = {{"host", ep["turntable"]["host"]},
                         {"port", ep["turntable"]["port"]},
                         {"zero_azimuth_deg", ep["survey"]["zero_azimuth_deg"]}};
  config["chamber"] = {{"host", ep["chamber"]["host"]}, {"port", ep["chamber"]["port"]}};
  config["ambient_c"] = 21.0;
  auto client = web::HttpClient::from_url(start_daemon(config));

  json rig = rig_until(
      client,
      [](const json& r) {
        return r["turntable"].value("connected", false) && r["chamber"].value("connected", false) &&
               r["imu"].value("samples", 0) > 0;
      },
      20s);
  ASSERT_TRUE(rig["turntable"].value("connected", false)) << rig.dump(1) << log_;
  EXPECT_TRUE(rig["turntable"]["configured"].get<bool>());
  EXPECT_FALSE(rig["turntable"].value("id", "").empty()) << "the poller identified the controller";
  ASSERT_TRUE(rig["chamber"].value("connected", false)) << rig.dump(1);
  EXPECT_TRUE(rig["chamber"]["configured"].get<bool>());
  EXPECT_TRUE(rig["simulated"].is_boolean());
  EXPECT_TRUE(rig.contains("storage"));
  EXPECT_DOUBLE_EQ(rig["ambient_c"].get<double>(), 21.0);
  ASSERT_TRUE(rig["turntable"]["state_age_s"].is_number());
  EXPECT_LT(rig["turntable"]["state_age_s"].get<double>(), 5.0);

  // Someone else drives the devices (the daemon's poller must follow): table axis 1 to 30°,
  // the chamber's set point to 30 °C.
  rig::AcutrolOptions to;
  to.endpoint.host = ep["turntable"]["host"].get<std::string>();
  to.endpoint.port = ep["turntable"]["port"].get<unsigned short>();
  rig::AcutrolTurntable table(to);
  table.set_mode(1, rig::TableMode::position);
  table.move_to(1, 30.0);
  rig::WatlowOptions co;
  co.host = ep["chamber"]["host"].get<std::string>();
  co.port = ep["chamber"]["port"].get<int>();
  rig::WatlowChamber chamber(co);
  chamber.set_set_point_c(30.0);

  rig = rig_until(
      client,
      [](const json& r) {
        const auto& axes = r["turntable"]["axes"];
        const auto& last = r["chamber"]["last"];
        return axes.is_array() && !axes.empty() &&
               std::abs(axes[0].value("position_deg", 0.0) - 30.0) < 0.01 &&
               axes[0].value("state", "") == "settled" && last.is_object() &&
               std::abs(last.value("set_point_c", 0.0) - 30.0) < 0.05;
      },
      30s);
  EXPECT_NEAR(rig["turntable"]["axes"][0]["position_deg"].get<double>(), 30.0, 0.01) << rig.dump(1);
  EXPECT_EQ(rig["turntable"]["axes"][0]["state"], "settled");
  EXPECT_NEAR(rig["chamber"]["last"]["set_point_c"].get<double>(), 30.0, 0.05) << rig.dump(1);

  // Never blocks on a device: with the table's cable pulled (its requests fail) /rig answers at
  // once, with the last known position and a growing age.
  sim::ControlClient control(ep["control"]["host"].get<std::string>(),
                             ep["control"]["port"].get<unsigned short>());
  control.call({{"op", "cable"}, {"device", "turntable"}, {"connected", false}});
  rig = rig_until(
      client, [](const json& r) { return !r["turntable"].value("connected", true); }, 20s);
  EXPECT_FALSE(rig["turntable"]["connected"].get<bool>()) << rig.dump(1);
  double worst_ms = 0;
  for (int i = 0; i < 20; ++i) {
    const auto t0 = Clock::now();
    auto r = client.get("/api/v1/rig");
    worst_ms = std::max(worst_ms, std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    ASSERT_EQ(r.status, 200);
    rig = r.json();
    std::this_thread::sleep_for(20ms);
  }
  EXPECT_LT(worst_ms, 100.0) << "GET /api/v1/rig waited for a device";
  EXPECT_NEAR(rig["turntable"]["axes"][0]["position_deg"].get<double>(), 30.0, 0.01)
      << "last known state kept";
  EXPECT_FALSE(rig["turntable"]["link"].value("last_error", "").empty()) << rig.dump(1);
  control.call({{"op", "cable"}, {"device", "turntable"}, {"connected", true}});
  rig = rig_until(
      client, [](const json& r) { return r["turntable"].value("connected", false); }, 20s);
  EXPECT_TRUE(rig["turntable"]["connected"].get<bool>()) << "the driver reconnects: " << rig.dump(1);

  daemon_->signal(SIGTERM);
  EXPECT_EQ(daemon_->wait(20s), std::optional<int>(0));
}

TEST_F(DaemonRigTest, AbsentDevicesAreAWarningNotAFailure) {
  const json ep = start_sim();
  json config = base_config(ep);
  const unsigned short tp = dead_port(), cp = dead_port();
  config["turntable"] = {{"host", "127.0.0.1"}, {"port", tp}, {"timeout_ms", 200}, {"zero_azimuth_deg", 0.0}};
  config["chamber"] = {{"host", "127.0.0.1"}, {"port", cp}, {"timeout_s", 0.2}};
  auto client = web::HttpClient::from_url(start_daemon(config));
  EXPECT_NE(log_.find("turntable 127.0.0.1:" + std::to_string(tp) + " does not answer"), std::string::npos)
      << log_;
  EXPECT_NE(log_.find("does not answer"), std::string::npos) << log_;
  auto r = client.get("/api/v1/rig");
  ASSERT_EQ(r.status, 200) << r.body;
  const json rig = r.json();
  EXPECT_TRUE(rig["turntable"]["configured"].get<bool>());
  EXPECT_FALSE(rig["turntable"]["connected"].get<bool>());
  EXPECT_TRUE(rig["turntable"]["state_age_s"].is_null()) << "never answered";
  EXPECT_TRUE(rig["chamber"]["configured"].get<bool>());
  EXPECT_FALSE(rig["chamber"].value("connected", true));
  EXPECT_TRUE(rig["chamber"]["state_age_s"].is_null());
  EXPECT_EQ(client.get("/api/v1/health").status, 200);
  daemon_->signal(SIGTERM);
  EXPECT_EQ(daemon_->wait(20s), std::optional<int>(0));
}

TEST_F(DaemonRigTest, BadConfigIsAClearErrorNamingTheKey) {
  const json imu = {{"device", "/dev/null"}};
  const std::vector<std::pair<json, std::string>> cases = {
      {{{"imu", imu}, {"turntable", {{"host", "127.0.0.1"}, {"port", 0}}}},
       "turntable.port: must be a port 1..65535"},
      {{{"imu", imu}, {"turntable", {{"host", "127.0.0.1"}}}}, "turntable.port: is required"},
      {{{"imu", imu}, {"turntable", {{"port", 9888}, {"device", "/dev/ttyS0"}}}}, "turntable: give either"},
      {{{"imu", imu}, {"turntable", {{"port", 9888}, {"axes", 4}}}}, "turntable.axes: must be 1..3"},
      {{{"imu", imu}, {"turntable", {{"port", 9888}}}},
       "turntable.zero_azimuth_deg: is required with a turntable"},
      {{{"imu", imu}, {"turntable", {{"port", 9888}, {"zero_azimuth_deg", "north"}}}},
       "turntable.zero_azimuth_deg: must be a number"},
      {{{"imu", imu}, {"turntable", {{"port", 9888}, {"zero_azimuth_deg", 0}, {"wobble_arcsec", -1}}}},
       "turntable.wobble_arcsec: must be 0..3600"},
      {{{"imu", imu}, {"chamber", {{"host", "127.0.0.1"}, {"prot", 1502}}}}, "chamber.prot: unknown key"},
      {{{"imu", imu}, {"chamber", {{"port", "1502"}}}}, "chamber.port: must be an integer"},
      {{{"imu", imu}, {"ambient_c", "warm"}}, "ambient_c: must be a number"},
      {{{"imu", imu}, {"ambient_c", 99}}, "ambient_c: must be a room temperature"},
      {{{"imu", {{"baud", 9600}}}}, "imu.device: is required"},
  };
  for (const auto& [config, message] : cases) {
    test::ChildProcess d(FOGRIGD, {"--config", write_config(config)});
    const std::string out = d.read_all(20s);
    EXPECT_EQ(d.wait(10s), std::optional<int>(2)) << config.dump() << "\n" << out;
    EXPECT_NE(out.find("daemon config: " + message), std::string::npos) << config.dump() << "\n" << out;
  }
}

}  // namespace
}  // namespace fogrig
