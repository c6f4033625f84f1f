// The daemon's composition root: one rig (an IMU on a serial line, optionally a turntable and
// a thermal chamber), the database, the procedure engine and the HTTP API, wired together.
// Used by `fogrigd` and `fogrig demo`; it knows nothing of the simulator (the demo starts the
// virtual rig and passes its endpoints).
//
// Threads: an io_context with `io_threads` threads runs the serial links (one per unit, each on
// its own strand, with its own acquisition and stream recorder); the HTTP server has
// its own pool; the sample writer and the engine have their own threads; a poller thread reads
// the turntable's and chamber's state every `poll_interval` (wall) while no run is active, so
// GET /api/v1/rig shows live state without ever blocking on a device. Construction opens
// everything (throws on a bad IMU device, database or port); a turntable or chamber that does
// not answer at start is only a warning (its link reconnects; a step that needs it fails).
// Destruction stops a running run (status stopped), flushes the samples and closes the links.
#pragma once

#include <chrono>
#include <cstdint>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "certificate/equipment.hpp"
#include "daq/fog_frame.hpp"
#include "lab/uploader.hpp"
#include "procedures/engine.hpp"
#include "rig/chamber_watlow.hpp"
#include "rig/coil_scpi.hpp"
#include "rig/turntable_acutrol.hpp"
#include "web/auth.hpp"
#include "web/tls.hpp"

namespace fogrig::app {

// One FOG unit on its own serial line (config "units": [{"name", "device", "baud", "type",
// "rate_hz"}], docs/daemon.md).
struct UnitOptions {
  std::string name = "imu";  // [A-Za-z0-9_.-]+, unique: stream unit_name, metrics label, plan params.unit
  std::string device;
  unsigned baud = 921600;
  // The declared type (config "type": "space4" | "lv6"), or nullopt for "auto": the type the
  // first frame carries.
  std::optional<daq::UnitType> type;
  double rate_hz = 0.0;  // sent as =DR; 0 = the type's nominal rate (200 space, 800 lv6)
};

struct DaemonOptions {
  std::string db_path = "fogrig.db";
  // Who holds the database (storage::DatabaseLock, for the message a second writer gets).
  std::string program = "fogrigd";
  // The units; the first is the primary (the rig clock and the pipelines' stream unless a plan
  // names another with params.unit). Empty: one unit "imu" (type auto) from imu_device,
  // imu_baud, imu_rate_hz — the single-unit config "imu": {"device", "baud", "rate_hz"}.
  std::vector<UnitOptions> units;
  std::string imu_device;  // e.g. /dev/ttyUSB0 or the virtual rig's pty (with "units": the primary's)
  unsigned imu_baud = 921600;
  double imu_rate_hz = 0.0;  // 0 = the nominal rate of the type on the line
  std::string http_bind = "127.0.0.1";
  int http_port = 8080;  // 0 = pick a free port; -1 = no HTTP server
  // Limits of the HTTP server (web/server.hpp ServerOptions; docs/api.md "Limits"): config
  // http.read_timeout_ms, http.max_body_bytes, http.max_connections,
  // http.max_connections_per_address.
  std::chrono::milliseconds http_read_timeout{30'000};
  std::size_t http_body_limit = 1 << 20;
  std::size_t http_max_connections = 1024;
  std::size_t http_max_connections_per_address = 128;
  // TLS on the listener (config http.tls {"cert_file", "key_file", "client_ca_file"?},
  // web/tls.hpp; the error messages name those keys). A non-loopback http.bind without TLS is
  // refused unless http_allow_plain_http (config http.allow_plain_http: a proxy in front
  // terminates TLS), which is then a warning at every start.
  std::optional<web::TlsOptions> http_tls;
  bool http_allow_plain_http = false;
  int io_threads = 1;
  nlohmann::json rig_config = nlohmann::json::object();
  nlohmann::json sim_config;  // the truth of a simulated rig, stored with each run
  std::string static_dir;     // operator page files; empty = none
  // Optional devices: config "turntable" {"host","port"} (TCP) or {"device","baud"} (serial),
  // "timeout_ms", "axes", "zero_azimuth_deg", "wobble_arcsec"; "chamber"
  // {"host","port","unit_id","timeout_s"} (Modbus TCP).
  std::optional<rig::AcutrolOptions> turntable;
  int turntable_axes = 2;  // axes 1..N whose state the poller reads
  // ψ0: the surveyed azimuth of X_P at θ1 = 0 (turntable.zero_azimuth_deg), required with a
  // turntable (NaN = not given: from_json and the daemon's start refuse it, naming the key).
  double zero_azimuth_deg = std::numeric_limits<double>::quiet_NaN();
  // The table's wobble from its specification (turntable.wobble_arcsec, 1σ of the rotation axis's
  // tilt from the plate's normal, ″; 0 = not given): the rate ladder's skew-gyro budget takes it.
  double turntable_wobble_arcsec = 0.0;
  std::optional<rig::WatlowOptions> chamber;
  // The Helmholtz coil's current source (config "coil": {"host", "port", "timeout_ms",
  // "ut_per_a", "azimuth_deg", "elevation_deg", "ut_per_a_rel_uncertainty", "max_current_a"},
  // docs/daemon.md): the source's endpoint, and the coil's calibrated constant and the direction
  // of its axis in the lab, which the magnetic pipeline reads from the run's rig configuration.
  std::optional<rig::ScpiCoilOptions> coil;
  struct CoilConstants {
    double ut_per_a = 0.0;  // required
    double azimuth_deg = 0.0;
    double elevation_deg = 0.0;
    double ut_per_a_rel_uncertainty = 0.0;
    double max_current_a = 0.0;  // 0 = the source's own limit (CURR? MAX at start)
  } coil_constants;
  double ambient_c = 22.0;                        // the chamber's safe-state set point, °C
  std::chrono::milliseconds poll_interval{1000};  // device state refresh while idle
  // Bearer tokens of the API (config "auth": {"tokens": [{"name","role","sha256"}],
  // "open_reads_on_loopback", "max_failures", "failure_window_s"}); disabled without "auth",
  // which only a loopback http.bind allows.
  web::AuthOptions auth;
  // The rig's equipment with serial numbers and calibration due dates (config "equipment":
  // [{"kind", "model", "serial", "calibration_due", "name"}], docs/daemon.md): what an
  // acceptance checks for overdue calibrations and its certificate lists.
  std::vector<certificate::Equipment> equipment;
  // The station that issues certificates (config "station": {"id", "name", "key"}): its id goes
  // into each certificate id, its name (default rig.name, else the id) on the certificate, and
  // `key` is the Ed25519 private key (`fogrig keygen`) the daemon signs with. No key: the
  // certificate routes are absent. A key that cannot be read fails the start, naming station.key.
  std::string station_id = "fogrig";
  std::string station_name;
  std::string station_key;
  // The sheets POST /api/v1/acceptances names by "spec" (config acceptance.specs_dir; fogrigd
  // defaults to the shipped specs/ of its build, as it does the operator page): <dir>/<name>.json.
  std::string specs_dir;
  // The background uploader to the lab store (config "lab": {"postgres", "rig_id",
  // "interval_s", "max_chunk_bytes", "connect_timeout_s", "statement_timeout_s", "io_timeout_s"},
  // docs/daemon.md; lab/uploader.hpp). Absent: no uploader.
  // Its db_path is the daemon's.
  std::optional<lab::UploaderOptions> lab;

  // Reads the daemon's JSON config (docs/daemon.md); throws std::invalid_argument naming the key.
  static DaemonOptions from_json(const nlohmann::json& j);
  // `units`, or the one unit of the imu_* fields when it is empty.
  std::vector<UnitOptions> unit_list() const;
};

// The message of a missing turntable.zero_azimuth_deg (daemon config and Daemon start).
inline constexpr const char* kZeroAzimuthRequired =
    "is required with a turntable: ψ0, the surveyed azimuth (°, from North) of the unit's X_P axis at "
    "table angle 0 (Z up) — the rig's survey, never a default";

class Daemon {
 public:
  explicit Daemon(DaemonOptions options);
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  procedures::Engine& engine();
  // Starts a run as POST /api/v1/runs does: asks every unit ?ID, checks `units`
  // ({"unit_serial"?, "unit_serials"?}, UnitIdentities::check_run: web::BadRequest naming the
  // field), starts it on the engine (its PlanError / StateError) and records each stream's unit.
  std::int64_t start_run(const std::string& procedure, const nlohmann::json& params,
                         const std::string& operator_name,
                         const nlohmann::json& units = nlohmann::json::object());
  // http://127.0.0.1:PORT (https:// with TLS), or empty without a server.
  std::string url() const;
  // Re-reads the TLS certificate and key (SIGHUP) for new connections; the rig, the runs and
  // open connections go on. Logs the outcome; false when the files are bad (the old
  // certificate stays) or there is no TLS. Thread-safe.
  bool reload_tls();
  // Devices and link statistics (GET /api/v1/rig, docs/api.md): {"imu" (the primary unit),
  // "units" (every unit: name, type, link state and counters), "turntable", "chamber",
  // "storage", "simulated"}; each device has "configured" (false: nothing else).
  // Never blocks on a device (last known values).
  nlohmann::json rig_status() const;
  // The lab uploader, or null without config "lab".
  lab::LabUploader* lab_uploader();
  // The drivers, or null when not configured.
  rig::Turntable* turntable();
  rig::Chamber* chamber();
  // Runs that were found running at start-up and marked interrupted.
  const std::vector<std::int64_t>& interrupted_at_start() const;

 private:
  void start();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace fogrig::app
