#include "lab/uploader.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <ctime>
#include <stdexcept>

#include "lab/pg.hpp"

namespace fogrig::lab {
namespace {

using Clock = std::chrono::system_clock;

nlohmann::json iso(const std::optional<Clock::time_point>& t) {
  if (!t) return nullptr;
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(t->time_since_epoch()).count();
  const std::time_t secs = static_cast<std::time_t>(ms / 1000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  return fmt::format("{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z", tm.tm_year + 1900, tm.tm_mon + 1,
                     tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(ms % 1000));
}

}  // namespace

std::chrono::milliseconds backoff_delay(int failures, std::chrono::milliseconds min,
                                        std::chrono::milliseconds max) {
  if (failures < 1) return std::chrono::milliseconds(0);
  auto d = min;
  for (int i = 1; i < failures && d < max; ++i) d *= 2;
  return d < max ? d : max;
}

nlohmann::json UploaderStatus::to_json() const {
  nlohmann::json j = {{"enabled", enabled}};
  if (!enabled) return j;
  j["rig_id"] = rig_id;
  j["lab_id"] = lab_id.empty() ? nlohmann::json(nullptr) : nlohmann::json(lab_id);
  j["connected"] = connected;
  j["last_upload"] = iso(last_upload);
  j["last_error"] = last_error.empty()
                        ? nlohmann::json(nullptr)
                        : nlohmann::json{{"message", last_error}, {"time", iso(last_error_at)}};
  j["backlog"] = backlog ? nlohmann::json{{"rows", backlog->rows}, {"chunk_bytes", backlog->chunk_bytes}}
                         : nlohmann::json(nullptr);
  j["pushed"] = {{"rows_sent", rows_sent},
                 {"rows_written", rows_written},
                 {"chunk_bytes_sent", chunk_bytes_sent},
                 {"batches", batches}};
  j["consecutive_failures"] = consecutive_failures;
  j["errors_total"] = errors_total;
  j["next_attempt"] = iso(next_attempt);
  return j;
}

LabUploader::LabUploader(UploaderOptions options) : opt_(std::move(options)) {
  check_rig_id(opt_.push.rig_id);
  if (opt_.push.statement_timeout_ms <= 0) opt_.push.statement_timeout_ms = 120'000;
  opt_.push.timeouts.cancel = &cancel_;
  status_.enabled = true;
  status_.rig_id = opt_.push.rig_id;
  thread_ = std::thread([this] { run(); });
}

LabUploader::~LabUploader() { stop(); }

void LabUploader::stop() {
  {
    std::lock_guard lk(mu_);
    stopping_ = true;
    cancel_ = true;
    if (pusher_) pusher_->interrupt();  // a batch in flight fails at once
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

UploaderStatus LabUploader::status() const {
  std::lock_guard lk(mu_);
  return status_;
}

bool LabUploader::wait(std::chrono::milliseconds d) {
  std::unique_lock lk(mu_);
  cv_.wait_for(lk, d, [this] { return stopping_ || poked_; });
  poked_ = false;
  return !stopping_;
}

bool LabUploader::flush(std::chrono::milliseconds timeout) {
  std::unique_lock lk(mu_);
  const std::int64_t target = rounds_started_ + 1;
  poked_ = true;
  cv_.notify_all();
  return cv_.wait_for(lk, timeout, [&] { return stopping_ || last_clean_round_ >= target; }) && !stopping_;
}

void LabUploader::record_success(const PushStats& s) {
  std::lock_guard lk(mu_);
  for (const auto& [name, c] : s.tables) {
    status_.rows_sent += c.sent;
    status_.rows_written += c.written;
  }
  status_.chunk_bytes_sent += s.chunk_bytes_sent;
  status_.batches += s.batches;
  status_.last_upload = Clock::now();
  status_.consecutive_failures = 0;
  status_.next_attempt.reset();
}

void LabUploader::record_failure(const std::string& message) {
  std::lock_guard lk(mu_);
  status_.connected = false;
  status_.last_error = message;
  status_.last_error_at = Clock::now();
  ++status_.consecutive_failures;
  ++status_.errors_total;
  status_.next_attempt =
      Clock::now() + backoff_delay(status_.consecutive_failures, opt_.backoff_min, opt_.backoff_max);
}

// The backlog through the pusher (its own connection), or from the rig database alone when
// there is none; a failure here only leaves the last value.
void LabUploader::refresh_backlog(LabPusher* p) {
  try {
    std::string lab;
    {
      std::lock_guard lk(mu_);
      lab = status_.lab_id;
    }
    const Backlog b = p ? p->backlog() : rig_backlog(opt_.db_path, lab, opt_.push.rig_id);
    std::lock_guard lk(mu_);
    status_.backlog = b;
  } catch (const std::exception& e) {
    spdlog::debug("lab uploader: backlog: {}", e.what());
  }
}

void LabUploader::run() {
  std::unique_ptr<LabPusher> pusher;
  auto drop = [&] {
    {
      std::lock_guard lk(mu_);
      pusher_ = nullptr;
    }
    pusher.reset();
  };
  refresh_backlog(nullptr);
  bool was_failing = false;
  bool in_round = false;  // the last batch said `more`: the same round goes on
  std::int64_t round = 0;
  for (;;) {
    {
      std::lock_guard lk(mu_);
      if (stopping_) break;
      if (!in_round) round = ++rounds_started_;
    }
    try {
      if (!pusher) {
        auto p = std::make_unique<LabPusher>(opt_.db_path, opt_.conninfo, opt_.push);
        std::lock_guard lk(mu_);
        if (stopping_) break;
        pusher = std::move(p);
        pusher_ = pusher.get();
        status_.connected = true;
        status_.lab_id = pusher->lab_id();
      }
      const PushStats s = pusher->push_batch();
      record_success(s);
      if (was_failing) spdlog::info("lab uploader: uploading again to the lab store");
      was_failing = false;
      in_round = s.more;
      refresh_backlog(pusher.get());
      if (s.more) continue;
      {
        std::lock_guard lk(mu_);
        last_clean_round_ = round;
      }
      cv_.notify_all();
      if (!wait(opt_.interval)) break;
    } catch (const std::exception& e) {
      drop();
      bool stopping;
      {
        std::lock_guard lk(mu_);
        stopping = stopping_;
      }
      if (stopping) break;  // the interrupted batch: not an error of the lab
      in_round = false;
      // The backlog first: a reader who sees the error sees the backlog it left (a test read the
      // error beside the backlog of the last success, under TSan).
      refresh_backlog(nullptr);
      record_failure(e.what());
      const int n = status().consecutive_failures;
      if (!was_failing || n % 10 == 0)
        spdlog::warn("lab uploader: {} (failure {}, retrying in {} ms)", e.what(), n,
                     backoff_delay(n, opt_.backoff_min, opt_.backoff_max).count());
      was_failing = true;
      if (!wait(backoff_delay(n, opt_.backoff_min, opt_.backoff_max))) break;
    }
  }
  drop();
  std::lock_guard lk(mu_);
  status_.connected = false;
}

}  // namespace fogrig::lab
