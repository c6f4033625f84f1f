// fogrig demo: the virtual rig and the daemon in one process; runs a procedure, prints a
// summary (estimates beside the injected truth) and serves the API until Ctrl-C (or --exit).
#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <thread>

#include "app/commands/demo_acceptance.hpp"
#include "app/commands/registry.hpp"
#include "app/runtime/daemon.hpp"
#include "app/runtime/signals.hpp"
#include "app/runtime/virtual_operator.hpp"
#include "core/sha256.hpp"
#include "procedures/catalog.hpp"
#include "procedures/plan.hpp"
#include "service/acceptance_service.hpp"
#include "sim/control_client.hpp"
#include "sim/virtual_rig.hpp"
#include "storage/run_store.hpp"
#include "web/auth.hpp"
#include "web/ui/static_dir.hpp"

namespace fogrig::app {
namespace {

using nlohmann::json;

struct DemoOptions {
  std::string procedure = "noise";
  std::vector<std::string> params;
  std::string speed = "max";
  std::string db = "fogrig-demo.db";
  int port = 8080;
  std::string sim_config;
  bool exit_after = false;
  bool quiet = false;
  std::int64_t resume = 0;        // run id; 0 = start --procedure
  std::string plan;               // a user plan (JSON file) instead of --procedure
  std::string token_file;         // where the fresh viewer/operator tokens are written; empty = nowhere
  std::string static_dir;         // the operator page's files; empty = the page this build made
  bool manual_prompts = false;    // the virtual operator performs prompt actions, a person answers
  std::string lab_postgres;       // the lab store (libpq conninfo or URL); empty = no uploader
  std::string rig_id;             // this demo's rig id in the lab store
  double lab_backoff_max_s = 60;  // the uploader's longest wait between failed attempts
  std::string tls_cert;           // TLS on the API (with tls_key); empty = plain HTTP on loopback
  std::string tls_key;
  std::string tls_client_ca;  // mutual TLS: clients need a certificate of this CA
};

// --exit with --lab-postgres: the run's final state is in the lab store before the demo exits
// (at most 60 s; the uploader's last error otherwise).
void flush_lab(Daemon& daemon) {
  lab::LabUploader* up = daemon.lab_uploader();
  if (!up) return;
  if (up->flush(std::chrono::seconds(60))) {
    const auto st = up->status();
    std::cout << fmt::format("lab: uploaded as rig {} ({} rows, {} chunk bytes sent)\n", st.rig_id,
                             st.rows_sent, st.chunk_bytes_sent);
  } else {
    std::cout << fmt::format("lab: not everything is in the lab store yet: {}\n",
                             up->status().last_error.empty() ? "timed out" : up->status().last_error);
  }
}

// The rig's pace: --speed while a run acquires; real time while no run is active or the active
// run waits for a person (at a prompt, or paused by the operator) — live data without burning
// the CPU or filling the database. (A run a suspender paused stays fast: it waits on rig time.)
// A run started over the API (the operator page) so runs at --speed as the demo's own run does.
class Pacer {
 public:
  Pacer(sim::VirtualRig& rig, procedures::Engine& engine, sim::Speed speed)
      : rig_(rig), engine_(engine), speed_(speed), thread_([this] { loop(); }) {}
  ~Pacer() {
    stop_ = true;
    thread_.join();
  }
  Pacer(const Pacer&) = delete;
  Pacer& operator=(const Pacer&) = delete;

 private:
  void loop() {
    bool fast = true;  // the rig was started at speed_
    while (!stop_) {
      bool want = false;
      try {
        want = engine_.active_run().has_value() && engine_.open_prompt().is_null() &&
               engine_.progress().value("state", "") != "paused";
      } catch (const std::exception&) {
        want = false;
      }
      if (want != fast) {
        rig_.set_speed(want ? speed_ : sim::Speed::real_time());
        fast = want;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }

  sim::VirtualRig& rig_;
  procedures::Engine& engine_;
  const sim::Speed speed_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// The demo's API always needs tokens: a fresh viewer and operator token per start, configured
// by their SHA-256 only; written (mode 0600) to --token-file for a person or a test to use.
struct DemoTokens {
  std::string viewer = web::random_token();
  std::string op = web::random_token();

  web::AuthOptions auth() const {
    web::AuthOptions a;
    a.enabled = true;
    a.tokens.push_back({"demo viewer", web::Role::viewer, core::sha256(viewer)});
    a.tokens.push_back({"demo operator", web::Role::operator_, core::sha256(op)});
    return a;
  }

  void write(const std::string& path) const {
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    if (fd < 0)
      throw CommandError(fmt::format("--token-file: cannot write {}: {}", path, std::strerror(errno)));
    const std::string text = json{{"viewer", viewer}, {"operator", op}}.dump() + "\n";
    const bool ok =
        ::fchmod(fd, 0600) == 0 && ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
    const int err = errno;
    ::close(fd);
    if (!ok) throw CommandError(fmt::format("--token-file: cannot write {}: {}", path, std::strerror(err)));
  }
};

json load_json_file(const std::string& path, const char* what) {
  std::ifstream in(path);
  if (!in) throw CommandError(std::string(what) + ": cannot open " + path);
  try {
    return json::parse(in);
  } catch (const json::parse_error& e) {
    throw CommandError(std::string(what) + ": " + path + " is not valid JSON: " + e.what());
  }
}

std::string number_or_dash(const json& v) {
  return v.is_number() ? fmt::format("{:.6g}", v.get<double>()) : std::string("-");
}

// The run and every pipeline result, generically: each parameter's estimate beside the truth the
// virtual rig injected (when the pipeline knows it), and the result's tests and verdict.
void print_summary(std::ostream& out, const storage::RunRecord& run,
                   const std::vector<storage::ResultRecord>& results, double wall_s) {
  const double rig_s = run.progress.contains("rig_elapsed_s") && run.progress["rig_elapsed_s"].is_number()
                           ? run.progress["rig_elapsed_s"].get<double>()
                           : 0.0;
  out << fmt::format("run {} ({}) {}: {:.0f} s of rig time in {:.1f} s ({:.0f}x real time)\n", run.id,
                     run.procedure, storage::to_string(run.status), rig_s, wall_s,
                     wall_s > 0 ? rig_s / wall_s : 0.0);
  if (!run.reason.empty()) out << "  reason: " << run.reason << "\n";
  if (results.empty()) out << "  no pipeline results\n";
  constexpr std::size_t kMaxRows = 48;  // the rest: fogrig export / GET /api/v1/runs/{id}/results
  for (const auto& r : results) {
    const json& res = r.result;
    const bool several = results.front().stream != results.back().stream;  // by stream: several units
    out << fmt::format("  pipeline {}{}: {}\n", r.pipeline,
                       several ? fmt::format(" (stream {}{})", r.stream,
                                             res.contains("unit_serial") && res["unit_serial"].is_string()
                                                 ? ", unit " + res["unit_serial"].get<std::string>()
                                                 : std::string())
                               : std::string(),
                       res.value("verdict", res.contains("error") ? "error" : ""));
    if (res.contains("error")) out << "    error: " << res["error"].dump() << "\n";
    const json params = res.value("parameters", json::array());
    if (!params.empty())
      out << fmt::format("    {:<22} {:>13} {:>11} {:>13} {:>9}  {}\n", "parameter", "estimate", "std error",
                         "injected", "error", "unit");
    // The noise pipeline lists the coefficients its data cannot resolve, with their 95 % bounds.
    const json diag = res.value("diagnostics", json::object());
    const json unresolved = diag.is_object() ? diag.value("unresolved", json::object()) : json::object();
    std::size_t rows = 0;
    for (const auto& p : params) {
      if (++rows > kMaxRows) {
        out << fmt::format("    … {} more parameters (fogrig export --run {} --format json)\n",
                           params.size() - kMaxRows, run.id);
        break;
      }
      std::string err = "-";
      if (p.contains("truth") && p["truth"].is_number() && p["estimate"].is_number()) {
        const double truth = p["truth"].get<double>(), est = p["estimate"].get<double>();
        err = truth != 0 ? fmt::format("{:+.1f}%", 100.0 * (est - truth) / truth)
                         : fmt::format("{:+.3g}", est - truth);
      }
      const std::string name = p.value("name", "?");
      std::string estimate = number_or_dash(p.value("estimate", json()));
      if (unresolved.is_object() && unresolved.contains(name) && unresolved[name].is_number()) {
        const double bound = unresolved[name].get<double>();
        estimate = fmt::format("not resolved (< {:.3g})", bound);
        // No estimate to compare: whether the injected value is under the stated bound.
        if (p.contains("truth") && p["truth"].is_number())
          err = p["truth"].get<double>() <= bound ? "under" : "OVER";
      }
      out << fmt::format("    {:<22} {:>13} {:>11} {:>13} {:>9}  {}\n", name, estimate,
                         number_or_dash(p.value("std_error", json())),
                         number_or_dash(p.value("truth", json())), err, p.value("unit", ""));
    }
    for (const auto& t : res.value("tests", json::array()))
      out << fmt::format("    test {:<18} F = {}  (1 %: {})  {}\n", t.value("name", "?"),
                         number_or_dash(t.value("statistic", json())),
                         number_or_dash(t.value("critical_1", json())),
                         t.value("significant_1", false)   ? "significant at 1 %"
                         : t.value("significant_5", false) ? "significant at 5 %"
                                                           : "not significant");
  }
}

// The sim's device ports default to fixed numbers (a standalone `fogrig sim` a person pokes
// with nc / mbpoll); the demo picks free ones unless its --sim-config names them.
void free_ports_unless_given(sim::SimConfig& config, const json& given) {
  auto named = [&](const char* section) {
    return given.is_object() && given.contains(section) && given[section].is_object() &&
           given[section].contains("port");
  };
  if (!named("turntable")) config.turntable.port = 0;
  if (!named("chamber")) config.chamber.port = 0;
  if (!named("coil")) config.coil.port = 0;
  if (!named("control")) config.control.port = 0;
}

std::string host_of(const json& ep) { return ep.value("host", std::string("127.0.0.1")); }
unsigned short port_of(const json& ep, const char* device) {
  const int p = ep.value("port", 0);
  if (p < 1 || p > 65535)
    throw std::runtime_error(fmt::format("virtual rig: bad {} endpoint {}", device, ep.dump()));
  return static_cast<unsigned short>(p);
}

int run_demo(const DemoOptions& o) {
  if (o.lab_postgres.empty() != o.rig_id.empty())
    throw CommandError("--lab-postgres and --rig-id: give both (the lab store, and this rig's id in it)");
  sim::SimConfig config = sim::SimConfig::defaults();
  json given;
  if (!o.sim_config.empty()) {
    given = load_json_file(o.sim_config, "--sim-config");
    try {
      config = sim::parse_sim_config(given);
    } catch (const sim::SimConfigError& e) {
      throw CommandError(std::string("--sim-config: ") + e.what());
    }
  }
  free_ports_unless_given(config, given);
  const auto& catalog = procedures::Catalog::builtin();
  json params;
  double planned_s = 0;  // the expanded plan's rig time (a built-in procedure)
  std::optional<procedures::Plan> user_plan;
  std::optional<DemoAcceptance> acceptance;  // --procedure acceptance: a mode, not a procedure
  if (o.procedure == "acceptance" && o.plan.empty() && o.resume == 0) {
    acceptance = DemoAcceptance::prepare(o.params, config);
  } else if (!o.plan.empty()) {
    if (o.resume != 0) throw CommandError("--plan and --resume: give one of them");
    if (!o.params.empty()) throw CommandError("--param: not with --plan (the plan is explicit)");
    try {
      user_plan = procedures::Plan::from_json(load_json_file(o.plan, "--plan"));
    } catch (const procedures::PlanError& e) {
      throw CommandError(std::string("--plan ") + o.plan + ": " + e.what());
    }
  } else if (o.resume == 0) {
    try {
      params = catalog.params_from_strings(o.procedure, o.params);
      // Validates before starting anything; the duration is printed when the run starts.
      planned_s = catalog.expand(o.procedure, params, demo_rig_info(config)).duration_s();
    } catch (const procedures::PlanError& e) {
      throw CommandError(e.what());
    }
  } else {
    if (!o.params.empty()) throw CommandError("--resume: a resumed run keeps its parameters (no --param)");
    if (!std::filesystem::exists(o.db))
      throw CommandError(fmt::format("--resume {}: no database at {}", o.resume, o.db));
    storage::RunStore store(o.db);
    const auto r = store.get_run(o.resume);
    if (!r) throw CommandError(fmt::format("--resume {}: no such run in {}", o.resume, o.db));
    if (storage::is_final(r->status))
      throw CommandError(fmt::format("--resume {}: the run is {}; only an interrupted run can be resumed",
                                     o.resume, storage::to_string(r->status)));
  }
  sim::Speed speed;
  try {
    speed = sim::parse_speed(o.speed);
  } catch (const std::invalid_argument& e) {
    throw CommandError(std::string("--speed: ") + e.what());
  }

  std::string static_dir = o.static_dir;
  if (static_dir.empty()) {
    static_dir = web::operator_page_dir();
  } else if (!std::filesystem::is_regular_file(std::filesystem::path(static_dir) / "index.html")) {
    throw CommandError(fmt::format("--static-dir: no index.html in {}", static_dir));
  }

  const DemoTokens tokens;
  if (!o.token_file.empty()) tokens.write(o.token_file);

  SignalWatcher signals;
  sim::VirtualRig rig(config);
  rig.start(speed);
  const json endpoints = rig.endpoints();

  DaemonOptions d;
  d.db_path = o.db;
  d.program = "fogrig demo";
  d.imu_device = endpoints["imu"]["device"].get<std::string>();
  d.imu_baud = endpoints["imu"].value("baud", 921600u);
  d.imu_rate_hz = config.imu.rate_hz;
  if (rig.unit_count() > 1) {  // a batch on the fixture: the daemon records every unit in each run
    for (std::size_t k = 0; k < rig.unit_count(); ++k) {
      const json& u = endpoints["units"][k];
      UnitOptions unit;
      const std::string serial = u.value("serial", std::string());
      unit.name = serial.empty() ? fmt::format("u{}", k + 1) : serial;
      unit.device = u["device"].get<std::string>();
      unit.baud = u.value("baud", 921600u);
      const std::string type = u.value("type", std::string());  // the sim's storage name
      if (type == "space4") unit.type = daq::UnitType::space;
      if (type == "lv6") unit.type = daq::UnitType::launch_vehicle;
      unit.rate_hz = u.value("rate_hz", 0.0);
      d.units.push_back(unit);
    }
  }
  d.http_port = o.port;
  if (!o.tls_cert.empty() || !o.tls_key.empty()) {
    if (o.tls_cert.empty() || o.tls_key.empty()) throw CommandError("--tls-cert and --tls-key go together");
    web::TlsOptions tls;
    tls.cert_file = o.tls_cert;
    tls.key_file = o.tls_key;
    tls.client_ca_file = o.tls_client_ca;
    tls.cert_name = "--tls-cert";
    tls.key_name = "--tls-key";
    tls.client_ca_name = "--tls-client-ca";
    d.http_tls = tls;
  } else if (!o.tls_client_ca.empty()) {
    throw CommandError("--tls-client-ca needs --tls-cert and --tls-key");
  }
  if (!o.lab_postgres.empty()) {
    lab::UploaderOptions lo;
    lo.conninfo = o.lab_postgres;
    lo.push.rig_id = o.rig_id;
    lo.backoff_max = std::chrono::milliseconds(static_cast<std::int64_t>(o.lab_backoff_max_s * 1000.0 + 0.5));
    lo.backoff_min = std::min(lo.backoff_min, lo.backoff_max);
    d.lab = lo;
  }
  d.sim_config = rig.truth();
  // The rig as its survey knows it, never the truth: the site, and ψ0 with the survey error
  // the virtual rig models (sim config turntable.survey_error_arcsec, drawn from the seed).
  d.rig_config = {{"virtual", true},
                  {"endpoints", endpoints},
                  {"site",
                   {{"lat_deg", config.site.lat_deg},
                    {"lon_deg", config.site.lon_deg},
                    {"height_m", config.site.height_m}}}};
  d.ambient_c = config.chamber.ambient_c;
  d.auth = tokens.auth();
  d.static_dir = static_dir;
  // The sheets this build ships, as fogrigd serves them by default: POST /api/v1/acceptances
  // (the operator page's "start an acceptance") names one by "spec".
  d.specs_dir = service::shipped_specs_dir();
  // Without --token-file nobody holds a token: reads (the web page, curl) are then open on
  // loopback, and control stays with the operator token only the virtual operator has.
  d.auth.open_reads_on_loopback = o.token_file.empty();
  if (endpoints.contains("turntable")) {
    rig::AcutrolOptions t;
    t.endpoint.host = host_of(endpoints["turntable"]);
    t.endpoint.port = port_of(endpoints["turntable"], "turntable");
    d.turntable = t;
    d.turntable_axes = config.turntable.axes;
    d.zero_azimuth_deg = config.surveyed_zero_azimuth_deg();
    d.turntable_wobble_arcsec = config.turntable.wobble_arcsec;  // the table's specification
  }
  if (endpoints.contains("chamber")) {
    rig::WatlowOptions c;
    c.host = host_of(endpoints["chamber"]);
    c.port = port_of(endpoints["chamber"], "chamber");
    d.chamber = c;
  }
  if (endpoints.contains("coil")) {
    // The coil's calibrated constant and the survey of its axis: the rig's, here the sim's
    // values (the virtual rig models no calibration error of the coil).
    rig::ScpiCoilOptions c;
    c.endpoint.host = host_of(endpoints["coil"]);
    c.endpoint.port = port_of(endpoints["coil"], "coil");
    d.coil = c;
    d.coil_constants.ut_per_a = config.coil.ut_per_a;
    d.coil_constants.azimuth_deg = config.coil.azimuth_deg;
    d.coil_constants.elevation_deg = config.coil.elevation_deg;
  }
  std::optional<Daemon> daemon_holder;
  try {
    daemon_holder.emplace(d);
  } catch (const web::TlsError& e) {
    throw CommandError(e.what());
  }
  Daemon& daemon = *daemon_holder;
  signals.on_hangup([&daemon] { daemon.reload_tls(); });  // SIGHUP: a renewed certificate
  std::cout << fmt::format("fogrig demo: virtual rig {} · database {} · API {}\n", endpoints.dump(), o.db,
                           daemon.url());
  if (d.turntable)
    std::cout << fmt::format(
        "turntable: surveyed ψ0 {:.6f}° handed to the daemon (true {:.6f}°, survey error {:+.2f}″, σ {}″)\n",
        d.zero_azimuth_deg, config.turntable.zero_azimuth_deg,
        (d.zero_azimuth_deg - config.turntable.zero_azimuth_deg) * 3600.0,
        config.turntable.survey_error_arcsec);

  VirtualOperatorOptions vo;
  // Over TLS the virtual operator trusts the demo's own certificate; with mutual TLS it has no
  // client certificate and answers the engine directly.
  vo.api_url = o.tls_client_ca.empty() ? daemon.url() : std::string();
  vo.api_tls.ca_file = o.tls_cert;
  vo.api_token = tokens.op;
  vo.db_path = o.db;
  vo.answer_prompts = !o.manual_prompts;
  std::shared_ptr<sim::ControlClient> control;
  if (endpoints.contains("control")) {
    control = std::make_shared<sim::ControlClient>(host_of(endpoints["control"]),
                                                   port_of(endpoints["control"], "control"));
    vo.perform = [control](const json& request) { return control->call(request); };
  }
  VirtualOperator virtual_operator(daemon.engine(), vo);
  Pacer pacer(rig, daemon.engine(), speed);

  if (acceptance) {
    if (!vo.perform) throw CommandError("--procedure acceptance: the virtual rig has no control endpoint");
    const int rc = acceptance->run(daemon, vo.perform, o.db, signals, std::cout);
    if (o.exit_after) flush_lab(daemon);
    if (!o.exit_after && !signals.triggered()) {
      if (!daemon.url().empty()) std::cout << fmt::format("API: {}/api/v1/units\n", daemon.url());
      std::cout << "serving; Ctrl-C to stop\n" << std::flush;
      signals.wait();
    }
    return rc;
  }
  const auto t0 = std::chrono::steady_clock::now();
  std::int64_t run = 0;
  if (o.resume != 0) {
    try {
      run = daemon.engine().resume(o.resume);
    } catch (const procedures::StateError& e) {
      throw CommandError(fmt::format("--resume {}: {}", o.resume, e.what()));
    } catch (const procedures::PlanError& e) {
      throw CommandError(fmt::format("--resume {}: {}", o.resume, e.what()));
    }
    storage::RunStore store(o.db);
    std::cout << fmt::format("run {}: {} resumed (speed {})\n", run, store.get_run(run)->procedure, o.speed)
              << std::flush;
  } else if (user_plan) {
    try {
      run = daemon.engine().start_plan(*user_plan, "demo");
    } catch (const procedures::PlanError& e) {
      throw CommandError(std::string("--plan ") + o.plan + ": " + e.what());
    }
    std::cout << fmt::format("run {}: plan {} ({}) started ({:.0f} s of rig time at speed {})\n", run, o.plan,
                             user_plan->procedure, user_plan->duration_s(), o.speed)
              << std::flush;
  } else {
    run = daemon.start_run(o.procedure, params, "demo");  // asks ?ID: the run records the unit
    std::cout << fmt::format("run {}: {} started ({:.0f} s of rig time at speed {})\n", run, o.procedure,
                             planned_s, o.speed)
              << std::flush;
  }
  std::thread progress([&] {
    while (daemon.engine().active_run() == run) {
      if (signals.wait_for(std::chrono::seconds(2))) {
        std::cout << "interrupted: stopping the run\n" << std::flush;
        try {
          daemon.engine().control(run, procedures::Control::stop);
        } catch (const procedures::StateError&) {
        }
        return;
      }
      const json p = daemon.engine().progress();
      if (!o.quiet && p.contains("fraction"))
        std::cout << fmt::format("  {:5.1f} %  step {}  eta {}\n", 100.0 * p["fraction"].get<double>(),
                                 p.value("step", "-"),
                                 p.contains("eta_s") && p["eta_s"].is_number()
                                     ? fmt::format("{:.0f} s", p["eta_s"].get<double>())
                                     : "-")
                  << std::flush;
    }
  });
  const auto status = daemon.engine().wait(run);
  progress.join();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  {
    storage::RunStore store(o.db);
    print_summary(std::cout, *store.get_run(run), store.results(run), wall);
  }
  if (virtual_operator.answered() > 0)
    std::cout << fmt::format("virtual operator: {} prompts answered, {} actions performed\n",
                             virtual_operator.answered(), virtual_operator.performed());
  if (!daemon.url().empty()) {
    std::cout << fmt::format("API: {}/api/v1/runs/{}   results: {}/api/v1/runs/{}/results\n", daemon.url(),
                             run, daemon.url(), run);
    std::cout << (o.token_file.empty()
                      ? std::string(
                            "API reads open on loopback; to start or stop runs over HTTP, run the demo with "
                            "--token-file PATH and send the operator token as 'Authorization: Bearer …'\n")
                      : fmt::format(
                            "API tokens (viewer, operator) in {}: send them as 'Authorization: Bearer …'\n",
                            o.token_file));
    if (!static_dir.empty())
      std::cout << fmt::format("operator page: {}/ (files from {})\n", daemon.url(), static_dir);
  }
  std::cout << std::flush;
  if (o.exit_after) flush_lab(daemon);
  if (!o.exit_after && !signals.triggered()) {
    std::cout << "serving; Ctrl-C to stop\n" << std::flush;
    signals.wait();
  }
  return status == storage::RunStatus::completed ? 0 : 1;
}

FOGRIG_COMMAND(
    "demo", "Run a procedure on the virtual rig with the daemon, print a summary, serve the API",
    [](CLI::App& sub) -> CommandAction {
      auto o = std::make_shared<DemoOptions>();
      sub.add_option("--procedure", o->procedure,
                     "procedure to run, or 'acceptance' (--param spec=FILE: the sheet's procedures, then "
                     "each unit's acceptance; docs/acceptance.md)")
          ->capture_default_str();
      sub.add_option("--param", o->params, "procedure parameter name=value (repeatable)");
      sub.add_option("--speed", o->speed, "max, or a factor of real time (1 = real time)")
          ->capture_default_str();
      sub.add_option("--db", o->db, "database file (runs are added to an existing one)")
          ->capture_default_str();
      sub.add_option("--port", o->port, "HTTP port (0 = any free port)")
          ->check(CLI::Range(0, 65535))
          ->capture_default_str();
      sub.add_option("--sim-config", o->sim_config, "virtual rig configuration (JSON, docs/sim-config.md)");
      sub.add_option("--plan", o->plan, "run this plan (JSON, docs/procedures.md) instead of --procedure");
      sub.add_option("--resume", o->resume, "continue the interrupted run ID of --db (no --procedure)")
          ->check(CLI::PositiveNumber);
      sub.add_option(
          "--token-file", o->token_file,
          "write fresh API tokens {\"viewer\", \"operator\"} here (mode 0600); the API needs them");
      sub.add_option("--static-dir", o->static_dir,
                     "serve the operator page from this directory (default: the page this build made)");
      sub.add_flag("--manual-prompts", o->manual_prompts,
                   "the virtual operator performs prompt actions on the rig but leaves the answers to a "
                   "person (the operator page)");
      sub.add_option("--lab-postgres", o->lab_postgres,
                     "upload the runs to this lab store (libpq connection string or postgresql:// URL; "
                     "docs/lab.md), with --rig-id");
      sub.add_option("--rig-id", o->rig_id, "this rig's id in the lab store (A-Z a-z 0-9 . _ -, ≤ 64)");
      sub.add_option("--lab-backoff-max", o->lab_backoff_max_s,
                     "after failures, wait at most this many seconds between attempts to reach the lab store "
                     "(the wait starts at 1 s and doubles; default 60)")
          ->check(CLI::Range(0.1, 3600.0));
      sub.add_option("--tls-cert", o->tls_cert, "serve the API over TLS with this certificate (PEM)")
          ->check(CLI::ExistingFile);
      sub.add_option("--tls-key", o->tls_key, "the certificate's private key (PEM)")
          ->check(CLI::ExistingFile);
      sub.add_option("--tls-client-ca", o->tls_client_ca,
                     "mutual TLS: require client certificates signed by this CA (PEM)")
          ->check(CLI::ExistingFile);
      sub.add_flag("--exit", o->exit_after, "exit after the summary instead of serving");
      sub.add_flag("--quiet", o->quiet, "no progress lines");
      return [o] { return run_demo(*o); };
    });

}  // namespace
}  // namespace fogrig::app
