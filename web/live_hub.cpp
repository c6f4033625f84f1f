#include "web/live_hub.hpp"

#include <fmt/format.h>

#include <algorithm>

namespace fogrig::web {

LiveHub::LiveHub(LiveHubOptions options) : opt_(options) {
  if (opt_.queue_limit < 1) opt_.queue_limit = 1;
}

void LiveHub::Subscription::start(std::function<void()> wake) {
  bool call = false;
  {
    std::lock_guard lk(mu_);
    wake_ = std::move(wake);
    call = !queue_.empty() || closed_;
    wake_pending_ = call;
  }
  if (call && wake_) wake_();
}

void LiveHub::Subscription::push(const Item& item, std::size_t limit,
                                 std::atomic<std::uint64_t>& hub_dropped) {
  std::function<void()> wake;
  {
    std::lock_guard lk(mu_);
    if (closed_) return;
    queue_.push_back(item);
    while (queue_.size() > limit) {
      queue_.pop_front();
      ++dropped_total_;
      ++dropped_unreported_;
      ++hub_dropped;
    }
    if (!wake_pending_ && wake_) {
      wake_pending_ = true;
      wake = wake_;
    }
  }
  if (wake) wake();
}

std::string LiveHub::Subscription::take() {
  std::deque<Item> items;
  std::uint64_t dropped = 0;
  {
    std::lock_guard lk(mu_);
    items.swap(queue_);
    dropped = dropped_unreported_;
    dropped_unreported_ = 0;
    wake_pending_ = false;
  }
  std::string out;
  if (dropped > 0) out += fmt::format("event: dropped\ndata: {{\"dropped\":{}}}\n\n", dropped);
  for (const auto& it : items) out += *it.text;
  return out;
}

bool LiveHub::Subscription::finished() const {
  std::lock_guard lk(mu_);
  return closed_ && queue_.empty();
}

std::uint64_t LiveHub::Subscription::dropped() const {
  std::lock_guard lk(mu_);
  return dropped_total_;
}

void LiveHub::Subscription::close() {
  std::function<void()> wake;
  {
    std::lock_guard lk(mu_);
    if (closed_) return;
    closed_ = true;
    if (!wake_pending_ && wake_) {
      wake_pending_ = true;
      wake = wake_;
    }
  }
  if (wake) wake();
}

std::shared_ptr<LiveHub::Subscription> LiveHub::subscribe() {
  auto sub = std::make_shared<Subscription>();
  sub->heartbeat_ = opt_.heartbeat;
  std::lock_guard lk(mu_);
  subs_.erase(std::remove_if(subs_.begin(), subs_.end(), [](const auto& w) { return w.expired(); }),
              subs_.end());
  if (closed_) {
    sub->closed_ = true;
    return sub;
  }
  if (subs_.size() >= opt_.max_subscribers)
    throw HttpError(503, "unavailable",
                    fmt::format("the live stream has its maximum of {} subscribers", opt_.max_subscribers));
  if (last_progress_) sub->queue_.push_back(*last_progress_);
  subs_.push_back(sub);
  return sub;
}

void LiveHub::publish(const std::string& type, const nlohmann::json& data) {
  std::vector<std::shared_ptr<Subscription>> subs;
  Subscription::Item item{};
  {
    std::lock_guard lk(mu_);
    if (closed_) return;
    item.id = ++next_id_;
    ++published_;
    subs.reserve(subs_.size());
    for (auto it = subs_.begin(); it != subs_.end();) {
      if (auto s = it->lock()) {
        subs.push_back(std::move(s));
        ++it;
      } else {
        it = subs_.erase(it);
      }
    }
  }
  const bool progress = type == "progress";
  if (type == "state") {
    std::lock_guard lk(mu_);
    last_progress_.reset();
  }
  if (subs.empty() && !progress) return;
  item.text = std::make_shared<const std::string>(
      fmt::format("id: {}\nevent: {}\ndata: {}\n\n", item.id, type,
                  data.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)));
  if (progress) {
    std::lock_guard lk(mu_);
    if (!last_progress_ || last_progress_->id < item.id) last_progress_ = item;
  }
  for (auto& s : subs) s->push(item, opt_.queue_limit, dropped_);
}

void LiveHub::close() {
  std::vector<std::shared_ptr<Subscription>> subs;
  {
    std::lock_guard lk(mu_);
    closed_ = true;
    for (auto& w : subs_)
      if (auto s = w.lock()) subs.push_back(std::move(s));
    subs_.clear();
  }
  for (auto& s : subs) s->close();
}

LiveHubStats LiveHub::stats() const {
  std::lock_guard lk(mu_);
  std::size_t n = 0;
  for (const auto& w : subs_) n += w.expired() ? 0 : 1;
  return {published_.load(), dropped_.load(), n};
}

}  // namespace fogrig::web
