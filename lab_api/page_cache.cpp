#include "lab_api/page_cache.hpp"

#include "lab/change_listener.hpp"

namespace fogrig::lab_api {

PageCache::PageCache(const lab::LabChangeListener* listener, Options options)
    : listener_(listener), opt_(options) {}

std::string PageCache::get(const std::string& key, const std::function<std::string()>& make) {
  const bool live = listener_ && listener_->listening();
  const std::uint64_t generation = live ? listener_->generation() : 0;
  const auto now = std::chrono::steady_clock::now();
  if (live) {
    std::lock_guard lk(mu_);
    const auto it = pages_.find(key);
    if (it != pages_.end() && it->second.generation == generation && now - it->second.made < opt_.max_age) {
      ++hits_;
      return it->second.body;
    }
  }
  std::string body = make();
  std::lock_guard lk(mu_);
  ++misses_;
  // Kept only when no change came while it was read: the store may have answered either side of it.
  if (live && listener_->listening() && listener_->generation() == generation) {
    if (generation != kept_generation_) {  // every page kept is of an older list
      pages_.clear();
      kept_generation_ = generation;
    }
    if (pages_.size() >= opt_.max_pages && pages_.find(key) == pages_.end()) pages_.clear();
    pages_[key] = Page{body, generation, now};
  }
  return body;
}

PageCache::Stats PageCache::stats() const {
  std::lock_guard lk(mu_);
  return {hits_, misses_, pages_.size()};
}

}  // namespace fogrig::lab_api
