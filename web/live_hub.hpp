// A small publish/subscribe hub for the live stream (GET /api/v1/live, server-sent events).
//
//   auto hub = std::make_shared<web::LiveHub>();
//   hub->publish("progress", {{"fraction", 0.5}});          // any thread; never blocks on a client
//   auto sub = hub->subscribe([] { /* wake the writer */ }); // a connection
//   std::string text = sub->take();                          // "id: 1\nevent: progress\ndata: {...}\n\n"
//
// Each subscriber has a bounded queue (`queue_limit` events): when it is full the oldest event
// is dropped and counted, so a slow client never holds up a publisher (the acquisition, the
// engine). The next take() then starts with an `event: dropped` whose data is
// {"dropped": n} (events lost since the last take). Publishing costs one short lock per
// subscriber and, when a subscriber's queue goes from empty to non-empty, one call of its
// wake function (which must be cheap and thread-safe: the server posts to the connection's
// strand). Events get increasing ids (the SSE `id:` field).
//
// Thread-safe. close() ends every subscription (the server then writes the closing event).
#pragma once

#include <atomic>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "web/http.hpp"

namespace fogrig::web {

struct LiveHubOptions {
  std::size_t queue_limit = 512;                // events per subscriber before the oldest is dropped
  std::size_t max_subscribers = 32;             // more: 503
  std::chrono::milliseconds heartbeat{15'000};  // an SSE comment after this long without data
};

struct LiveHubStats {
  std::uint64_t published = 0;  // events published
  std::uint64_t dropped = 0;    // events dropped from full subscriber queues (all subscribers)
  std::size_t subscribers = 0;
};

class LiveHub {
 public:
  explicit LiveHub(LiveHubOptions options = {});
  LiveHub(const LiveHub&) = delete;
  LiveHub& operator=(const LiveHub&) = delete;

  class Subscription : public StreamSource {
   public:
    // StreamSource (web/http.hpp)
    void start(std::function<void()> wake) override;
    std::string take() override;
    std::string heartbeat() override { return ": heartbeat\n\n"; }
    std::string closing() override { return "event: shutdown\ndata: {}\n\n"; }
    bool finished() const override;
    std::chrono::milliseconds heartbeat_interval() const override { return heartbeat_; }

    std::uint64_t dropped() const;  // events this subscriber lost so far

   private:
    friend class LiveHub;
    struct Item {
      std::uint64_t id;
      std::shared_ptr<const std::string> text;  // the formatted SSE event, shared by subscribers
    };
    void push(const Item& item, std::size_t limit, std::atomic<std::uint64_t>& hub_dropped);
    void close();

    mutable std::mutex mu_;
    std::deque<Item> queue_;
    std::function<void()> wake_;
    bool wake_pending_ = false;
    bool closed_ = false;
    std::uint64_t dropped_total_ = 0, dropped_unreported_ = 0;
    std::chrono::milliseconds heartbeat_{15'000};
  };

  // Throws HttpError 503 when max_subscribers are connected. A new subscription starts with the
  // latest "progress" event of the run in progress (its original id), so a client that connects
  // in the middle of a long step sees where the run is at once; a "state" event (a run's final
  // status) ends that run's replay.
  std::shared_ptr<Subscription> subscribe();
  void publish(const std::string& type, const nlohmann::json& data);
  void close();  // ends every subscription; later subscribe() calls get a finished one
  LiveHubStats stats() const;

 private:
  LiveHubOptions opt_;
  mutable std::mutex mu_;
  std::vector<std::weak_ptr<Subscription>> subs_;
  bool closed_ = false;
  std::uint64_t next_id_ = 0;
  std::optional<Subscription::Item> last_progress_;  // replayed to new subscribers
  std::atomic<std::uint64_t> published_{0}, dropped_{0};
};

}  // namespace fogrig::web
