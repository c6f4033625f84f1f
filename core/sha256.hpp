// SHA-256 (OpenSSL EVP), the project's one implementation: streamed (Sha256) or in one call.
// Digests are 32 bytes; hex is 64 lowercase digits. Each Sha256 owns its context (use one per
// thread); the free functions are thread-safe. Errors: std::runtime_error only when OpenSSL
// fails (out of memory), never for any input.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <string_view>

struct evp_md_ctx_st;

namespace fogrig::core {

using Sha256Digest = std::array<unsigned char, 32>;

class Sha256 {
 public:
  Sha256();
  void update(std::string_view bytes);
  // The digest of everything updated so far; the object is spent afterwards.
  Sha256Digest digest();
  std::string hex();

 private:
  struct Free {
    void operator()(evp_md_ctx_st* ctx) const;
  };
  std::unique_ptr<evp_md_ctx_st, Free> ctx_;
};

Sha256Digest sha256(std::string_view bytes);
std::string sha256_hex(std::string_view bytes);
// 2·n lowercase hex digits of n bytes.
std::string to_hex(const unsigned char* bytes, std::size_t n);

}  // namespace fogrig::core
