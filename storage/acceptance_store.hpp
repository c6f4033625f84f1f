// Stored acceptances (docs/acceptance.md "The record"): one row per judgement of a unit against
// a specification sheet, in the `acceptances` table of the run database.
//
// An AcceptanceStore owns one SQLite connection on the file (migrating it on open, as RunStore
// does); calls serialise on an internal mutex. add() writes the row and its record in one
// transaction and sets the record's "id" and "created_at" to the row's. Errors throw
// StorageError (storage/run_store.hpp); a bad outcome or a record that is not an object throws
// std::invalid_argument before anything is written.
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace fogrig::storage {

// clang-tidy 14 flags the implicit members of an aggregate holding nlohmann::json; they do not throw.
// NOLINTNEXTLINE(bugprone-exception-escape)
struct NewAcceptance {
  std::string unit_serial;
  std::string spec_name;
  std::string spec_version;
  std::string spec_sha256;
  std::string spec_text;  // the sheet's exact bytes (its SHA-256 is spec_sha256)
  std::string decision_rule;
  std::string outcome;  // pass | fail | error
  std::vector<std::int64_t> runs;
  nlohmann::json record;  // the acceptance record (an object)
  std::string authorised_by;
};

// clang-tidy 14 flags the implicit members of an aggregate holding nlohmann::json; they do not throw.
// NOLINTNEXTLINE(bugprone-exception-escape)
struct AcceptanceRecord {
  std::int64_t id = 0;
  std::string created_at;  // ISO 8601 UTC
  std::string unit_serial;
  std::string spec_name;
  std::string spec_version;
  std::string spec_sha256;
  std::string spec_text;
  std::string decision_rule;
  std::string outcome;
  std::vector<std::int64_t> runs;
  nlohmann::json record;
  std::string authorised_by;
};

struct AcceptanceFilter {
  std::optional<std::string> unit_serial;
  std::optional<std::string> outcome;
  int limit = 100;  // 1..1000, newest first
};

class AcceptanceStore {
 public:
  explicit AcceptanceStore(const std::string& path);
  ~AcceptanceStore();
  AcceptanceStore(const AcceptanceStore&) = delete;
  AcceptanceStore& operator=(const AcceptanceStore&) = delete;

  // Stores the acceptance; returns it as stored (with id, created_at, and both in the record).
  AcceptanceRecord add(const NewAcceptance& a);
  std::optional<AcceptanceRecord> get(std::int64_t id) const;
  // Newest first. A limit outside 1..1000 throws std::invalid_argument.
  std::vector<AcceptanceRecord> list(const AcceptanceFilter& f) const;
  std::int64_t count() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fogrig::storage
