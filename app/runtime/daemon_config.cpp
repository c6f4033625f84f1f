// DaemonOptions::from_json: the daemon's JSON config (docs/daemon.md), read with core's strict
// reader. Unknown keys, wrong types and out-of-range values are std::invalid_argument naming the
// full key ("daemon config: turntable.prot: unknown key", "daemon config: chamber.port: must be
// an integer").
#include <fmt/format.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "app/runtime/daemon.hpp"
#include "core/json_reader.hpp"

namespace fogrig::app {

using core::ObjectReader;
using nlohmann::json;

namespace {

using Kind = core::JsonFieldError::Kind;

// The one place the reader's errors become the daemon config's, in its words ("must be a
// number", without what it got).
std::invalid_argument config_error(const core::JsonFieldError& e) {
  std::string problem = e.problem();
  if (e.kind() == Kind::wrong_type || e.kind() == Kind::not_object) problem = "must be " + e.expected();
  if (e.kind() == Kind::not_object && e.path().empty()) problem = "must be a JSON object";
  return std::invalid_argument("daemon config: " + (e.path().empty() ? problem : e.path() + ": " + problem));
}

// An integer key; outside lo..hi its problem is `problem` with {} the value.
std::optional<std::int64_t> int_key(ObjectReader& r, const std::string& key, std::int64_t lo, std::int64_t hi,
                                    const char* problem) {
  std::int64_t v = 0;
  if (!r.get(key, v)) return std::nullopt;
  if (v < lo || v > hi) r.fail(key, fmt::format(fmt::runtime(problem), v));
  return v;
}

// A number key that must satisfy ok(); otherwise `problem`.
template <class Ok>
std::optional<double> number_key(ObjectReader& r, const std::string& key, Ok ok, const char* problem) {
  double v = 0.0;
  if (!r.get(key, v)) return std::nullopt;
  if (!ok(v)) r.fail(key, problem);
  return v;
}

std::optional<unsigned short> port_key(ObjectReader& r, const std::string& key) {
  const auto p = int_key(r, key, 1, 65535, "must be a port 1..65535 (got {})");
  return p ? std::optional<unsigned short>(static_cast<unsigned short>(*p)) : std::nullopt;
}

std::optional<unsigned> baud_key(ObjectReader& r, const std::string& key) {
  const auto b = int_key(r, key, 50, 12000000, "must be a line rate 50..12000000 (got {})");
  return b ? std::optional<unsigned>(static_cast<unsigned>(*b)) : std::nullopt;
}

bool valid_name(const std::string& n) {
  if (n.empty() || n.size() > 64) return false;
  for (const char c : n)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-' && c != '.') return false;
  return true;
}

rig::AcutrolOptions turntable_options(const json& v, int& axes, double& zero_azimuth_deg,
                                      double& wobble_arcsec) {
  ObjectReader r(v, "turntable");
  rig::AcutrolOptions o;
  const bool tcp = r.has("host") || r.has("port");
  r.get_nonempty("host", o.endpoint.host);
  if (const auto p = port_key(r, "port")) o.endpoint.port = *p;
  r.get_nonempty("device", o.endpoint.serial_path);
  if (const auto b = baud_key(r, "baud")) o.endpoint.baud = *b;
  if (const auto n = int_key(r, "axes", 1, 3, "must be 1..3 (got {})")) axes = static_cast<int>(*n);
  if (const auto z = number_key(
          r, "zero_azimuth_deg", [](double x) { return !(x < -360 || x > 360); }, "must be −360..360"))
    zero_azimuth_deg = *z;
  if (const auto w = number_key(
          r, "wobble_arcsec", [](double x) { return x >= 0 && x <= 3600; }, "must be 0..3600 (arcseconds)"))
    wobble_arcsec = *w;
  if (const auto ms = int_key(r, "timeout_ms", 1, 60000, "must be 1..60000"))
    o.request_timeout = std::chrono::milliseconds(*ms);
  r.finish();
  if (tcp && !o.endpoint.serial_path.empty())
    core::json_fail("turntable", "give either host/port (TCP) or device/baud (serial), not both");
  if (o.endpoint.serial_path.empty() && o.endpoint.port == 0)
    core::json_fail("turntable.port", "is required (or turntable.device for a serial line)");
  return o;
}

rig::WatlowOptions chamber_options(const json& v) {
  ObjectReader r(v, "chamber");
  rig::WatlowOptions o;
  r.get_nonempty("host", o.host);
  const auto port = port_key(r, "port");
  if (const auto id = int_key(r, "unit_id", 0, 247, "must be a Modbus unit id 0..247"))
    o.unit_id = static_cast<int>(*id);
  if (const auto t = number_key(
          r, "timeout_s", [](double x) { return x > 0 && x <= 60; }, "must be > 0 and ≤ 60"))
    o.response_timeout_s = *t;
  r.finish();
  if (!port) core::json_fail("chamber.port", "is required");
  o.port = *port;
  return o;
}

rig::ScpiCoilOptions coil_options(const json& v, DaemonOptions::CoilConstants& k) {
  ObjectReader r(v, "coil");
  rig::ScpiCoilOptions o;
  r.get_nonempty("host", o.endpoint.host);
  const auto port = port_key(r, "port");
  if (const auto ms = int_key(r, "timeout_ms", 1, 60000, "must be 1..60000"))
    o.request_timeout = std::chrono::milliseconds(*ms);
  const auto ut = number_key(
      r, "ut_per_a", [](double x) { return x > 0 && x <= 1e5; }, "must be > 0 and ≤ 100000 (µT/A)");
  if (const auto a = number_key(
          r, "azimuth_deg", [](double x) { return !(x < -360 || x > 360); }, "must be −360..360"))
    k.azimuth_deg = *a;
  if (const auto e = number_key(
          r, "elevation_deg", [](double x) { return !(x < -90 || x > 90); }, "must be −90..90"))
    k.elevation_deg = *e;
  if (const auto u = number_key(
          r, "ut_per_a_rel_uncertainty", [](double x) { return x >= 0 && x < 1; },
          "must be 0..1 (relative, 1σ: 0.005 for 0.5 %)"))
    k.ut_per_a_rel_uncertainty = *u;
  if (const auto m = number_key(
          r, "max_current_a", [](double x) { return x > 0 && x <= 1000; }, "must be > 0 and ≤ 1000 (A)"))
    k.max_current_a = *m;
  r.finish();
  if (!port) core::json_fail("coil.port", "is required");
  if (!ut)
    core::json_fail("coil.ut_per_a",
                    "is required: the coil's calibrated constant (µT/A), which the magnetic pipeline uses");
  o.endpoint.port = *port;
  k.ut_per_a = *ut;
  return o;
}

web::TokenEntry token_options(const json& v, const std::string& path, std::size_t i) {
  ObjectReader r(v, path);
  web::TokenEntry t;
  r.get("name", t.name);
  std::string role, hash;
  if (!r.get("role", role)) core::json_fail(path + ".role", "is required");
  try {
    t.role = web::role_from_string(role);
  } catch (const std::invalid_argument& e) {
    r.fail("role", e.what());
  }
  if (!r.get("sha256", hash)) core::json_fail(path + ".sha256", "is required (sha256sum of the token)");
  try {
    t.sha256 = web::digest_from_hex(hash);
  } catch (const std::invalid_argument& e) {
    r.fail("sha256", e.what());
  }
  r.finish();
  if (t.name.empty()) t.name = "token " + std::to_string(i);
  return t;
}

web::AuthOptions auth_options(const json& v) {
  ObjectReader r(v, "auth");
  web::AuthOptions o;
  o.enabled = true;
  if (const json* tokens = r.array("tokens", "an array of {\"name\", \"role\", \"sha256\"}")) {
    for (std::size_t i = 0; i < tokens->size(); ++i)
      o.tokens.push_back(token_options((*tokens)[i], core::index_path("auth.tokens", i), i));
  }
  r.get("open_reads_on_loopback", o.open_reads_on_loopback);
  if (const auto n = int_key(r, "max_failures", 1, 1000000, "must be 1..1000000"))
    o.max_failures = static_cast<int>(*n);
  if (const auto n = int_key(r, "failure_window_s", 1, 86400, "must be 1..86400"))
    o.failure_window = std::chrono::seconds(*n);
  r.finish();
  if (o.tokens.empty()) core::json_fail("auth.tokens", "at least one token is required");
  return o;
}

web::TlsOptions tls_options(const json& v) {
  ObjectReader r(v, "http.tls");
  web::TlsOptions t;
  t.cert_name = "http.tls.cert_file";
  t.key_name = "http.tls.key_file";
  t.client_ca_name = "http.tls.client_ca_file";
  if (!r.get_nonempty("cert_file", t.cert_file))
    core::json_fail("http.tls.cert_file", "is required (the server certificate, PEM)");
  if (!r.get_nonempty("key_file", t.key_file))
    core::json_fail("http.tls.key_file", "is required (the certificate's private key, PEM)");
  r.get_nonempty("client_ca_file", t.client_ca_file);
  r.finish();
  return t;
}

lab::UploaderOptions lab_options(const json& v) {
  ObjectReader r(v, "lab");
  lab::UploaderOptions o;
  if (!r.get_nonempty("postgres", o.conninfo))
    core::json_fail("lab.postgres", "is required (a libpq connection string or postgresql:// URL)");
  if (!r.get("rig_id", o.push.rig_id)) core::json_fail("lab.rig_id", "is required");
  if (!valid_name(o.push.rig_id))
    r.fail("rig_id", "must be 1..64 of A-Z a-z 0-9 _ - . (got '" + o.push.rig_id + "')");
  if (const auto s = number_key(
          r, "interval_s", [](double x) { return x > 0 && x <= 3600; }, "must be > 0 and ≤ 3600"))
    o.interval = std::chrono::milliseconds(static_cast<std::int64_t>(*s * 1000.0 + 0.5));
  if (const auto n = int_key(r, "max_chunk_bytes", 65536, 1LL << 30, "must be 65536..1073741824 (got {})"))
    o.push.max_chunk_bytes = *n;
  if (const auto n = int_key(r, "connect_timeout_s", 1, 600, "must be 1..600 (got {})"))
    o.push.timeouts.connect_timeout_s = static_cast<int>(*n);
  if (const auto s = number_key(
          r, "statement_timeout_s", [](double x) { return x >= 0.1 && x <= 86400; }, "must be 0.1..86400"))
    o.push.statement_timeout_ms = static_cast<int>(*s * 1000.0 + 0.5);
  if (const auto s = number_key(
          r, "io_timeout_s", [](double x) { return x >= 0.1 && x <= 86400; }, "must be 0.1..86400"))
    o.push.timeouts.io_timeout_ms = static_cast<int>(*s * 1000.0 + 0.5);
  const auto in_range = [](double x) { return x >= 0.1 && x <= 3600; };
  if (const auto s = number_key(r, "backoff_min_s", in_range, "must be 0.1..3600"))
    o.backoff_min = std::chrono::milliseconds(static_cast<std::int64_t>(*s * 1000.0 + 0.5));
  if (const auto s = number_key(r, "backoff_max_s", in_range, "must be 0.1..3600"))
    o.backoff_max = std::chrono::milliseconds(static_cast<std::int64_t>(*s * 1000.0 + 0.5));
  if (o.backoff_max < o.backoff_min)
    r.fail("backoff_max_s", fmt::format("must be ≥ backoff_min_s ({} s; got {} s)",
                                        o.backoff_min.count() / 1000.0, o.backoff_max.count() / 1000.0));
  r.finish();
  return o;
}

// A unit's "type": a declared type, or "auto" (nullopt: the type the first frame carries).
constexpr core::EnumName<std::optional<daq::UnitType>> kUnitTypes[] = {
    {"space4", daq::UnitType::space}, {"lv6", daq::UnitType::launch_vehicle}, {"auto", std::nullopt}};

std::vector<UnitOptions> units_options(const json& v) {
  if (!v.is_array() || v.empty())
    core::json_fail("units",
                    "must be a non-empty array of {\"name\", \"device\", \"baud\", \"type\", \"rate_hz\"}");
  std::vector<UnitOptions> units;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string uk = core::index_path("units", i);
    ObjectReader r(v[i], uk);
    UnitOptions u;
    if (!r.get("name", u.name)) core::json_fail(uk + ".name", "is required");
    if (!valid_name(u.name)) r.fail("name", "must be 1..64 of A-Z a-z 0-9 _ - . (got '" + u.name + "')");
    if (!r.get_nonempty("device", u.device)) core::json_fail(uk + ".device", "is required");
    if (const auto b = baud_key(r, "baud")) u.baud = *b;
    std::string type;
    if (r.get("type", type) && !core::value_of(type, kUnitTypes))
      r.fail("type", "must be space4, lv6 or auto (got '" + type + "')");
    if (!type.empty()) u.type = *core::value_of(type, kUnitTypes);
    if (const auto rate = number_key(
            r, "rate_hz", [](double x) { return x > 0 && x <= 10000; }, "must be > 0 and ≤ 10000"))
      u.rate_hz = *rate;
    r.finish();
    for (std::size_t j = 0; j < units.size(); ++j) {
      if (units[j].name == u.name)
        r.fail("name", "duplicate unit name '" + u.name + "' (also units[" + std::to_string(j) + "])");
      if (units[j].device == u.device)
        r.fail("device", "duplicate device " + u.device + " (also units[" + std::to_string(j) + "], '" +
                             units[j].name + "')");
    }
    units.push_back(std::move(u));
  }
  return units;
}

DaemonOptions read_config(const json& j) {
  ObjectReader r(j, "");
  DaemonOptions o;
  r.get_nonempty("db", o.db_path);
  if (const json* imu = r.child("imu")) {
    ObjectReader ir(*imu, "imu");
    ir.get("device", o.imu_device);
    if (const auto b = baud_key(ir, "baud")) o.imu_baud = *b;
    if (const auto rate = number_key(
            ir, "rate_hz", [](double x) { return x > 0 && x <= 10000; }, "must be > 0 and ≤ 10000"))
      o.imu_rate_hz = *rate;
    ir.finish();
  }
  if (const json* units = r.child("units")) o.units = units_options(*units);
  if (const json* http = r.child("http")) {
    ObjectReader hr(*http, "http");
    hr.get("bind", o.http_bind);
    if (const auto p = int_key(hr, "port", -1, 65535, "must be -1 (no HTTP), 0 (any free port) or 1..65535"))
      o.http_port = static_cast<int>(*p);
    hr.get("static_dir", o.static_dir);
    if (const auto ms = int_key(hr, "read_timeout_ms", 100, 600000, "must be 100..600000"))
      o.http_read_timeout = std::chrono::milliseconds(*ms);
    if (const auto n = int_key(hr, "max_body_bytes", 1024, 1LL << 30, "must be 1024..1073741824"))
      o.http_body_limit = static_cast<std::size_t>(*n);
    if (const auto n = int_key(hr, "max_connections", 1, 100000, "must be 1..100000"))
      o.http_max_connections = static_cast<std::size_t>(*n);
    if (const auto n = int_key(hr, "max_connections_per_address", 1, 100000, "must be 1..100000"))
      o.http_max_connections_per_address = static_cast<std::size_t>(*n);
    if (const json* t = hr.child("tls")) o.http_tls = tls_options(*t);
    hr.get("allow_plain_http", o.http_allow_plain_http);
    hr.finish();
  }
  if (const json* t = r.child("turntable"))
    o.turntable = turntable_options(*t, o.turntable_axes, o.zero_azimuth_deg, o.turntable_wobble_arcsec);
  if (const json* c = r.child("chamber")) o.chamber = chamber_options(*c);
  if (const json* c = r.child("coil")) o.coil = coil_options(*c, o.coil_constants);
  if (const auto a = number_key(
          r, "ambient_c", [](double x) { return !(x < -40 || x > 60); },
          "must be a room temperature −40..60 °C"))
    o.ambient_c = *a;
  if (const auto ms = int_key(r, "poll_interval_ms", 50, 600000, "must be 50..600000"))
    o.poll_interval = std::chrono::milliseconds(*ms);
  if (const json* a = r.child("auth")) o.auth = auth_options(*a);
  if (const json* rig = r.child("rig")) {
    if (!rig->is_object()) r.fail("rig", "must be an object");
    o.rig_config = *rig;
  }
  if (const json* s = r.child("station")) {
    ObjectReader sr(*s, "station");
    if (sr.get("id", o.station_id) && !valid_name(o.station_id))
      sr.fail("id", "must be 1..64 of A-Z a-z 0-9 _ - . (it is part of each certificate id)");
    sr.get("name", o.station_name);
    if (sr.get("key", o.station_key) && o.station_key.empty())
      sr.fail("key", "must not be empty (omit it: no certificates over HTTP)");
    sr.finish();
  }
  if (const json* a = r.child("acceptance")) {
    ObjectReader ar(*a, "acceptance");
    ar.get("specs_dir", o.specs_dir);
    ar.finish();
  }
  if (const json* l = r.child("lab")) o.lab = lab_options(*l);
  if (const json* e = r.child("equipment")) {
    // The certificate library's parser; its errors are prefixed like the others.
    try {
      o.equipment = certificate::equipment_from_json(*e, "equipment");
    } catch (const std::invalid_argument& x) {
      throw std::invalid_argument(std::string("daemon config: ") + x.what());
    }
  }
  r.finish();
  if (!o.units.empty()) {
    if (j.contains("imu"))
      core::json_fail("imu", "give either \"imu\" (one unit) or \"units\" (a list), not both");
    o.imu_device = o.units.front().device;  // the primary's, for the start line
    o.imu_baud = o.units.front().baud;
    o.imu_rate_hz = o.units.front().rate_hz;
  }
  if (o.imu_device.empty()) core::json_fail("imu.device", "is required (or a \"units\" list)");
  if (o.turntable && !std::isfinite(o.zero_azimuth_deg))
    core::json_fail("turntable.zero_azimuth_deg", kZeroAzimuthRequired);
  if (o.http_port >= 0 && !o.http_tls && !o.http_allow_plain_http && !web::is_loopback_address(o.http_bind))
    core::json_fail("http.bind",
                    "is not a loopback address (" + o.http_bind +
                        ") and there is no TLS: bearer tokens would cross the network in clear text. Set "
                        "http.tls {\"cert_file\", \"key_file\"} (docs/daemon.md, TLS), or "
                        "\"http.allow_plain_http\": true if a proxy in front of the daemon terminates TLS");
  if (!o.auth.enabled && o.http_port >= 0 && !web::is_loopback_address(o.http_bind))
    core::json_fail("auth", "is required when http.bind is not a loopback address (got " + o.http_bind + ")");
  return o;
}

}  // namespace

std::vector<UnitOptions> DaemonOptions::unit_list() const {
  if (!units.empty()) return units;
  UnitOptions u;
  u.name = "imu";
  u.device = imu_device;
  u.baud = imu_baud;
  u.type = std::nullopt;  // auto
  u.rate_hz = imu_rate_hz;
  return {u};
}

DaemonOptions DaemonOptions::from_json(const json& j) {
  try {
    return read_config(j);
  } catch (const core::JsonFieldError& e) {
    throw config_error(e);
  }
}

}  // namespace fogrig::app
