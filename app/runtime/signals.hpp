// SIGINT/SIGTERM (and SIGHUP) for the mains: blocks the signals in every thread (construct it
// before any thread starts) and lets one thread wait for them.
// SIGHUP does not end the wait: it calls the hang-up handler (fogrigd and the demo reload their
// TLS certificate there) on the waiting thread, or is ignored without one.
#pragma once

#include <chrono>
#include <csignal>
#include <functional>

namespace fogrig::app {

class SignalWatcher {
 public:
  SignalWatcher();
  ~SignalWatcher();
  // Called on the waiting thread for each SIGHUP; set it before waiting.
  void on_hangup(std::function<void()> handler) { hangup_ = std::move(handler); }
  // Waits until SIGINT or SIGTERM arrives.
  void wait();
  // Waits at most `timeout`; true when SIGINT/SIGTERM arrived (now or before). A SIGHUP is
  // handled and ends the wait early with false.
  bool wait_for(std::chrono::milliseconds timeout);
  bool triggered() const { return triggered_; }

 private:
  void handle(int sig);
  sigset_t set_{};
  sigset_t old_{};
  volatile bool triggered_ = false;
  std::function<void()> hangup_;
};

}  // namespace fogrig::app
