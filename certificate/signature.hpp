// Tamper evidence of a certificate: its canonical bytes and the station's Ed25519 signature.
//
// Canonical form: the JSON document without its top-level "signature" member, serialised by
// nlohmann::json's dump() with no indentation: object keys in byte order (nlohmann's default
// std::map objects), no whitespace, strings as UTF-8 with only '"', '\\' and control characters
// escaped, integers in decimal, floating-point numbers in the shortest form that reads back to
// the same IEEE double (always with a '.' or an exponent, so 2.0 stays a float). Parsing a
// certificate file and dumping it again gives the same bytes whatever its indentation or key
// order, so the signature covers the values, not the layout of the file. Non-finite numbers are
// not allowed (the document builder writes null).
//
// Signature block: "signature": {"algorithm": "Ed25519", "public_key": base64 of the raw
// 32-byte public key, "value": base64 of the 64-byte signature} (RFC 4648 base64 with padding).
// The public key travels with the certificate, so a check proves that the holder of that key
// signed these bytes; pinning the station's published key (verify_signature's expected key,
// `fogrig verify --public-key`) proves that the station did.
//
// OpenSSL (EVP_PKEY_ED25519, EVP_DigestSign with no digest). StationKey is immutable after
// construction and may be shared between threads for signing.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>

namespace fogrig::certificate {

// A certificate that cannot be read or checked: a missing or mistyped field (named), a bad
// base64 value, a key file that is not an Ed25519 key.
class CertificateError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

using PublicKey = std::array<std::uint8_t, 32>;

class StationKey {
 public:
  // A new random key (OpenSSL's generator).
  static StationKey generate();
  // A PKCS#8 PEM private key ("-----BEGIN PRIVATE KEY-----"), as `fogrig keygen` writes it;
  // throws CertificateError naming `what` (e.g. the file) when it is not an Ed25519 private key.
  static StationKey from_private_pem(std::string_view pem, const std::string& what = "key");
  static StationKey load(const std::string& path);  // reads the file; CertificateError naming it

  std::string private_pem() const;  // PKCS#8 PEM
  std::string public_pem() const;   // SubjectPublicKeyInfo PEM ("-----BEGIN PUBLIC KEY-----")
  PublicKey public_key() const;
  std::string sign(std::string_view message) const;  // 64 raw bytes

  StationKey(StationKey&&) noexcept;
  StationKey& operator=(StationKey&&) noexcept;
  ~StationKey();

 private:
  struct Impl;
  explicit StationKey(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The raw key of a public-key PEM (SubjectPublicKeyInfo) or of a private-key PEM.
PublicKey public_key_from_pem(std::string_view pem, const std::string& what = "public key");

// True when `signature` (64 raw bytes) is `key`'s Ed25519 signature of `message`.
bool ed25519_verify(const PublicKey& key, std::string_view message, std::string_view signature);

std::string base64_encode(std::string_view bytes);
// Strict RFC 4648 (padding required, no whitespace); throws CertificateError naming `what`.
std::string base64_decode(std::string_view text, const std::string& what);

// Canonical bytes of `doc` without its top-level "signature" member (see above). Throws
// CertificateError when doc is not an object or holds a string that is not UTF-8.
std::string canonical_bytes(const nlohmann::json& doc);

// `doc` with its "signature" member set to the station's signature of canonical_bytes(doc).
nlohmann::json sign_document(nlohmann::json doc, const StationKey& key);

struct SignatureCheck {
  bool valid = false;
  PublicKey public_key{};
  std::string public_key_sha256;  // hex SHA-256 of the raw public key: the key's fingerprint
  std::string message;            // "signature valid (Ed25519, key …)" or what is wrong
};

// Checks doc's signature block against canonical_bytes(doc). A wrong signature, or a key other
// than `expected` when given, is valid = false with the reason in message; a missing or
// malformed block (no "signature", algorithm not Ed25519, bad base64, wrong lengths) throws
// CertificateError naming the field.
SignatureCheck verify_signature(const nlohmann::json& doc, const std::optional<PublicKey>& expected = {});

}  // namespace fogrig::certificate
