// fogrig lab serve --postgres URL [--bind ADDR] [--port N] [--token-file F] [--tls-cert F --tls-key F]
//                  [--static-dir DIR]
// Serves the read API over the lab store across rigs (lab_api/serve_api.hpp, docs/lab.md "One API
// over the lab") and the operator page at / in its read-only lab mode; prints {"url": …} once
// listening and stops on SIGINT/SIGTERM.
#include <fmt/format.h>
#include <pthread.h>

#include <csignal>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "app/commands/registry.hpp"
#include "lab/pg.hpp"
#include "lab_api/serve_api.hpp"
#include "web/server.hpp"
#include "web/ui/static_dir.hpp"

namespace fogrig::app {
namespace {

struct LabServeCliOptions {
  std::string postgres;
  std::string bind = "127.0.0.1";
  int port = 8090;
  std::string token_file;
  std::string tls_cert, tls_key;
  std::string static_dir;  // the operator page; empty = the page this build made
  int threads = 2;
  bool no_cache = false;
};

int lab_serve(const LabServeCliOptions& o) {
  if (o.postgres.empty()) throw CommandError("--postgres: give the lab store's connection string or URL");
  if (o.tls_cert.empty() != o.tls_key.empty()) throw CommandError("--tls-cert and --tls-key go together");
  // As fogrigd: a non-loopback address needs tokens and TLS (the runs are nobody else's business).
  if (!web::is_loopback_address(o.bind)) {
    if (o.token_file.empty())
      throw CommandError(
          fmt::format("--token-file: required when --bind is not a loopback address (got {})", o.bind));
    if (o.tls_cert.empty())
      throw CommandError(
          fmt::format("--tls-cert: required when --bind is not a loopback address (got {})", o.bind));
  }
  lab_api::LabServeOptions lo;
  lo.conninfo = o.postgres;
  // The operator page, as fogrig demo serves it (the page this build made unless told).
  lo.static_dir = o.static_dir.empty() ? web::operator_page_dir() : o.static_dir;
  if (!o.static_dir.empty() &&
      !std::filesystem::is_regular_file(std::filesystem::path(o.static_dir) / "index.html"))
    throw CommandError(fmt::format("--static-dir: no index.html in {}", o.static_dir));
  lo.connections = static_cast<std::size_t>(o.threads) + 1;
  lo.cache = !o.no_cache;
  if (!o.token_file.empty()) {
    try {
      lo.auth = lab_api::load_token_file(o.token_file);
    } catch (const std::invalid_argument& e) {
      throw CommandError(fmt::format("--token-file: {}", e.what()));
    }
  }
  web::ServerOptions so;
  so.bind_address = o.bind;
  so.port = static_cast<std::uint16_t>(o.port);
  so.threads = o.threads;
  if (!o.tls_cert.empty()) {
    web::TlsOptions t;
    t.cert_file = o.tls_cert;
    t.key_file = o.tls_key;
    t.cert_name = "--tls-cert";
    t.key_name = "--tls-key";
    so.tls = t;
  }
  // Block the signals before any thread starts, so only sigwait below sees them.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  try {
    lab_api::LabApi api(lo);
    web::Server server(api.handler(), so);
    std::cout << nlohmann::json{{"url", server.url()},
                                {"lab_id", api.lab_id()},
                                {"static_dir",
                                 lo.static_dir.empty() ? nlohmann::json() : nlohmann::json(lo.static_dir)}}
                     .dump()
              << std::endl;
    int sig = 0;
    sigwait(&signals, &sig);
    server.stop();
    std::cerr << "fogrig lab serve: stopped by " << (sig == SIGINT ? "SIGINT" : "SIGTERM") << "\n";
    return 0;
  } catch (const lab::LabError& e) {
    throw CommandError(e.what());
  } catch (const web::TlsError& e) {
    throw CommandError(e.what());
  } catch (const std::system_error& e) {
    throw CommandError(fmt::format("--bind/--port: {}", e.what()));
  }
}

FOGRIG_COMMAND(
    "lab/serve", "Serve the read API over the lab store, across rigs", [](CLI::App& sub) -> CommandAction {
      auto o = std::make_shared<LabServeCliOptions>();
      sub.add_option("--postgres", o->postgres,
                     "the lab store: a libpq connection string or postgresql:// URL")
          ->required();
      sub.add_option("--bind", o->bind, "address to listen on")->capture_default_str();
      sub.add_option("--port", o->port, "port (0: any free one)")
          ->check(CLI::Range(0, 65535))
          ->capture_default_str();
      sub.add_option("--token-file", o->token_file,
                     "JSON {\"tokens\": [{\"name\", \"role\", \"sha256\"}]}: every route but health "
                     "then needs a viewer token");
      sub.add_option("--tls-cert", o->tls_cert, "PEM certificate (chain): serve HTTPS");
      sub.add_option("--tls-key", o->tls_key, "PEM private key of --tls-cert");
      sub.add_option("--static-dir", o->static_dir,
                     "serve the operator page (read-only lab mode) from this directory (default: the "
                     "page this build made)");
      sub.add_option("--threads", o->threads, "I/O threads")->check(CLI::Range(1, 64))->capture_default_str();
      sub.add_flag("--no-cache", o->no_cache,
                   "read every run-list page from the lab store (default: pages kept in memory until "
                   "the runs change, told by a LISTEN on the store)");
      return [o] { return lab_serve(*o); };
    });

}  // namespace
}  // namespace fogrig::app
