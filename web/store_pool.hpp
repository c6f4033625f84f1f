// Internal to web/: a pool of (RunStore, SampleReader) pairs on one database file (each with a
// UnitStore and an AcceptanceStore opened when a request first needs one).
//
// RunStore owns one SQLite connection and is not thread-safe; a request leases a pair for its
// duration, so concurrent requests never share a connection and no request waits for another.
// Returned pairs are kept for reuse (at most max_idle; the rest are closed). The sample readers
// share one storage::SummaryCache. Thread-safe.
#pragma once

#include <cstddef>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "storage/acceptance_store.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "storage/unit_store.hpp"

namespace fogrig::web {

class StorePool {
 public:
  struct Stores {
    Stores(const std::string& path, std::shared_ptr<storage::SummaryCache> cache)
        : runs(path), samples(path, std::move(cache)) {}
    storage::RunStore runs;
    storage::SampleReader samples;
    std::unique_ptr<storage::UnitStore> units;              // opened on first use (GET /api/v1/units)
    std::unique_ptr<storage::AcceptanceStore> acceptances;  // likewise (GET /api/v1/acceptances)
  };

  class Lease {
   public:
    Lease(StorePool& pool, std::unique_ptr<Stores> stores) : pool_(&pool), stores_(std::move(stores)) {}
    ~Lease() {
      if (stores_) pool_->give_back(std::move(stores_));
    }
    Lease(Lease&& other) noexcept = default;
    Lease(const Lease&) = delete;
    Lease& operator=(const Lease&) = delete;
    Lease& operator=(Lease&&) = delete;
    storage::RunStore& runs() { return stores_->runs; }
    storage::SampleReader& samples() { return stores_->samples; }
    storage::UnitStore& units() {
      if (!stores_->units) stores_->units = std::make_unique<storage::UnitStore>(pool_->path());
      return *stores_->units;
    }
    storage::AcceptanceStore& acceptances() {
      if (!stores_->acceptances)
        stores_->acceptances = std::make_unique<storage::AcceptanceStore>(pool_->path());
      return *stores_->acceptances;
    }

   private:
    StorePool* pool_;
    std::unique_ptr<Stores> stores_;
  };

  // The pairs share one cache of chunk summaries (decimated reads of long runs from memory).
  StorePool(std::string db_path, std::size_t max_idle)
      : path_(std::move(db_path)), max_idle_(max_idle), cache_(std::make_shared<storage::SummaryCache>()) {}

  // Reuses an idle pair or opens a new one (throws storage::StorageError on failure).
  Lease lease() {
    {
      std::lock_guard lock(mutex_);
      if (!idle_.empty()) {
        auto s = std::move(idle_.back());
        idle_.pop_back();
        return Lease(*this, std::move(s));
      }
    }
    return Lease(*this, std::make_unique<Stores>(path_, cache_));
  }

  const std::string& path() const { return path_; }

 private:
  void give_back(std::unique_ptr<Stores> s) {
    std::lock_guard lock(mutex_);
    if (idle_.size() < max_idle_) idle_.push_back(std::move(s));
  }

  std::string path_;
  std::size_t max_idle_;
  std::shared_ptr<storage::SummaryCache> cache_;
  std::mutex mutex_;
  std::vector<std::unique_ptr<Stores>> idle_;
};

}  // namespace fogrig::web
