#include "lab/change_listener.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <exception>

#include "lab/lab_schema.hpp"
#include "lab/pg.hpp"

namespace fogrig::lab {

namespace {
constexpr int kSliceMs = 100;  // how often the thread looks at stopping_
}

LabChangeListener::LabChangeListener(std::string conninfo, Options options)
    : conninfo_(std::move(conninfo)), opt_(options), thread_([this] { run(); }) {}

LabChangeListener::~LabChangeListener() {
  {
    std::lock_guard lk(mu_);
    stopping_ = true;
    if (current_) current_->interrupt();  // its wait ends now, not at the next slice
  }
  cv_.notify_all();
  thread_.join();
}

LabChangeListener::Status LabChangeListener::status() const {
  Status s;
  s.listening = listening();
  s.generation = generation();
  s.notifications = notifications_.load();
  s.connections = connections_.load();
  std::lock_guard lk(mu_);
  s.last_error = last_error_;
  return s;
}

bool LabChangeListener::wait_listening(std::chrono::milliseconds timeout) const {
  std::unique_lock lk(mu_);
  return cv_.wait_for(lk, timeout, [&] { return listening() || stopping_.load(); }) && listening();
}

void LabChangeListener::run() {
  while (!stopping_) {
    try {
      listen_until_lost();
    } catch (const std::exception& e) {  // LabError mostly; anything else is retried alike
      std::lock_guard lk(mu_);
      if (!stopping_ && last_error_ != e.what()) spdlog::warn("lab serve: change listener: {}", e.what());
      last_error_ = e.what();
    }
    // Whatever changed from now until the next LISTEN is unknown: a new generation, and nobody
    // may trust one until then.
    listening_ = false;
    generation_.fetch_add(1, std::memory_order_acq_rel);
    std::unique_lock lk(mu_);
    cv_.wait_for(lk, std::chrono::milliseconds(opt_.retry_ms), [&] { return stopping_.load(); });
  }
}

void LabChangeListener::listen_until_lost() {
  PgTimeouts t;
  t.connect_timeout_s = std::max(1, opt_.io_timeout_ms / 1000);
  t.io_timeout_ms = opt_.io_timeout_ms;
  t.cancel = &stopping_;
  PgConnection pg(conninfo_, t);
  {
    std::lock_guard lk(mu_);
    if (stopping_) return;
    current_ = &pg;
  }
  struct Forget {
    LabChangeListener& l;
    ~Forget() {
      std::lock_guard lk(l.mu_);
      l.current_ = nullptr;
    }
  } forget{*this};
  pg.exec(fmt::format("LISTEN {}", kRunsChangedChannel), "listening for changes of the runs");
  pg.notifications(0, "listening for changes of the runs");  // none can be ours yet
  connections_.fetch_add(1);
  generation_.fetch_add(1, std::memory_order_acq_rel);
  {
    std::lock_guard lk(mu_);
    listening_ = true;
  }
  cv_.notify_all();
  spdlog::info("lab serve: change listener: listening for changes of the runs");
  auto next_beat = std::chrono::steady_clock::now() + std::chrono::milliseconds(opt_.heartbeat_ms);
  while (!stopping_) {
    std::size_t seen = pg.notifications(kSliceMs, "waiting for changes of the runs").size();
    if (std::chrono::steady_clock::now() >= next_beat) {
      pg.exec("SELECT 1", "the change listener's heartbeat");
      seen += pg.notifications(0, "the change listener's heartbeat").size();
      next_beat = std::chrono::steady_clock::now() + std::chrono::milliseconds(opt_.heartbeat_ms);
    }
    if (seen > 0) {
      notifications_.fetch_add(seen);
      generation_.fetch_add(1, std::memory_order_acq_rel);
    }
  }
}

}  // namespace fogrig::lab
