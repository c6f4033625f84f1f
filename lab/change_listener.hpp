// Knows when the lab store's runs changed, so that a reader can keep what it read until the
// next change (lab serve's run-list pages: lab_api/page_cache.hpp).
//
// A thread of its own holds one connection that LISTENs on kRunsChangedChannel; lab schema 5's
// trigger notifies it at the commit of every statement that writes runs, whoever writes (a push,
// the daemon's uploader, SQL by hand). PostgreSQL hands a notification out only once the
// transaction that sent it is visible to new snapshots, so:
//
//   generation() counts the changes seen, plus one at every (re)connection (what changed while
//   nobody listened is unknown). An answer read from the store after generation() returned g is
//   current for as long as generation() still returns g.
//   listening() is false until the first LISTEN is in place and whenever the connection is down:
//   generation() then says nothing, and a reader must read the store.
//
// A connection that dies without a word (a server that hangs, a cable pulled) is found by a
// heartbeat (SELECT 1 every heartbeat_ms, answered within io_timeout_ms); a lost connection is
// retried every retry_ms. Thread-safe; the destructor stops the thread within about 100 ms.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

namespace fogrig::lab {

class PgConnection;

class LabChangeListener {
 public:
  struct Options {
    int heartbeat_ms = 2000;
    int io_timeout_ms = 3000;
    int retry_ms = 1000;
  };
  struct Status {
    bool listening = false;
    std::uint64_t generation = 0;
    std::uint64_t notifications = 0;  // received since the start
    std::uint64_t connections = 0;    // LISTENs put in place (1 + reconnections)
    std::string last_error;           // of the last lost connection or failed attempt
  };

  explicit LabChangeListener(std::string conninfo, Options options);
  explicit LabChangeListener(std::string conninfo) : LabChangeListener(std::move(conninfo), Options{}) {}
  ~LabChangeListener();
  LabChangeListener(const LabChangeListener&) = delete;
  LabChangeListener& operator=(const LabChangeListener&) = delete;

  std::uint64_t generation() const { return generation_.load(std::memory_order_acquire); }
  bool listening() const { return listening_.load(std::memory_order_acquire); }
  Status status() const;
  // Waits until listening(); false at the timeout (a start-up that wants the cache at once).
  bool wait_listening(std::chrono::milliseconds timeout) const;

 private:
  void run();
  void listen_until_lost();

  std::string conninfo_;
  Options opt_;
  std::atomic<bool> stopping_{false};
  std::atomic<bool> listening_{false};
  std::atomic<std::uint64_t> generation_{0};
  std::atomic<std::uint64_t> notifications_{0};
  std::atomic<std::uint64_t> connections_{0};
  mutable std::mutex mu_;
  mutable std::condition_variable cv_;  // listening_ set, or stopping_
  std::string last_error_;              // under mu_
  PgConnection* current_ = nullptr;     // under mu_: the thread's connection while it has one
  std::thread thread_;
};

}  // namespace fogrig::lab
