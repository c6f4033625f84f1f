// TLS for the HTTP server (web/server.hpp) and client (web/client.hpp): OpenSSL contexts with
// fogrig's policy, and the holder that lets a server swap its certificate at run time.
//
// Server policy: TLS 1.2 minimum (1.3 is negotiated when the client offers it), for TLS 1.2
// only ECDHE key exchange with AES-GCM or ChaCha20-Poly1305, no compression, no renegotiation.
// With client_ca_file the server requires a client certificate signed by that CA (mutual TLS).
// Errors: make_server_context() throws TlsError naming the option (e.g. "http.tls.key_file")
// and the file: unreadable file, a file that is no PEM certificate/key, a key that does not
// match the certificate. An expired (or not yet valid) certificate is only a logged warning.
// Threads: TlsContextHolder is thread-safe (current() and reload() under a mutex); a context
// handed out stays alive for as long as a connection holds it.
#pragma once

#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>

namespace boost::asio::ssl {
class context;
}

namespace fogrig::web {

class TlsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct TlsOptions {
  std::string cert_file;       // PEM: the server certificate, then any intermediates
  std::string key_file;        // PEM private key of the certificate
  std::string client_ca_file;  // PEM CA(s) for client certificates; "" = no mutual TLS
  // How errors name the three settings (the daemon config's keys, the demo's flags).
  std::string cert_name = "tls.cert_file";
  std::string key_name = "tls.key_file";
  std::string client_ca_name = "tls.client_ca_file";
  bool enabled() const { return !cert_file.empty() || !key_file.empty(); }
};

// A server context with the policy above; throws TlsError (see the header comment).
std::shared_ptr<boost::asio::ssl::context> make_server_context(const TlsOptions& options);

// "subject CN=…, serial 0x…, valid until 2027-01-01 00:00:00 UTC" of the context's certificate.
std::string describe_certificate(boost::asio::ssl::context& ctx);

class TlsContextHolder {
 public:
  explicit TlsContextHolder(TlsOptions options);  // throws TlsError
  std::shared_ptr<boost::asio::ssl::context> current() const;
  // Re-reads the certificate and key files; on success new connections get the new context
  // (open ones keep theirs) and the certificate's description is returned; on failure the old
  // context stays and TlsError is thrown.
  std::string reload();
  const TlsOptions& options() const { return options_; }

 private:
  TlsOptions options_;
  mutable std::mutex mutex_;
  std::shared_ptr<boost::asio::ssl::context> ctx_;
};

}  // namespace fogrig::web
