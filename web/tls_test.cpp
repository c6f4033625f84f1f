// TLS on the HTTP server with real clients over loopback: HttpClient, curl, openssl s_client;
// the certificates are made at test time (web/testing/tls_certs.hpp).
#include "web/tls.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "web/client.hpp"
#include "web/server.hpp"
#include "web/testing/tls_certs.hpp"

namespace fogrig::web {
namespace {

using namespace std::chrono_literals;
using testing::run_command;
using testing::TestCertificates;

Response path_echo(const Request& req) { return Response::json({{"path", req.path}}); }

ClientTlsOptions trust(const std::string& ca_file) {
  ClientTlsOptions o;
  o.ca_file = ca_file;
  return o;
}

const TestCertificates& certs() {
  static const TestCertificates c;  // made once per test program
  return c;
}

ServerOptions tls_options(TlsOptions tls) {
  ServerOptions o;
  o.tls = std::move(tls);
  return o;
}

TEST(Tls, HandshakeAndRequestsWithTheClientVerifyingTheCa) {
  Server server(path_echo, tls_options(certs().server_tls()));
  EXPECT_TRUE(server.tls());
  EXPECT_EQ(server.url(), "https://127.0.0.1:" + std::to_string(server.port()));
  auto c = HttpClient::from_url(server.url(), 5s, trust(certs().ca));
  for (int i = 0; i < 3; ++i) {
    const auto r = c.get("/over/tls/" + std::to_string(i));
    EXPECT_EQ(r.status, 200);
    EXPECT_EQ(r.json()["path"], "/over/tls/" + std::to_string(i));
  }
  EXPECT_EQ(c.connects(), 1);  // keep-alive holds over TLS
  // "localhost" is in the certificate too (a DNS name, checked with SNI).
  auto by_name =
      HttpClient::from_url("https://localhost:" + std::to_string(server.port()), 5s, trust(certs().ca));
  EXPECT_EQ(by_name.get("/n").status, 200);
}

TEST(Tls, AClientWithTheWrongCaFailsWithAClearError) {
  Server server(path_echo, tls_options(certs().server_tls()));
  auto c = HttpClient::from_url(server.url(), 5s, trust(certs().other_ca));
  try {
    c.get("/x");
    FAIL() << "the handshake should fail";
  } catch (const ClientError& e) {
    EXPECT_NE(std::string(e.what()).find("TLS handshake with 127.0.0.1:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("certificate verify failed"), std::string::npos) << e.what();
  }
  // A name the certificate does not hold fails the hostname check.
  auto other = HttpClient("127.0.0.2", server.port(), 5s, trust(certs().ca));
  EXPECT_THROW(other.get("/x"), ClientError);
}

TEST(Tls, PlainHttpToTheTlsPortIsClosedCleanly) {
  Server server(path_echo, tls_options(certs().server_tls()));
  HttpClient plain("127.0.0.1", server.port(), 5s);
  plain.send_raw("GET /x HTTP/1.1\r\nHost: x\r\n\r\n");
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(plain.wait_closed(3s));
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 2s);
  EXPECT_THROW(HttpClient("127.0.0.1", server.port(), 2s).get("/x"), ClientError);
  // The server is unharmed.
  auto c = HttpClient::from_url(server.url(), 5s, trust(certs().ca));
  EXPECT_EQ(c.get("/after").status, 200);
}

TEST(Tls, AStalledHandshakeIsCutAtTheReadTimeout) {
  auto o = tls_options(certs().server_tls());
  o.read_timeout = 400ms;
  Server server(path_echo, o);
  HttpClient raw("127.0.0.1", server.port(), 5s);
  raw.send_raw("");  // TCP connect, then nothing: no ClientHello
  const auto t0 = std::chrono::steady_clock::now();
  EXPECT_TRUE(raw.wait_closed(4s));
  const auto took = std::chrono::steady_clock::now() - t0;
  EXPECT_GE(took, 300ms);
  EXPECT_LT(took, 2s);
  // Half a ClientHello (a TLS record header promising more) is cut the same way.
  HttpClient half("127.0.0.1", server.port(), 5s);
  half.send_raw(std::string("\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03", 11));
  EXPECT_TRUE(half.wait_closed(4s));
  // Both sessions are gone (shortly after the client saw the close: the cancelled handshake
  // completes on the server's io thread).
  const auto limit = std::chrono::steady_clock::now() + 2s;
  while (server.stats().open_connections != 0 && std::chrono::steady_clock::now() < limit)
    std::this_thread::sleep_for(10ms);
  EXPECT_EQ(server.stats().open_connections, 0u);
}

TEST(Tls, MutualTlsRefusesAClientWithoutACertificateAndAcceptsOneWith) {
  auto tls = certs().server_tls();
  tls.client_ca_file = certs().ca;
  Server server(path_echo, tls_options(tls));
  auto anonymous = HttpClient::from_url(server.url(), 5s, trust(certs().ca));
  EXPECT_THROW(anonymous.get("/x"), ClientError);
  auto with_cert = HttpClient::from_url(server.url(), 5s,
                                        ClientTlsOptions{certs().ca, certs().client, certs().client_key});
  EXPECT_EQ(with_cert.get("/x").status, 200);
  // curl the same way.
  const std::string base = "curl -sS --max-time 5 --cacert " + certs().ca + " ";
  EXPECT_NE(run_command(base + server.url() + "/x").rc, 0);
  const auto ok = run_command(base + "--cert " + certs().client + " --key " + certs().client_key + " " +
                              server.url() + "/curl");
  EXPECT_EQ(ok.rc, 0) << ok.output;
  EXPECT_NE(ok.output.find("/curl"), std::string::npos) << ok.output;
}

TEST(Tls, CurlWithCacertSucceeds) {
  Server server(path_echo, tls_options(certs().server_tls()));
  const auto r =
      run_command("curl -sS --max-time 5 --cacert " + certs().ca + " " + server.url() + "/api/v1/health");
  EXPECT_EQ(r.rc, 0) << r.output;
  EXPECT_NE(r.output.find("/api/v1/health"), std::string::npos) << r.output;
  // Without the CA curl refuses the certificate.
  EXPECT_NE(run_command("curl -sS --max-time 5 " + server.url() + "/x").rc, 0);
}

TEST(Tls, OnlyTls12AndTls13AreAccepted) {
  Server server(path_echo, tls_options(certs().server_tls()));
  const std::string s_client = "openssl s_client -connect 127.0.0.1:" + std::to_string(server.port()) +
                               " -CAfile " + certs().ca + " -verify_return_error </dev/null ";
  // @SECLEVEL=0 lets this client offer TLS 1.1 at all: the refusal is then the server's.
  const auto v11 = run_command(s_client + "-tls1_1 -cipher 'DEFAULT:@SECLEVEL=0'");
  EXPECT_NE(v11.rc, 0) << v11.output;
  const auto v12 = run_command(s_client + "-tls1_2");
  EXPECT_EQ(v12.rc, 0) << v12.output;
  EXPECT_NE(v12.output.find("TLSv1.2"), std::string::npos) << v12.output;
  EXPECT_NE(v12.output.find("ECDHE"), std::string::npos) << v12.output;  // forward secrecy
  const auto v13 = run_command(s_client + "-tls1_3");
  EXPECT_EQ(v13.rc, 0) << v13.output;
  EXPECT_NE(v13.output.find("TLSv1.3"), std::string::npos) << v13.output;
  // Without a version flag the client gets 1.3, and a CBC-only TLS 1.2 client is refused.
  EXPECT_NE(run_command(s_client).output.find("TLSv1.3"), std::string::npos);
  EXPECT_NE(run_command(s_client + "-tls1_2 -cipher AES128-SHA256").rc, 0);
}

TEST(Tls, ReloadSwapsTheCertificateForNewConnections) {
  const std::string cert = certs().file("live.pem");
  const std::string key = certs().file("live.key");
  const auto copy = [&](const std::string& c, const std::string& k) {
    std::filesystem::copy_file(c, cert, std::filesystem::copy_options::overwrite_existing);
    std::filesystem::copy_file(k, key, std::filesystem::copy_options::overwrite_existing);
  };
  copy(certs().server, certs().server_key);
  Server server(path_echo, tls_options(certs().server_tls(cert, key)));
  EXPECT_EQ(TestCertificates::served_serial(server.port()), "1001");
  auto open = HttpClient::from_url(server.url(), 5s, trust(certs().ca));
  EXPECT_EQ(open.get("/before").status, 200);

  copy(certs().server2, certs().server2_key);
  EXPECT_NE(server.reload_tls().find("serial 0x1002"), std::string::npos);
  EXPECT_EQ(TestCertificates::served_serial(server.port()), "1002");
  EXPECT_EQ(open.get("/after").status, 200);  // the open connection goes on
  EXPECT_EQ(open.connects(), 1);

  // A bad file: the reload fails naming it, the old certificate stays.
  std::ofstream(cert, std::ios::trunc) << "not a certificate\n";
  try {
    server.reload_tls();
    FAIL() << "a bad certificate should not load";
  } catch (const TlsError& e) {
    EXPECT_NE(std::string(e.what()).find(cert), std::string::npos) << e.what();
  }
  EXPECT_EQ(TestCertificates::served_serial(server.port()), "1002");
}

TEST(Tls, BadFilesGiveErrorsNamingTheSetting) {
  auto expect_error = [](TlsOptions o, const std::string& want) {
    o.cert_name = "http.tls.cert_file";
    o.key_name = "http.tls.key_file";
    o.client_ca_name = "http.tls.client_ca_file";
    try {
      Server server(path_echo, tls_options(o));
      ADD_FAILURE() << "expected an error with: " << want;
    } catch (const TlsError& e) {
      EXPECT_NE(std::string(e.what()).find(want), std::string::npos) << e.what();
    }
  };
  const std::string missing = certs().file("nope.pem");
  expect_error(certs().server_tls(missing), "http.tls.cert_file: cannot read " + missing);
  expect_error(certs().server_tls({}, missing), "http.tls.key_file: cannot read " + missing);
  expect_error(certs().server_tls(certs().server, certs().client_key), "does not match the certificate");
  expect_error(certs().server_tls(certs().server_key, certs().server_key), "is not a PEM certificate");
  auto ca = certs().server_tls();
  ca.client_ca_file = missing;
  expect_error(ca, "http.tls.client_ca_file: cannot read");
  // An expired certificate: a warning, the server starts (and clients refuse it).
  Server expired(path_echo, tls_options(certs().server_tls(certs().expired, certs().expired_key)));
  auto c = HttpClient::from_url(expired.url(), 5s, trust(certs().ca));
  try {
    c.get("/x");
    FAIL() << "an expired certificate should not verify";
  } catch (const ClientError& e) {
    EXPECT_NE(std::string(e.what()).find("expired"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace fogrig::web
