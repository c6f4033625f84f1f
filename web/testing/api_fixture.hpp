// Test-only (included by web/*_test.cpp): a temp SQLite database filled through RunStore and
// SampleWriter, an Api on it and a Server on a free loopback port.
#pragma once

#include <gtest/gtest.h>
#include <stdlib.h>

#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "storage/testing/support.hpp"
#include "web/api.hpp"
#include "web/client.hpp"
#include "web/server.hpp"

namespace fogrig::web::testing {

using storage::testing::TempDir;

// Known content: run 1 "static-bias" completed (simulated) with 2 segments (one open), 3 events,
// 2 results and stream 0 of kSamples samples: g1 constant kG1Counts, g2 = index (a ramp),
// t1 = 25 °C + index/1000 counts; run 2 "noise" running (real rig, no streams); run 3
// "static-bias" failed with a reason.
struct SampleDb {
  static constexpr int kSamples = 2000;
  static constexpr std::int32_t kG1Counts = 3000;
  static double g1_dph() { return kG1Counts * std::ldexp(1.0, -21) * 3600.0; }

  explicit SampleDb(const std::string& path) {
    storage::RunStore store(path);
    run1 = store.create_run("static-bias", {{"hours", 1}}, {{"steps", nlohmann::json::array({"a", "b"})}},
                            {{"imu", "space4"}}, {{"seed", 42}}, "alice");
    store.set_status(run1, storage::RunStatus::running);
    seg_closed = store.begin_segment(run1, 0, "az0", "static", 0, {{"azimuth_deg", 0}});
    store.end_segment(seg_closed, 999);
    seg_open = store.begin_segment(run1, 0, "az90", "static", 1000, {{"azimuth_deg", 90}});
    ev1 = store.add_event(run1, "info", "engine", "started");
    ev2 = store.add_event(run1, "warning", "daq", "gap of 2 samples", {{"lost", 2}}, 500);
    ev3 = store.add_event(run1, "info", "engine", "completed");
    store.put_result(run1, "bias", 1, {{"pipeline", "bias"}, {"verdict", "pass"}});
    store.put_result(run1, "allan", 1, {{"pipeline", "allan"}, {"verdict", "pass"}});
    {
      storage::SampleWriter writer(path);
      writer.open_stream(run1, 0, storage::StreamLayout{});
      for (int i = 0; i < kSamples; ++i) {
        core::RawSample s;
        s.index = i;
        s.counter = static_cast<std::uint16_t>(i);
        s.time_us = static_cast<std::uint32_t>(i * 5000);
        s.rate = {kG1Counts, i, -i, 0, 0, 0};
        s.temp = {static_cast<std::int16_t>(25 * 256 + i / 1000), 0, 0, 0};
        writer.push(run1, 0, s);
      }
      writer.flush();
    }
    store.set_status(run1, storage::RunStatus::completed);
    run2 = store.create_run("noise", {}, {}, {}, nullptr, "bob");
    store.set_status(run2, storage::RunStatus::running);
    run3 = store.create_run("static-bias", {}, {}, {}, nullptr, "carol");
    store.set_status(run3, storage::RunStatus::failed, "turntable fault");
  }
  std::int64_t run1 = 0, run2 = 0, run3 = 0, seg_closed = 0, seg_open = 0, ev1 = 0, ev2 = 0, ev3 = 0;
};

class ApiServerTest : public ::testing::Test {
 protected:
  void start(ApiHooks hooks = {}, const ServerOptions& options = {}) {
    ApiContext ctx;
    ctx.db_path = db_path;
    ctx.hooks = std::move(hooks);
    ctx.auth = auth;
    ctx.audit_refusals_per_window = audit_refusals_per_window;
    ctx.live = live;
    api = std::make_unique<Api>(std::move(ctx));
    server = std::make_unique<Server>(api->handler(), options);
    client = std::make_unique<HttpClient>("127.0.0.1", server->port());
  }
  void TearDown() override {
    if (server) server->stop();
  }
  ClientResponse get(const std::string& target) { return client->get(target); }

  TempDir dir;
  std::string db_path = dir.file("runs.db");
  SampleDb db{db_path};
  AuthOptions auth;                            // set before start() to require tokens
  std::size_t audit_refusals_per_window = 20;  // ApiContext's, set before start()
  std::shared_ptr<LiveHub> live;               // set before start() for GET /api/v1/live
  std::unique_ptr<Api> api;
  std::unique_ptr<Server> server;
  std::unique_ptr<HttpClient> client;
};

// Polls `ok` every 10 ms until it is true or `timeout` has passed; returns the last value.
template <class F>
bool eventually(F ok, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (ok()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return ok();
}

// Occurrences of `what` in `text`.
inline std::size_t count(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto p = text.find(what); p != std::string::npos; p = text.find(what, p + 1)) ++n;
  return n;
}

// The error object of a response, checking the JSON error shape.
inline nlohmann::json error_of(const ClientResponse& r) {
  const auto j = r.json();
  EXPECT_TRUE(j.contains("error")) << r.body;
  EXPECT_TRUE(j["error"].contains("code")) << r.body;
  EXPECT_TRUE(j["error"].contains("message")) << r.body;
  return j.value("error", nlohmann::json::object());
}

}  // namespace fogrig::web::testing
