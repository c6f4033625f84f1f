#include "app/runtime/signals.hpp"

#include <pthread.h>

#include <cerrno>
#include <ctime>

namespace fogrig::app {

SignalWatcher::SignalWatcher() {
  sigemptyset(&set_);
  sigaddset(&set_, SIGINT);
  sigaddset(&set_, SIGTERM);
  sigaddset(&set_, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &set_, &old_);
}

SignalWatcher::~SignalWatcher() {
  // A SIGHUP still pending must not end the process (its default action) once unblocked.
  timespec zero{};
  sigset_t hup;
  sigemptyset(&hup);
  sigaddset(&hup, SIGHUP);
  while (sigtimedwait(&hup, nullptr, &zero) == SIGHUP) {
  }
  pthread_sigmask(SIG_SETMASK, &old_, nullptr);
}

void SignalWatcher::handle(int sig) {
  if (sig == SIGHUP) {
    if (hangup_) hangup_();
    return;
  }
  triggered_ = true;
}

void SignalWatcher::wait() {
  while (!triggered_) {
    int sig = 0;
    if (sigwait(&set_, &sig) == 0) handle(sig);
  }
}

bool SignalWatcher::wait_for(std::chrono::milliseconds timeout) {
  if (triggered_) return true;
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(timeout.count() / 1000);
  ts.tv_nsec = static_cast<long>((timeout.count() % 1000) * 1000000);
  const int sig = sigtimedwait(&set_, nullptr, &ts);
  if (sig > 0) handle(sig);
  return triggered_;
}

}  // namespace fogrig::app
