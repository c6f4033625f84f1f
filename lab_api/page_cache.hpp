// lab serve's answers kept between changes of the lab store (lab::LabChangeListener): the run
// list is what every open operator page asks for every few seconds, and it changes only when a
// rig's upload writes runs. A page is served from memory while the listener's generation is the
// one it was read under (and it is younger than max_age, a bound on how stale an answer can be
// should the listener's connection die unnoticed: its heartbeat finds that within a few
// seconds); otherwise it is read again. With the listener not listening nothing is kept.
//
// A page read while a change arrived is returned but not kept (its generation moved). At most
// max_pages pages are kept; a new one past that drops every page (a change drops them all
// anyway). Thread-safe; `make` runs outside the lock, so concurrent misses read the store
// concurrently.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <unordered_map>

namespace fogrig::lab {
class LabChangeListener;
}

namespace fogrig::lab_api {

class PageCache {
 public:
  struct Options {
    std::size_t max_pages = 256;
    std::chrono::milliseconds max_age{10'000};
  };
  struct Stats {
    std::uint64_t hits = 0, misses = 0;
    std::size_t pages = 0;
  };
  // listener: may be null (nothing is kept); must outlive the cache.
  PageCache(const lab::LabChangeListener* listener, Options options);

  // The page of `key`: kept, or made by `make` (whose exceptions pass through; nothing kept).
  std::string get(const std::string& key, const std::function<std::string()>& make);
  Stats stats() const;

 private:
  struct Page {
    std::string body;
    std::uint64_t generation = 0;
    std::chrono::steady_clock::time_point made;
  };
  const lab::LabChangeListener* listener_;
  Options opt_;
  mutable std::mutex mu_;
  std::unordered_map<std::string, Page> pages_;
  std::uint64_t kept_generation_ = 0;  // of every page in pages_
  std::uint64_t hits_ = 0, misses_ = 0;
};

}  // namespace fogrig::lab_api
