// Test-only: TLS certificates made at test time with the `openssl` command into a temp dir,
// and small helpers that run real TLS clients (curl, openssl s_client). Used by web/tls_test.cpp
// and the e2e tests in test/.
//
//   web::testing::TestCertificates certs;            // a CA and the files below, in a TempDir
//   ServerOptions o; o.tls = certs.server_tls();      // 127.0.0.1 / localhost, serial 0x1001
//   HttpClient::from_url(url, 5s, {certs.ca});
//
// Files (PEM, EC P-256): ca/ca_key (the test CA), server/server_key (SAN IP:127.0.0.1,
// DNS:localhost, serial 0x1001), server2/server2_key (the same names, serial 0x1002: a renewed
// certificate), client/client_key (clientAuth), expired/expired_key (valid only in 2020),
// other_ca (a CA that signed none of them). Throws std::runtime_error when openssl fails.
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>

#include "storage/testing/support.hpp"
#include "web/tls.hpp"

namespace fogrig::web::testing {

struct CommandResult {
  int rc = -1;         // exit status
  std::string output;  // stdout and stderr
};

// Runs `command` under /bin/sh, stdout and stderr together.
inline CommandResult run_command(const std::string& command) {
  CommandResult r;
  FILE* p = ::popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) throw std::runtime_error("popen failed: " + command);
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  const int status = ::pclose(p);
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

class TestCertificates {
 public:
  TestCertificates() : dir_("fogrig-tls") {
    const std::string d = dir_.path().string();
    ca = file("ca.pem");
    ca_key = file("ca.key");
    other_ca = file("other-ca.pem");
    server = file("server.pem");
    server_key = file("server.key");
    server2 = file("server2.pem");
    server2_key = file("server2.key");
    client = file("client.pem");
    client_key = file("client.key");
    expired = file("expired.pem");
    expired_key = file("expired.key");
    std::ofstream(file("openssl.cnf"))
        << "[req]\ndistinguished_name = dn\nprompt = no\n[dn]\nCN = x\n"
        << "[v3_ca]\nbasicConstraints = critical,CA:TRUE\n"
        << "keyUsage = critical,keyCertSign,cRLSign\n"
        << "subjectKeyIdentifier = hash\n"
        << "[server]\nbasicConstraints = CA:FALSE\n"
        << "keyUsage = critical,digitalSignature\nextendedKeyUsage = serverAuth\n"
        << "subjectAltName = IP:127.0.0.1,DNS:localhost\n"
        << "[client]\nbasicConstraints = CA:FALSE\n"
        << "keyUsage = critical,digitalSignature\nextendedKeyUsage = clientAuth\n"
        << "[ca]\ndefault_ca = test_ca\n[test_ca]\ndatabase = " << d << "/index.txt\nnew_certs_dir = " << d
        << "\nserial = " << d << "/serial\ndefault_md = sha256\npolicy = any\nunique_subject = no\n"
        << "[any]\ncommonName = supplied\n";
    std::ofstream(file("index.txt"));
    std::ofstream(file("serial")) << "2001\n";
    const std::string cnf = " -config " + file("openssl.cnf");
    const std::string ec = " -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes";
    openssl("req -x509" + cnf + " -extensions v3_ca" + ec + " -keyout " + ca_key + " -out " + ca +
            " -days 3650 -subj '/CN=fogrig test CA'");
    openssl("req -x509" + cnf + " -extensions v3_ca" + ec + " -keyout " + file("other-ca.key") + " -out " +
            other_ca + " -days 3650 -subj '/CN=some other CA'");
    leaf("server", "/CN=localhost", "0x1001", "server", server, server_key);
    leaf("server2", "/CN=localhost", "0x1002", "server", server2, server2_key);
    leaf("client", "/CN=fogrig test client", "0x1003", "client", client, client_key);
    openssl("req -new" + cnf + ec + " -keyout " + expired_key + " -out " + file("expired.csr") +
            " -subj /CN=localhost");
    openssl("ca -batch" + cnf + " -name test_ca -cert " + ca + " -keyfile " + ca_key + " -in " +
            file("expired.csr") + " -out " + expired +
            " -startdate 20200101000000Z -enddate 20200102000000Z -extfile " + file("openssl.cnf") +
            " -extensions server -notext");
  }

  // The server's options with `cert`/`key` (default: the 0x1001 certificate).
  TlsOptions server_tls(const std::string& cert = {}, const std::string& key = {}) const {
    TlsOptions o;
    o.cert_file = cert.empty() ? server : cert;
    o.key_file = key.empty() ? server_key : key;
    return o;
  }

  std::string file(const std::string& name) const { return dir_.file(name); }

  // The serial ("1001") of the certificate a new TLS connection to 127.0.0.1:port is served,
  // read with openssl s_client; "" when the handshake fails.
  static std::string served_serial(std::uint16_t port) {
    const auto r = run_command("openssl s_client -connect 127.0.0.1:" + std::to_string(port) +
                               " </dev/null 2>/dev/null | openssl x509 -noout -serial");
    const auto at = r.output.find("serial=");
    if (r.rc != 0 || at == std::string::npos) return {};
    std::string s = r.output.substr(at + 7);
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
    return s;
  }

  std::string ca, ca_key, other_ca, server, server_key, server2, server2_key, client, client_key, expired,
      expired_key;

 private:
  static void openssl(const std::string& args) {
    const auto r = run_command("openssl " + args);
    if (r.rc != 0) throw std::runtime_error("openssl " + args + " failed: " + r.output);
  }
  void leaf(const std::string& name, const std::string& subject, const std::string& serial,
            const std::string& ext, const std::string& cert, const std::string& key) {
    const std::string cnf = file("openssl.cnf");
    openssl("req -new -config " + cnf + " -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -keyout " +
            key + " -out " + file(name + ".csr") + " -subj '" + subject + "'");
    openssl("x509 -req -in " + file(name + ".csr") + " -CA " + ca + " -CAkey " + ca_key + " -set_serial " +
            serial + " -days 30 -sha256 -extfile " + cnf + " -extensions " + ext + " -out " + cert);
  }

  storage::testing::TempDir dir_;
};

}  // namespace fogrig::web::testing
