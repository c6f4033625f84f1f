#include "web/auth.hpp"

#include <fmt/format.h>
#include <openssl/crypto.h>
#include <openssl/rand.h>

#include <algorithm>
#include <cctype>
#include <memory>
#include <random>
#include <stdexcept>

#include "storage/database.hpp"  // utc_now_iso
#include "storage/token_store.hpp"

namespace fogrig::web {

const char* to_string(Role r) {
  switch (r) {
    case Role::viewer:
      return "viewer";
    case Role::operator_:
      return "operator";
    case Role::admin:
      return "admin";
  }
  return "?";
}

Role role_from_string(const std::string& s) {
  if (s == "viewer") return Role::viewer;
  if (s == "operator") return Role::operator_;
  if (s == "admin") return Role::admin;
  throw std::invalid_argument("role must be viewer, operator or admin (got '" + s + "')");
}

namespace {
int hex_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}
}  // namespace

Sha256Digest digest_from_hex(const std::string& hex) {
  Sha256Digest d{};
  if (hex.size() != 2 * d.size()) throw std::invalid_argument("must be 64 hex digits (a SHA-256 digest)");
  for (std::size_t i = 0; i < d.size(); ++i) {
    const int hi = hex_value(hex[2 * i]), lo = hex_value(hex[2 * i + 1]);
    if (hi < 0 || lo < 0) throw std::invalid_argument("must be 64 hex digits (a SHA-256 digest)");
    d[i] = static_cast<unsigned char>(hi << 4 | lo);
  }
  return d;
}

std::string random_token() {
  std::random_device rd;  // libstdc++: /dev/urandom or getrandom()
  std::array<unsigned char, 32> bytes{};
  for (std::size_t i = 0; i < bytes.size(); i += 4) {
    const auto v = static_cast<std::uint32_t>(rd());
    for (std::size_t k = 0; k < 4; ++k) bytes[i + k] = static_cast<unsigned char>(v >> (8 * k));
  }
  return core::to_hex(bytes.data(), bytes.size());
}

std::string new_token_secret() {
  std::array<unsigned char, 32> bytes{};
  if (RAND_bytes(bytes.data(), static_cast<int>(bytes.size())) != 1)
    throw std::runtime_error("token: OpenSSL's random generator failed");
  static constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_";
  std::string out;
  std::uint32_t acc = 0;
  int bits = 0;
  for (const unsigned char b : bytes) {
    acc = (acc << 8) | b;
    bits += 8;
    while (bits >= 6) {
      bits -= 6;
      out.push_back(kAlphabet[(acc >> bits) & 0x3F]);
    }
  }
  if (bits > 0) out.push_back(kAlphabet[(acc << (6 - bits)) & 0x3F]);
  OPENSSL_cleanse(bytes.data(), bytes.size());
  return out;
}

bool is_loopback_address(const std::string& a) {
  return a.rfind("127.", 0) == 0 || a == "::1" || a.rfind("::ffff:127.", 0) == 0;
}

Authenticator::Authenticator(AuthOptions options, const storage::TokenStore* db_tokens)
    : opt_(std::move(options)), db_tokens_(db_tokens) {
  if (opt_.max_failures < 1) throw std::invalid_argument("max_failures must be >= 1");
}

std::optional<std::chrono::seconds> Authenticator::blocked(const std::string& client,
                                                           std::chrono::steady_clock::time_point now) {
  const auto it = clients_.find(client);
  if (it == clients_.end()) return std::nullopt;
  const auto end = it->second.first + opt_.failure_window;
  if (now >= end) {
    clients_.erase(it);
    return std::nullopt;
  }
  if (it->second.failures < opt_.max_failures) return std::nullopt;
  const auto left = std::chrono::ceil<std::chrono::seconds>(end - now);
  return std::max(left, std::chrono::seconds(1));
}

void Authenticator::count_failure(const std::string& client, std::chrono::steady_clock::time_point now) {
  ++failures_;
  auto it = clients_.find(client);
  if (it == clients_.end()) {
    if (clients_.size() >= opt_.max_tracked_clients) {
      auto oldest = std::min_element(clients_.begin(), clients_.end(), [](const auto& a, const auto& b) {
        return a.second.first < b.second.first;
      });
      clients_.erase(oldest);
    }
    it = clients_.emplace(client, Client{now, 0}).first;
  }
  ++it->second.failures;
}

AuthDecision Authenticator::check(const std::string& authorization, const std::string& client, Role required,
                                  bool read) {
  if (!opt_.enabled) return {};
  const auto now = std::chrono::steady_clock::now();
  {
    std::lock_guard lk(mu_);
    if (const auto wait = blocked(client, now)) {
      return {AuthDecision::rate_limited,
              fmt::format("too many invalid tokens from {}; retry in {} s", client, wait->count()),
              {},
              {},
              {},
              *wait};
    }
  }
  const auto fail = [&](std::string message) {
    std::lock_guard lk(mu_);
    count_failure(client, now);
    return AuthDecision{AuthDecision::unauthorized, std::move(message), {}, {}, {}, {}};
  };
  if (authorization.empty()) {
    if (read && required == Role::viewer && opt_.open_reads_on_loopback && is_loopback_address(client))
      return {};
    return {AuthDecision::unauthorized,
            "this request needs a bearer token (Authorization: Bearer TOKEN)",
            {},
            {},
            {},
            {}};
  }
  constexpr std::string_view kScheme = "bearer ";
  std::string token;
  if (authorization.size() > kScheme.size() &&
      std::equal(kScheme.begin(), kScheme.end(), authorization.begin(),
                 [](char a, char b) { return a == std::tolower(static_cast<unsigned char>(b)); })) {
    token = authorization.substr(kScheme.size());
    while (!token.empty() && token.front() == ' ') token.erase(token.begin());
    while (!token.empty() && token.back() == ' ') token.pop_back();
  }
  if (token.empty()) return fail("the Authorization header must be 'Bearer TOKEN'");
  const Sha256Digest d = core::sha256(token);
  std::string name;
  Role role = Role::viewer;
  std::string source;
  for (const auto& t : opt_.tokens) {  // every entry, whatever matched before
    const bool equal = CRYPTO_memcmp(d.data(), t.sha256.data(), d.size()) == 0;
    if (equal && source.empty()) {
      name = t.name;
      role = t.role;
      source = "config";
    }
  }
  if (source.empty() && db_tokens_) {
    // Looked up by its digest: the index compares digests, never the secret.
    const auto stored = db_tokens_->find_by_sha256(core::to_hex(d.data(), d.size()));
    if (stored) {
      const std::string state = storage::token_state(*stored, storage::utc_now_iso());
      if (state == "revoked") return fail("the bearer token has been revoked");
      if (state == "expired") return fail("the bearer token has expired");
      name = stored->name;
      role = role_from_string(stored->role);
      source = "database";
    }
  }
  if (source.empty()) return fail("the bearer token is not valid");
  if (static_cast<int>(role) < static_cast<int>(required)) {
    return {AuthDecision::forbidden,
            fmt::format("this request needs the {} role; the token of {} has the {} role",
                        to_string(required), name, to_string(role)),
            name,
            role,
            source,
            {}};
  }
  return {AuthDecision::allowed, {}, name, role, source, {}};
}

std::uint64_t Authenticator::failures() const {
  std::lock_guard lk(mu_);
  return failures_;
}

}  // namespace fogrig::web
