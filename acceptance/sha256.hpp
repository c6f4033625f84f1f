// SHA-256 (OpenSSL EVP) of bytes, as 64 lowercase hex digits. Thread-safe; throws
// std::runtime_error only when OpenSSL fails.
#pragma once

#include <string>
#include <string_view>

namespace fogrig::acceptance {

std::string sha256_hex(std::string_view bytes);

}  // namespace fogrig::acceptance
