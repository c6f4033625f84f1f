// GET /api/v1/live (server-sent events) over a real socket, and the hub's bounded queues.
#include <atomic>
#include <thread>

#include "core/sha256.hpp"
#include "web/testing/api_fixture.hpp"
#include "web/testing/sse_reader.hpp"

namespace fogrig::web {
namespace {

using namespace std::chrono_literals;
using testing::count_of;
using testing::parse_events;
using testing::SseReader;

TEST(LiveHub, FullQueueDropsTheOldestAndReportsIt) {
  LiveHub hub({.queue_limit = 4});
  auto sub = hub.subscribe();
  int wakes = 0;
  sub->start([&] { ++wakes; });
  for (int i = 1; i <= 10; ++i) hub.publish("n", {{"i", i}});
  EXPECT_EQ(wakes, 1) << "woken once until it takes";
  const auto text = sub->take();
  EXPECT_EQ(text.rfind("event: dropped\ndata: {\"dropped\":6}\n\n", 0), 0u) << text;
  EXPECT_EQ(count_of(text, "event: n\n"), 4u);
  EXPECT_NE(text.find("id: 7\nevent: n\ndata: {\"i\":7}\n\n"), std::string::npos) << text;
  EXPECT_NE(text.find("id: 10\n"), std::string::npos);
  EXPECT_EQ(sub->dropped(), 6u);
  EXPECT_EQ(hub.stats().dropped, 6u);
  EXPECT_EQ(hub.stats().published, 10u);
  EXPECT_EQ(sub->take(), "");
  hub.publish("n", {});
  EXPECT_EQ(wakes, 2);
  hub.close();
  sub->take();
  EXPECT_TRUE(sub->finished());
}

TEST(LiveHub, ANewSubscriberStartsWithTheLatestProgressUntilTheRunEnds) {
  LiveHub hub;
  auto early = hub.subscribe();
  hub.publish("progress", {{"progress", {{"run", 1}, {"step", "s1"}}}});
  hub.publish("samples", {{"index", 0}});
  hub.publish("progress", {{"progress", {{"run", 1}, {"step", "s2"}}}});
  auto late = hub.subscribe();  // connects in the middle of step s2
  EXPECT_EQ(late->take(), "id: 3\nevent: progress\ndata: {\"progress\":{\"run\":1,\"step\":\"s2\"}}\n\n");
  EXPECT_EQ(count_of(early->take(), "event: progress\n"), 2u) << "the early one is not sent it twice";
  hub.publish("state", {{"run", 1}, {"status", "completed"}});
  auto after = hub.subscribe();
  EXPECT_EQ(after->take(), "") << "no progress of a run that has ended";
  hub.publish("progress", {{"progress", {{"run", 2}, {"step", "s1"}}}});
  EXPECT_NE(hub.subscribe()->take().find("\"run\":2"), std::string::npos);
}

class LiveTest : public testing::ApiServerTest {};

TEST_F(LiveTest, StreamsPublishedEventsInOrder) {
  live = std::make_shared<LiveHub>();
  start();
  SseReader r(server->port(), "/api/v1/live");
  ASSERT_TRUE(r.contains("\r\n\r\n", 5s));
  EXPECT_EQ(r.text.rfind("HTTP/1.1 200 OK\r\n", 0), 0u) << r.text;
  EXPECT_NE(r.text.find("Content-Type: text/event-stream"), std::string::npos) << r.text;
  ASSERT_TRUE(testing::eventually([&] { return live->stats().subscribers == 1; }, 2s));
  std::thread pub([&] {
    for (int i = 0; i < 200; ++i) {
      live->publish(i % 2 ? "samples" : "progress", {{"i", i}});
      if (i % 50 == 0) std::this_thread::sleep_for(10ms);
    }
  });
  pub.join();
  ASSERT_TRUE(r.read_until([](const std::string& t) { return parse_events(t).size() >= 200; }, 5s)) << r.text;
  const auto ev = parse_events(r.text);
  for (int i = 0; i < 200; ++i) {
    EXPECT_EQ(ev[i].id, std::to_string(i + 1));
    EXPECT_EQ(ev[i].event, i % 2 ? "samples" : "progress");
    EXPECT_EQ(nlohmann::json::parse(ev[i].data)["i"], i);
  }
  // The client leaving ends its subscription.
  r.close();
  EXPECT_TRUE(testing::eventually(
      [&] {
        live->publish("progress", {});  // a write notices the closed socket at the latest
        return live->stats().subscribers == 0;
      },
      5s));
}

TEST_F(LiveTest, HeartbeatsWhileQuiet) {
  live = std::make_shared<LiveHub>(LiveHubOptions{.heartbeat = 100ms});
  start();
  SseReader r(server->port(), "/api/v1/live");
  ASSERT_TRUE(r.read_until([](const std::string& t) { return count_of(t, ": heartbeat\n\n") >= 3; }, 3s))
      << r.text;
  EXPECT_TRUE(parse_events(r.text).empty());
}

TEST_F(LiveTest, ShutdownClosesTheStreamCleanly) {
  live = std::make_shared<LiveHub>();
  start();
  SseReader r(server->port(), "/api/v1/live");
  ASSERT_TRUE(r.contains("\r\n\r\n", 5s));
  live->publish("state", {{"status", "running"}});
  ASSERT_TRUE(r.contains("event: state", 5s));
  const auto t0 = std::chrono::steady_clock::now();
  server->stop();
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 2s) << "a live client does not hold up the shutdown";
  EXPECT_TRUE(r.contains("event: shutdown\n", 2s)) << r.text;
  r.read_until([](const std::string&) { return false; }, 2s);
  EXPECT_TRUE(r.eof);
}

TEST_F(LiveTest, ASlowSubscriberNeverBlocksThePublisher) {
  live = std::make_shared<LiveHub>(LiveHubOptions{.queue_limit = 64});
  start();
  SseReader slow(server->port(), "/api/v1/live");  // never reads until the end
  ASSERT_TRUE(testing::eventually([&] { return live->stats().subscribers == 1; }, 2s));
  const std::string payload(1000, 'x');
  // What publishing costs without any waiting: building and serialising the same events. On a
  // loaded machine (or under a sanitizer) both take longer, so the bound scales with it.
  const auto b0 = std::chrono::steady_clock::now();
  std::size_t bytes = 0;
  for (int i = 0; i < 20000; ++i) bytes += nlohmann::json{{"i", i}, {"pad", payload}}.dump().size();
  const auto baseline = std::chrono::steady_clock::now() - b0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < 20000; ++i) live->publish("samples", {{"i", i}, {"pad", payload}});  // ~20 MB
  const auto took = std::chrono::steady_clock::now() - t0;
  EXPECT_GT(bytes, 20'000'000u);
  EXPECT_LT(took, 3s + 6 * baseline) << "publishing waited for the client (serialising alone took "
                                     << std::chrono::duration<double>(baseline).count() << " s)";
  EXPECT_GT(live->stats().dropped, 0u) << "the socket buffers cannot hold 20 MB: the oldest were dropped";
  EXPECT_TRUE(slow.contains("event: dropped\ndata: {\"dropped\":", 10s));
  EXPECT_TRUE(slow.contains("\"i\":19999", 10s)) << "the newest event arrives";
}

TEST_F(LiveTest, SubscriberLimitAndAuth) {
  live = std::make_shared<LiveHub>(LiveHubOptions{.max_subscribers = 1});
  auth.enabled = true;
  auth.tokens = {{"v", Role::viewer, core::sha256("tok")}};
  start();
  SseReader none(server->port(), "/api/v1/live");
  ASSERT_TRUE(none.contains("\r\n\r\n", 5s));
  EXPECT_EQ(none.text.rfind("HTTP/1.1 401", 0), 0u) << none.text;
  SseReader first(server->port(), "/api/v1/live", "Authorization: Bearer tok\r\n");
  ASSERT_TRUE(first.contains("\r\n\r\n", 5s));
  EXPECT_EQ(first.text.rfind("HTTP/1.1 200", 0), 0u) << first.text;
  client->set_bearer_token("tok");
  const auto second = client->get("/api/v1/live");
  EXPECT_EQ(second.status, 503);
  EXPECT_EQ(testing::error_of(second)["code"], "unavailable");
  EXPECT_EQ(client->get("/api/v1/live?x=1").status, 400);
}

}  // namespace
}  // namespace fogrig::web
