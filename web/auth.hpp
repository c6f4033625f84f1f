// Bearer-token authorisation of the API (docs/api.md "Authorisation").
//
// Roles are ordered viewer < operator < admin: a token of a role may do everything the roles
// below it may. Tokens are configured by their SHA-256 digest only (the daemon config never
// holds a token itself); a presented token is hashed and compared with every configured digest
// in constant time (CRYPTO_memcmp, no early exit), so the time of a failed check does not depend
// on how much of a digest matched or which entry it was.
//
// Tokens managed at run time (storage::TokenStore, the `tokens` table of the run database) are
// consulted on every check after the configured ones, by the SHA-256 of the presented token (one
// indexed SELECT; no cache), so an added token works, and a revoked or expired one fails, from
// the next request on. Configured tokens are the seed: they cannot be revoked at run time. A
// revoked or expired token is 401 with a message that names neither the token nor its holder.
//
// Failed checks (a token was presented and matched no digest) are counted per client address;
// after `max_failures` within `failure_window` that address gets 429 with Retry-After for every
// request that needs a role until the window has passed since its first failure (health stays
// open). The addresses counted are bounded (`max_tracked_clients`; the oldest entry goes first).
//
// Thread-safe.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/sha256.hpp"

namespace fogrig::storage {
class TokenStore;
}

namespace fogrig::web {

enum class Role { viewer = 1, operator_ = 2, admin = 3 };

const char* to_string(Role r);
// "viewer" | "operator" | "admin"; throws std::invalid_argument otherwise.
Role role_from_string(const std::string& s);

using core::Sha256Digest;  // core/sha256.hpp: tokens are stored as their SHA-256

// Parses 64 hex digits (either case); throws std::invalid_argument otherwise.
Sha256Digest digest_from_hex(const std::string& hex);
// A fresh token: 32 bytes (256 bit) from std::random_device (/dev/urandom on Linux) as 64 hex
// digits.
std::string random_token();
// A fresh secret for a managed token: 32 bytes from OpenSSL's RAND_bytes as unpadded base64url
// (43 characters). Throws std::runtime_error when the generator fails.
std::string new_token_secret();

struct TokenEntry {
  std::string name;  // who holds it (logged, never the token)
  Role role = Role::viewer;
  Sha256Digest sha256{};
};

struct AuthOptions {
  bool enabled = false;  // false: every request is allowed (tests, a private loopback daemon)
  std::vector<TokenEntry> tokens;
  bool open_reads_on_loopback = false;  // GET/HEAD from 127.0.0.0/8 or ::1 need no token
  int max_failures = 10;                // failed tokens per address within failure_window
  std::chrono::seconds failure_window{60};
  std::size_t max_tracked_clients = 4096;
};

struct AuthDecision {
  enum Kind { allowed, unauthorized, forbidden, rate_limited } kind = allowed;
  std::string message;
  std::string who;                      // the token's name when one matched
  std::optional<Role> role;             // its role when one matched
  std::string source;                   // "config" | "database" when one matched
  std::chrono::seconds retry_after{0};  // rate_limited only
};

// True for 127.0.0.0/8, ::1 and ::ffff:127.x.x.x.
bool is_loopback_address(const std::string& address);

class Authenticator {
 public:
  // `db_tokens` (may be null: configured tokens only) must outlive the Authenticator.
  explicit Authenticator(AuthOptions options, const storage::TokenStore* db_tokens = nullptr);
  bool enabled() const { return opt_.enabled; }

  // `authorization` is the request's Authorization header ("" when absent), `client` the
  // peer's IP address, `read` whether the method is GET/HEAD.
  AuthDecision check(const std::string& authorization, const std::string& client, Role required, bool read);

  std::uint64_t failures() const;  // failed tokens so far

 private:
  struct Client {
    std::chrono::steady_clock::time_point first;
    int failures = 0;
  };
  std::optional<std::chrono::seconds> blocked(const std::string& client,
                                              std::chrono::steady_clock::time_point now);
  void count_failure(const std::string& client, std::chrono::steady_clock::time_point now);

  AuthOptions opt_;
  const storage::TokenStore* db_tokens_ = nullptr;
  mutable std::mutex mu_;
  std::map<std::string, Client> clients_;
  std::uint64_t failures_ = 0;
};

}  // namespace fogrig::web
