#include "web/tls.hpp"

// GCC's -Wnull-dereference fires inside inlined Boost.Asio internals at -O2 (see server.cpp).
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <fmt/format.h>
#include <openssl/bn.h>
#include <openssl/err.h>
#include <openssl/ssl.h>
#include <openssl/x509.h>
#include <spdlog/spdlog.h>

#include <boost/asio/ssl/context.hpp>
#include <cerrno>
#include <cstring>
#include <fstream>

namespace fogrig::web {

namespace ssl = boost::asio::ssl;

namespace {

// TLS 1.2 suites: ECDHE only (forward secrecy), AEAD only. TLS 1.3's suites are all AEAD.
constexpr const char* kTls12Ciphers =
    "ECDHE-ECDSA-AES128-GCM-SHA256:ECDHE-RSA-AES128-GCM-SHA256:ECDHE-ECDSA-AES256-GCM-SHA384:"
    "ECDHE-RSA-AES256-GCM-SHA384:ECDHE-ECDSA-CHACHA20-POLY1305:ECDHE-RSA-CHACHA20-POLY1305";

// The oldest error OpenSSL queued (the root cause), and clears the queue.
std::string openssl_error() {
  const unsigned long code = ERR_get_error();
  ERR_clear_error();
  if (code == 0) return "unknown OpenSSL error";
  const char* reason = ERR_reason_error_string(code);
  return reason != nullptr ? reason : fmt::format("OpenSSL error {:#x}", code);
}

void check_readable(const std::string& path, const std::string& name) {
  if (path.empty()) throw TlsError(name + ": is required");
  std::ifstream in(path);
  if (!in) throw TlsError(fmt::format("{}: cannot read {}: {}", name, path, std::strerror(errno)));
}

std::string asn1_time_text(const ASN1_TIME* t) {
  std::tm tm{};
  if (t == nullptr || ASN1_TIME_to_tm(t, &tm) != 1) return "?";
  return fmt::format("{:04}-{:02}-{:02} {:02}:{:02}:{:02} UTC", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                     tm.tm_hour, tm.tm_min, tm.tm_sec);
}

void warn_validity(SSL_CTX* h, const TlsOptions& o) {
  const X509* cert = SSL_CTX_get0_certificate(h);
  if (cert == nullptr) return;
  if (X509_cmp_current_time(X509_get0_notAfter(cert)) < 0)
    spdlog::warn(
        "web: the TLS certificate {} ({}) expired on {}: clients will refuse it; renew it and "
        "send SIGHUP",
        o.cert_file, o.cert_name, asn1_time_text(X509_get0_notAfter(cert)));
  else if (X509_cmp_current_time(X509_get0_notBefore(cert)) > 0)
    spdlog::warn("web: the TLS certificate {} ({}) is not valid before {}", o.cert_file, o.cert_name,
                 asn1_time_text(X509_get0_notBefore(cert)));
}

}  // namespace

std::shared_ptr<ssl::context> make_server_context(const TlsOptions& o) {
  check_readable(o.cert_file, o.cert_name);
  check_readable(o.key_file, o.key_name);
  if (!o.client_ca_file.empty()) check_readable(o.client_ca_file, o.client_ca_name);
  auto ctx = std::make_shared<ssl::context>(ssl::context::tls_server);
  SSL_CTX* h = ctx->native_handle();
  ERR_clear_error();
  SSL_CTX_set_min_proto_version(h, TLS1_2_VERSION);
  SSL_CTX_set_options(h, SSL_OP_NO_COMPRESSION | SSL_OP_NO_RENEGOTIATION | SSL_OP_CIPHER_SERVER_PREFERENCE);
  if (SSL_CTX_set_cipher_list(h, kTls12Ciphers) != 1)
    throw TlsError("TLS: cannot set the cipher list: " + openssl_error());
  if (SSL_CTX_use_certificate_chain_file(h, o.cert_file.c_str()) != 1)
    throw TlsError(
        fmt::format("{}: {} is not a PEM certificate: {}", o.cert_name, o.cert_file, openssl_error()));
  if (SSL_CTX_use_PrivateKey_file(h, o.key_file.c_str(), SSL_FILETYPE_PEM) != 1) {
    const std::string why = openssl_error();
    if (why.find("values mismatch") != std::string::npos || why.find("mismatch") != std::string::npos)
      throw TlsError(fmt::format("{}: the key in {} does not match the certificate in {} ({})", o.key_name,
                                 o.key_file, o.cert_file, o.cert_name));
    throw TlsError(fmt::format("{}: {} is not a PEM private key: {}", o.key_name, o.key_file, why));
  }
  if (SSL_CTX_check_private_key(h) != 1)
    throw TlsError(fmt::format("{}: the key in {} does not match the certificate in {} ({}): {}", o.key_name,
                               o.key_file, o.cert_file, o.cert_name, openssl_error()));
  if (!o.client_ca_file.empty()) {
    if (SSL_CTX_load_verify_locations(h, o.client_ca_file.c_str(), nullptr) != 1)
      throw TlsError(fmt::format("{}: {} holds no PEM CA certificate: {}", o.client_ca_name, o.client_ca_file,
                                 openssl_error()));
    if (STACK_OF(X509_NAME)* names = SSL_load_client_CA_file(o.client_ca_file.c_str())) {
      SSL_CTX_set_client_CA_list(h, names);  // takes ownership
    }
    SSL_CTX_set_verify(h, SSL_VERIFY_PEER | SSL_VERIFY_FAIL_IF_NO_PEER_CERT, nullptr);
  }
  ERR_clear_error();
  warn_validity(h, o);
  return ctx;
}

std::string describe_certificate(ssl::context& ctx) {
  const X509* cert = SSL_CTX_get0_certificate(ctx.native_handle());
  if (cert == nullptr) return "no certificate";
  char subject[256] = {};
  X509_NAME_oneline(X509_get_subject_name(cert), subject, sizeof subject);
  std::string serial = "?";
  if (BIGNUM* bn = ASN1_INTEGER_to_BN(X509_get0_serialNumber(cert), nullptr)) {
    if (char* hex = BN_bn2hex(bn)) {
      serial = std::string("0x") + hex;
      OPENSSL_free(hex);
    }
    BN_free(bn);
  }
  return fmt::format("subject {}, serial {}, valid until {}", subject, serial,
                     asn1_time_text(X509_get0_notAfter(cert)));
}

TlsContextHolder::TlsContextHolder(TlsOptions options)
    : options_(std::move(options)), ctx_(make_server_context(options_)) {}

std::shared_ptr<ssl::context> TlsContextHolder::current() const {
  std::lock_guard lock(mutex_);
  return ctx_;
}

std::string TlsContextHolder::reload() {
  auto fresh = make_server_context(options_);  // throws: the old context stays
  std::string what = describe_certificate(*fresh);
  std::lock_guard lock(mutex_);
  ctx_ = std::move(fresh);
  return what;
}

}  // namespace fogrig::web
