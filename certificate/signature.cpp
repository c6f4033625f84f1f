#include "certificate/signature.hpp"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>

#include <fstream>
#include <sstream>

#include "core/sha256.hpp"

namespace fogrig::certificate {

using nlohmann::json;

namespace {

using PkeyPtr = std::unique_ptr<EVP_PKEY, decltype(&EVP_PKEY_free)>;
using BioPtr = std::unique_ptr<BIO, decltype(&BIO_free)>;
using MdCtxPtr = std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)>;

std::string openssl_error() {
  const unsigned long e = ERR_get_error();
  if (e == 0) return "OpenSSL error";
  char buf[256];
  ERR_error_string_n(e, buf, sizeof buf);
  ERR_clear_error();
  return buf;
}

BioPtr memory_bio(std::string_view text) {
  BioPtr bio(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())), &BIO_free);
  if (!bio) throw CertificateError("out of memory (OpenSSL BIO)");
  return bio;
}

std::string bio_text(BIO* bio) {
  char* data = nullptr;
  const long n = BIO_get_mem_data(bio, &data);
  return std::string(data, static_cast<std::size_t>(n));
}

PublicKey raw_public(EVP_PKEY* pkey) {
  PublicKey out{};
  std::size_t len = out.size();
  if (EVP_PKEY_get_raw_public_key(pkey, out.data(), &len) != 1 || len != out.size())
    throw CertificateError("cannot read the Ed25519 public key: " + openssl_error());
  return out;
}

constexpr char kB64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

}  // namespace

struct StationKey::Impl {
  PkeyPtr pkey{nullptr, &EVP_PKEY_free};
};

StationKey::StationKey(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
StationKey::StationKey(StationKey&&) noexcept = default;
StationKey& StationKey::operator=(StationKey&&) noexcept = default;
StationKey::~StationKey() = default;

StationKey StationKey::generate() {
  auto impl = std::make_unique<Impl>();
  impl->pkey.reset(EVP_PKEY_Q_keygen(nullptr, nullptr, "ED25519"));
  if (!impl->pkey) throw CertificateError("cannot generate an Ed25519 key: " + openssl_error());
  return StationKey(std::move(impl));
}

StationKey StationKey::from_private_pem(std::string_view pem, const std::string& what) {
  auto bio = memory_bio(pem);
  auto impl = std::make_unique<Impl>();
  impl->pkey.reset(PEM_read_bio_PrivateKey(bio.get(), nullptr, nullptr, nullptr));
  if (!impl->pkey) {
    ERR_clear_error();
    throw CertificateError(
        what + ": not a PEM private key (expected \"-----BEGIN PRIVATE KEY-----\", as fogrig keygen writes)");
  }
  if (EVP_PKEY_get_id(impl->pkey.get()) != EVP_PKEY_ED25519)
    throw CertificateError(what + ": not an Ed25519 key (it is " +
                           std::string(EVP_PKEY_get0_type_name(impl->pkey.get())
                                           ? EVP_PKEY_get0_type_name(impl->pkey.get())
                                           : "another type") +
                           ")");
  return StationKey(std::move(impl));
}

StationKey StationKey::load(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw CertificateError(path + ": cannot open the key file");
  std::ostringstream s;
  s << f.rdbuf();
  return from_private_pem(s.str(), path);
}

std::string StationKey::private_pem() const {
  BioPtr bio(BIO_new(BIO_s_mem()), &BIO_free);
  if (!bio ||
      PEM_write_bio_PrivateKey(bio.get(), impl_->pkey.get(), nullptr, nullptr, 0, nullptr, nullptr) != 1)
    throw CertificateError("cannot write the private key: " + openssl_error());
  return bio_text(bio.get());
}

std::string StationKey::public_pem() const {
  BioPtr bio(BIO_new(BIO_s_mem()), &BIO_free);
  if (!bio || PEM_write_bio_PUBKEY(bio.get(), impl_->pkey.get()) != 1)
    throw CertificateError("cannot write the public key: " + openssl_error());
  return bio_text(bio.get());
}

PublicKey StationKey::public_key() const { return raw_public(impl_->pkey.get()); }

std::string StationKey::sign(std::string_view message) const {
  MdCtxPtr ctx(EVP_MD_CTX_new(), &EVP_MD_CTX_free);
  std::string sig(64, '\0');
  std::size_t len = sig.size();
  if (!ctx || EVP_DigestSignInit(ctx.get(), nullptr, nullptr, nullptr, impl_->pkey.get()) != 1 ||
      EVP_DigestSign(ctx.get(), reinterpret_cast<unsigned char*>(sig.data()), &len,
                     reinterpret_cast<const unsigned char*>(message.data()), message.size()) != 1 ||
      len != 64)
    throw CertificateError("Ed25519 signing failed: " + openssl_error());
  return sig;
}

PublicKey public_key_from_pem(std::string_view pem, const std::string& what) {
  {
    auto bio = memory_bio(pem);
    PkeyPtr pkey(PEM_read_bio_PUBKEY(bio.get(), nullptr, nullptr, nullptr), &EVP_PKEY_free);
    if (pkey) {
      if (EVP_PKEY_get_id(pkey.get()) != EVP_PKEY_ED25519)
        throw CertificateError(what + ": not an Ed25519 key");
      return raw_public(pkey.get());
    }
  }
  ERR_clear_error();
  if (pem.find("PRIVATE KEY") != std::string_view::npos)
    return StationKey::from_private_pem(pem, what).public_key();
  throw CertificateError(what + ": not a PEM public key (expected \"-----BEGIN PUBLIC KEY-----\")");
}

bool ed25519_verify(const PublicKey& key, std::string_view message, std::string_view signature) {
  if (signature.size() != 64) return false;
  PkeyPtr pkey(EVP_PKEY_new_raw_public_key(EVP_PKEY_ED25519, nullptr, key.data(), key.size()),
               &EVP_PKEY_free);
  MdCtxPtr ctx(EVP_MD_CTX_new(), &EVP_MD_CTX_free);
  if (!pkey || !ctx) throw CertificateError("cannot load the Ed25519 public key: " + openssl_error());
  if (EVP_DigestVerifyInit(ctx.get(), nullptr, nullptr, nullptr, pkey.get()) != 1)
    throw CertificateError("Ed25519 verify init failed: " + openssl_error());
  const int rc =
      EVP_DigestVerify(ctx.get(), reinterpret_cast<const unsigned char*>(signature.data()), signature.size(),
                       reinterpret_cast<const unsigned char*>(message.data()), message.size());
  ERR_clear_error();
  return rc == 1;
}

std::string base64_encode(std::string_view bytes) {
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  for (std::size_t i = 0; i < bytes.size(); i += 3) {
    std::uint32_t v = static_cast<std::uint8_t>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<std::uint8_t>(bytes[i + 1]) << 8;
    if (i + 2 < bytes.size()) v |= static_cast<std::uint8_t>(bytes[i + 2]);
    out.push_back(kB64[(v >> 18) & 63]);
    out.push_back(kB64[(v >> 12) & 63]);
    out.push_back(i + 1 < bytes.size() ? kB64[(v >> 6) & 63] : '=');
    out.push_back(i + 2 < bytes.size() ? kB64[v & 63] : '=');
  }
  return out;
}

std::string base64_decode(std::string_view text, const std::string& what) {
  if (text.size() % 4 != 0) throw CertificateError(what + ": not base64 (length not a multiple of 4)");
  auto value = [&](char c) -> int {
    for (int i = 0; i < 64; ++i)
      if (kB64[i] == c) return i;
    throw CertificateError(what + ": not base64 (character '" + std::string(1, c) + "')");
  };
  std::string out;
  for (std::size_t i = 0; i < text.size(); i += 4) {
    const bool last = i + 4 == text.size();
    const int pad = last ? (text[i + 3] == '=') + (text[i + 2] == '=') : 0;
    if ((last && text[i + 2] == '=' && text[i + 3] != '=') ||
        (!last && (text[i + 2] == '=' || text[i + 3] == '=')))
      throw CertificateError(what + ": not base64 (misplaced '=')");
    std::uint32_t v = static_cast<std::uint32_t>(value(text[i])) << 18 |
                      static_cast<std::uint32_t>(value(text[i + 1])) << 12;
    if (pad < 2) v |= static_cast<std::uint32_t>(value(text[i + 2])) << 6;
    if (pad < 1) v |= static_cast<std::uint32_t>(value(text[i + 3]));
    out.push_back(static_cast<char>((v >> 16) & 0xFF));
    if (pad < 2) out.push_back(static_cast<char>((v >> 8) & 0xFF));
    if (pad < 1) out.push_back(static_cast<char>(v & 0xFF));
  }
  if (base64_encode(out) != text) throw CertificateError(what + ": not canonical base64 (stray bits)");
  return out;
}

std::string canonical_bytes(const json& doc) {
  if (!doc.is_object()) throw CertificateError("certificate: must be a JSON object");
  json copy = doc;
  copy.erase("signature");
  try {
    return copy.dump();
  } catch (const json::type_error& e) {
    throw CertificateError(std::string("certificate: a string is not UTF-8 (") + e.what() + ")");
  }
}

json sign_document(json doc, const StationKey& key) {
  const std::string message = canonical_bytes(doc);
  const PublicKey pub = key.public_key();
  doc["signature"] = {{"algorithm", "Ed25519"},
                      {"public_key", base64_encode({reinterpret_cast<const char*>(pub.data()), pub.size()})},
                      {"value", base64_encode(key.sign(message))}};
  return doc;
}

SignatureCheck verify_signature(const json& doc, const std::optional<PublicKey>& expected) {
  if (!doc.is_object()) throw CertificateError("certificate: must be a JSON object");
  if (!doc.contains("signature"))
    throw CertificateError("certificate: signature: missing (the certificate is not signed)");
  const json& s = doc.at("signature");
  if (!s.is_object()) throw CertificateError("certificate: signature: must be an object");
  for (const char* k : {"algorithm", "public_key", "value"})
    if (!s.contains(k) || !s.at(k).is_string())
      throw CertificateError(std::string("certificate: signature.") + k + ": missing or not a string");
  if (s.at("algorithm") != "Ed25519")
    throw CertificateError("certificate: signature.algorithm: must be Ed25519 (got " +
                           s.at("algorithm").get<std::string>() + ")");
  const std::string key_bytes =
      base64_decode(s.at("public_key").get<std::string>(), "certificate: signature.public_key");
  if (key_bytes.size() != 32)
    throw CertificateError("certificate: signature.public_key: must be 32 bytes (got " +
                           std::to_string(key_bytes.size()) + ")");
  const std::string sig = base64_decode(s.at("value").get<std::string>(), "certificate: signature.value");
  if (sig.size() != 64)
    throw CertificateError("certificate: signature.value: must be 64 bytes (got " +
                           std::to_string(sig.size()) + ")");
  SignatureCheck out;
  std::copy(key_bytes.begin(), key_bytes.end(), out.public_key.begin());
  out.public_key_sha256 = core::sha256_hex(key_bytes);
  const std::string fp = out.public_key_sha256.substr(0, 16);
  if (expected && *expected != out.public_key) {
    out.message =
        "signature made with another key (fingerprint " + fp + ") than the station's (" +
        core::sha256_hex({reinterpret_cast<const char*>(expected->data()), expected->size()}).substr(0, 16) +
        ")";
    return out;
  }
  out.valid = ed25519_verify(out.public_key, canonical_bytes(doc), sig);
  out.message =
      out.valid ? "signature valid (Ed25519, key fingerprint " + fp + ")"
                : "signature invalid: the certificate was altered after signing, or signed by another key "
                  "(Ed25519, key fingerprint " +
                      fp + ")";
  return out;
}

}  // namespace fogrig::certificate
