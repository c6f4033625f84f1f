// Bearer tokens managed at run time (`tokens`) and the audit trail of changing requests
// (`audit`) in the run database. Schema: storage/schema.cpp (version 7).
//
// A token is kept as the SHA-256 of its secret (64 lower-case hex digits), never the secret. A
// token is active until it is revoked (revoked_at set, for good) or its expiry passes
// (expires_at <= now; "" = never). Times are ISO 8601 UTC with milliseconds
// (storage::utc_now_iso()); normalize_expiry() turns a user's date into that form.
//
// The audit table is append-only: AuditStore has no update or delete, and nothing else in the
// code writes the table. Summaries and outcomes are cut to kAuditTextMax bytes on append.
//
// Each store owns one SQLite connection (migrating the file on open, as RunStore does); calls
// serialise on an internal mutex, so a store may be shared between threads. Every call commits
// before it returns. Errors throw StorageError: kind constraint for a duplicate token name or
// secret, other SQLite failures as Database reports them; bad arguments throw
// std::invalid_argument naming the field.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "storage/storage_error.hpp"

namespace fogrig::storage {

struct TokenRecord {
  std::string name;        // primary key
  std::string role;        // viewer | operator | admin
  std::string sha256;      // hex digest of the secret
  std::string created_at;  // ISO 8601 UTC
  std::string expires_at;  // "" = never
  std::string revoked_at;  // "" = not revoked
  std::string created_by;  // who added it (a token name, "cli", ...)
};

// "YYYY-MM-DD" (the token stops working at 00:00 UTC that day) or "YYYY-MM-DDTHH:MM:SS[.mmm]Z"
// -> "YYYY-MM-DDTHH:MM:SS.mmmZ"; "" stays "". Throws std::invalid_argument naming "expires".
std::string normalize_expiry(const std::string& text);

// active | revoked | expired at time `now` (ISO 8601 UTC as utc_now_iso()).
const char* token_state(const TokenRecord& t, const std::string& now);

class TokenStore {
 public:
  explicit TokenStore(const std::string& path);
  ~TokenStore();
  TokenStore(const TokenStore&) = delete;
  TokenStore& operator=(const TokenStore&) = delete;

  // Stores a new token (created_at = now). A name that is not 1..64 of A-Z a-z 0-9 . _ @ -, unknown role or a
  // sha256 that is not 64 hex digits -> std::invalid_argument; a name or digest already stored ->
  // StorageError kind constraint.
  TokenRecord add(const std::string& name, const std::string& role, const std::string& sha256_hex,
                  const std::string& expires_at, const std::string& created_by);
  // Marks the token revoked now. False when no token has that name; a revoked token keeps its
  // first revocation time (true).
  bool revoke(const std::string& name);
  std::optional<TokenRecord> find_by_name(const std::string& name) const;
  // The token whose secret hashes to `sha256_hex` (lower-case), whatever its state.
  std::optional<TokenRecord> find_by_sha256(const std::string& sha256_hex) const;
  // Every token, by name.
  std::vector<TokenRecord> list() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

inline constexpr std::size_t kAuditTextMax = 512;

struct AuditEntry {
  std::int64_t id = 0;  // set by append
  std::string time;     // set by append when empty
  std::string token;    // the token's name; "" when none matched
  std::string role;     // its role; "" when none matched
  std::string client;   // the peer's IP address
  std::string method;
  std::string path;
  std::string summary;  // a short description of the request (never a secret)
  int status = 0;       // the HTTP status answered
  std::string outcome;  // the error message, or what was done
};

struct AuditFilter {
  std::string since;  // entries with time >= since ("" = all)
  std::string token;  // only this token's entries ("" = every token)
  int limit = 100;    // newest first, at most this many (1..1000)
};

class AuditStore {
 public:
  explicit AuditStore(const std::string& path);
  ~AuditStore();
  AuditStore(const AuditStore&) = delete;
  AuditStore& operator=(const AuditStore&) = delete;

  // Appends one entry; returns its id.
  std::int64_t append(AuditEntry entry);
  // Newest first. limit outside 1..1000 -> std::invalid_argument naming "limit".
  std::vector<AuditEntry> list(const AuditFilter& filter) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fogrig::storage
