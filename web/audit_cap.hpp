// Bounds what a flood of refused requests can write to the audit trail (docs/api.md "Tokens, who
// am I, audit"). A changing request refused by the authorisation (401, 403, 429) is recorded one
// by one up to `per_window` times per client address in a window of `window` (from that
// address's first refusal); the rest of the window are counted, and when the window has passed
// their number, first and last time become one summary entry. Every refusal is thus accounted
// for, in at most per_window + 1 rows per address and window. Accepted requests are not capped.
// At most `max_clients` addresses are tracked; refusals from further addresses share one window
// under the name "(other addresses)".
//
// Pure bookkeeping (the caller passes the time and writes the entries). Thread-safe.
#pragma once

#include <atomic>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <vector>

namespace fogrig::web {

class AuditCap {
 public:
  using Clock = std::chrono::system_clock;
  struct Options {
    std::size_t per_window = 20;
    std::chrono::seconds window{60};
    std::size_t max_clients = 4096;
  };
  // The refusals of one address and window that were counted, not recorded.
  struct Suppressed {
    std::string client;
    std::uint64_t count = 0;
    Clock::time_point first;  // the first and the last refusal not recorded
    Clock::time_point last;
  };

  explicit AuditCap(Options options) : opt_(options) {}

  // A refusal from `client` at `now`: true = record it, false = counted in its window's summary.
  // `ended` receives the summaries of windows that `now` has closed for this client.
  bool admit(const std::string& client, Clock::time_point now, std::vector<Suppressed>& ended);
  // The summaries of every window that has ended by `now` (removed from the cap).
  std::vector<Suppressed> take_ended(Clock::time_point now);
  // Every summary, ended or not (at shutdown).
  std::vector<Suppressed> take_all();
  const Options& options() const { return opt_; }

 private:
  struct Window {
    Clock::time_point start;
    std::size_t recorded = 0;
    Suppressed suppressed;
  };
  // Removes the windows `now` has closed; their summaries (if any) go to `out`. Under mu_.
  void sweep_locked(Clock::time_point now, std::vector<Suppressed>& out);

  Options opt_;
  std::mutex mu_;
  std::map<std::string, Window> windows_;
  std::atomic<std::size_t> pending_{0};  // windows with suppressed refusals (a cheap check)
};

}  // namespace fogrig::web
