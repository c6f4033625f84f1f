// fogrigd: the daemon on a rig. fogrigd --config FILE (docs/daemon.md).
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <iostream>

#include "app/runtime/daemon.hpp"
#include "app/runtime/signals.hpp"
#include "service/acceptance_service.hpp"
#include "web/ui/static_dir.hpp"

// Only CLI11's option setup is outside the try below, and it throws only on a programming error
// (a duplicate option), for which terminating is right.
// NOLINTNEXTLINE(bugprone-exception-escape)
int main(int argc, char** argv) {
  spdlog::default_logger_raw();  // spdlog's registry made before any thread (see app/commands/registry.cpp)
  CLI::App app{"fogrigd — the fogrig daemon: procedures, acquisition, storage and the HTTP API", "fogrigd"};
  std::string config_path;
  app.add_option("--config", config_path, "daemon configuration (JSON)")
      ->required()
      ->check(CLI::ExistingFile);
  CLI11_PARSE(app, argc, argv);
  try {
    std::ifstream in(config_path);
    const auto config = nlohmann::json::parse(in);
    auto options = fogrig::app::DaemonOptions::from_json(config);
    // No http.static_dir in the config: serve the operator page this build made (a configured
    // value, even "", wins).
    if (!config.contains("http") || !config["http"].contains("static_dir"))
      options.static_dir = fogrig::web::operator_page_dir();
    // No acceptance.specs_dir: the sheets this build ships (specs/), found the same way.
    if (!config.contains("acceptance") || !config["acceptance"].contains("specs_dir"))
      options.specs_dir = fogrig::service::shipped_specs_dir();
    fogrig::app::SignalWatcher signals;
    fogrig::app::Daemon daemon(options);
    // The machine-read first line, in one write: the daemon's threads already log to stdout, and
    // a log line must not land inside it (a test once read the JSON with a log line appended).
    const std::string ready =
        nlohmann::json{{"url", daemon.url()}, {"db", options.db_path}, {"imu", options.imu_device}}.dump() +
        "\n";
    std::fwrite(ready.data(), 1, ready.size(), stdout);
    std::fflush(stdout);
    signals.on_hangup([&daemon] { daemon.reload_tls(); });  // SIGHUP: a renewed certificate
    signals.wait();
    spdlog::info("fogrigd: shutting down");
    return 0;
  } catch (const nlohmann::json::parse_error& e) {
    std::cerr << "fogrigd: " << config_path << " is not valid JSON: " << e.what() << "\n";
    return 2;
  } catch (const std::invalid_argument& e) {
    std::cerr << "fogrigd: " << e.what() << "\n";
    return 2;
  } catch (const fogrig::web::TlsError& e) {  // a bad http.tls file, named
    std::cerr << "fogrigd: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "fogrigd: " << e.what() << "\n";
    return 1;
  }
}
