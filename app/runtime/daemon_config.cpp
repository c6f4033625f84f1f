// DaemonOptions::from_json: the daemon's JSON config (docs/daemon.md). Unknown keys, wrong types
// and out-of-range values are std::invalid_argument naming the full key
// ("daemon config: turntable.prot: unknown key", "daemon config: chamber.port: must be a number").
#include <algorithm>
#include <cctype>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "app/runtime/daemon.hpp"

namespace fogrig::app {

using nlohmann::json;

namespace {

[[noreturn]] void bad(const std::string& key, const std::string& what) {
  throw std::invalid_argument("daemon config: " + key + ": " + what);
}

void require_object(const json& v, const std::string& key) {
  if (!v.is_object()) bad(key, "must be an object");
}

std::string get_string(const json& x, const std::string& key) {
  if (!x.is_string()) bad(key, "must be a string");
  return x.get<std::string>();
}

double get_number(const json& x, const std::string& key) {
  if (!x.is_number()) bad(key, "must be a number");
  return x.get<double>();
}

long long get_int(const json& x, const std::string& key) {
  if (!x.is_number_integer() && !x.is_number_unsigned()) bad(key, "must be an integer");
  return x.get<long long>();
}

unsigned short get_port(const json& x, const std::string& key) {
  const long long p = get_int(x, key);
  if (p < 1 || p > 65535) bad(key, "must be a port 1..65535 (got " + std::to_string(p) + ")");
  return static_cast<unsigned short>(p);
}

unsigned get_baud(const json& x, const std::string& key) {
  const long long b = get_int(x, key);
  if (b < 50 || b > 12000000) bad(key, "must be a line rate 50..12000000 (got " + std::to_string(b) + ")");
  return static_cast<unsigned>(b);
}

rig::AcutrolOptions turntable_options(const json& v, int& axes, double& zero_azimuth_deg) {
  require_object(v, "turntable");
  rig::AcutrolOptions o;
  bool tcp = false;
  for (const auto& [k, x] : v.items()) {
    const std::string key = "turntable." + k;
    if (k == "host") {
      o.endpoint.host = get_string(x, key);
      if (o.endpoint.host.empty()) bad(key, "must not be empty");
      tcp = true;
    } else if (k == "port") {
      o.endpoint.port = get_port(x, key);
      tcp = true;
    } else if (k == "device") {
      o.endpoint.serial_path = get_string(x, key);
      if (o.endpoint.serial_path.empty()) bad(key, "must not be empty");
    } else if (k == "baud") {
      o.endpoint.baud = get_baud(x, key);
    } else if (k == "axes") {
      const long long n = get_int(x, key);
      if (n < 1 || n > 3) bad(key, "must be 1..3 (got " + std::to_string(n) + ")");
      axes = static_cast<int>(n);
    } else if (k == "zero_azimuth_deg") {
      zero_azimuth_deg = get_number(x, key);
      if (zero_azimuth_deg < -360 || zero_azimuth_deg > 360) bad(key, "must be −360..360");
    } else if (k == "timeout_ms") {
      const long long ms = get_int(x, key);
      if (ms <= 0 || ms > 60000) bad(key, "must be 1..60000");
      o.request_timeout = std::chrono::milliseconds(ms);
    } else {
      bad(key, "unknown key");
    }
  }
  if (tcp && !o.endpoint.serial_path.empty())
    bad("turntable", "give either host/port (TCP) or device/baud (serial), not both");
  if (o.endpoint.serial_path.empty() && o.endpoint.port == 0)
    bad("turntable.port", "is required (or turntable.device for a serial line)");
  return o;
}

rig::WatlowOptions chamber_options(const json& v) {
  require_object(v, "chamber");
  rig::WatlowOptions o;
  bool have_port = false;
  for (const auto& [k, x] : v.items()) {
    const std::string key = "chamber." + k;
    if (k == "host") {
      o.host = get_string(x, key);
      if (o.host.empty()) bad(key, "must not be empty");
    } else if (k == "port") {
      o.port = get_port(x, key);
      have_port = true;
    } else if (k == "unit_id") {
      const long long id = get_int(x, key);
      if (id < 0 || id > 247) bad(key, "must be a Modbus unit id 0..247");
      o.unit_id = static_cast<int>(id);
    } else if (k == "timeout_s") {
      o.response_timeout_s = get_number(x, key);
      if (!(o.response_timeout_s > 0) || o.response_timeout_s > 60) bad(key, "must be > 0 and ≤ 60");
    } else {
      bad(key, "unknown key");
    }
  }
  if (!have_port) bad("chamber.port", "is required");
  return o;
}

web::AuthOptions auth_options(const json& v) {
  require_object(v, "auth");
  web::AuthOptions o;
  o.enabled = true;
  bool have_tokens = false;
  for (const auto& [k, x] : v.items()) {
    const std::string key = "auth." + k;
    if (k == "tokens") {
      if (!x.is_array()) bad(key, "must be an array of {\"name\", \"role\", \"sha256\"}");
      have_tokens = true;
      for (std::size_t i = 0; i < x.size(); ++i) {
        const std::string tk = key + "[" + std::to_string(i) + "]";
        require_object(x[i], tk);
        web::TokenEntry t;
        bool have_role = false, have_hash = false;
        for (const auto& [tkk, tv] : x[i].items()) {
          const std::string fk = std::string(tk).append(".").append(tkk);
          if (tkk == "name") {
            t.name = get_string(tv, fk);
          } else if (tkk == "role") {
            try {
              t.role = web::role_from_string(get_string(tv, fk));
            } catch (const std::invalid_argument& e) {
              bad(fk, e.what());
            }
            have_role = true;
          } else if (tkk == "sha256") {
            try {
              t.sha256 = web::digest_from_hex(get_string(tv, fk));
            } catch (const std::invalid_argument& e) {
              bad(fk, e.what());
            }
            have_hash = true;
          } else {
            bad(fk, "unknown key");
          }
        }
        if (!have_role) bad(tk + ".role", "is required");
        if (!have_hash) bad(tk + ".sha256", "is required (sha256sum of the token)");
        if (t.name.empty()) t.name = "token " + std::to_string(i);
        o.tokens.push_back(std::move(t));
      }
    } else if (k == "open_reads_on_loopback") {
      if (!x.is_boolean()) bad(key, "must be true or false");
      o.open_reads_on_loopback = x.get<bool>();
    } else if (k == "max_failures") {
      const long long n = get_int(x, key);
      if (n < 1 || n > 1000000) bad(key, "must be 1..1000000");
      o.max_failures = static_cast<int>(n);
    } else if (k == "failure_window_s") {
      const long long n = get_int(x, key);
      if (n < 1 || n > 86400) bad(key, "must be 1..86400");
      o.failure_window = std::chrono::seconds(n);
    } else {
      bad(key, "unknown key");
    }
  }
  if (!have_tokens || o.tokens.empty()) bad("auth.tokens", "at least one token is required");
  return o;
}

bool valid_unit_name(const std::string& n) {
  if (n.empty() || n.size() > 64) return false;
  for (const char c : n)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-' && c != '.') return false;
  return true;
}

std::vector<UnitOptions> units_options(const json& v) {
  if (!v.is_array() || v.empty())
    bad("units", "must be a non-empty array of {\"name\", \"device\", \"baud\", \"type\", \"rate_hz\"}");
  std::vector<UnitOptions> units;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string uk = "units[" + std::to_string(i) + "]";
    require_object(v[i], uk);
    UnitOptions u;
    bool have_name = false;
    for (const auto& [k, x] : v[i].items()) {
      const std::string key = std::string(uk).append(".").append(k);
      if (k == "name") {
        u.name = get_string(x, key);
        if (!valid_unit_name(u.name)) bad(key, "must be 1..64 of A-Z a-z 0-9 _ - . (got '" + u.name + "')");
        have_name = true;
      } else if (k == "device") {
        u.device = get_string(x, key);
        if (u.device.empty()) bad(key, "must not be empty");
      } else if (k == "baud") {
        u.baud = get_baud(x, key);
      } else if (k == "type") {
        u.type = get_string(x, key);
        if (u.type != "space4" && u.type != "lv6" && u.type != "auto")
          bad(key, "must be space4, lv6 or auto (got '" + u.type + "')");
      } else if (k == "rate_hz") {
        u.rate_hz = get_number(x, key);
        if (!(u.rate_hz > 0) || u.rate_hz > 10000) bad(key, "must be > 0 and ≤ 10000");
      } else {
        bad(key, "unknown key");
      }
    }
    if (!have_name) bad(uk + ".name", "is required");
    if (u.device.empty()) bad(uk + ".device", "is required");
    for (std::size_t j = 0; j < units.size(); ++j) {
      if (units[j].name == u.name)
        bad(uk + ".name", "duplicate unit name '" + u.name + "' (also units[" + std::to_string(j) + "])");
      if (units[j].device == u.device)
        bad(uk + ".device", "duplicate device " + u.device + " (also units[" + std::to_string(j) + "], '" +
                                units[j].name + "')");
    }
    units.push_back(std::move(u));
  }
  return units;
}

// "equipment": the certificate library's parser, its errors prefixed like the others.
std::vector<certificate::Equipment> equipment_options(const json& v) {
  try {
    return certificate::equipment_from_json(v, "equipment");
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("daemon config: ") + e.what());
  }
}

}  // namespace

std::vector<UnitOptions> DaemonOptions::unit_list() const {
  if (!units.empty()) return units;
  UnitOptions u;
  u.name = "imu";
  u.device = imu_device;
  u.baud = imu_baud;
  u.type = "auto";
  u.rate_hz = imu_rate_hz;
  return {u};
}

DaemonOptions DaemonOptions::from_json(const json& j) {
  if (!j.is_object()) throw std::invalid_argument("daemon config: must be a JSON object");
  DaemonOptions o;
  for (const auto& [key, v] : j.items()) {
    if (key == "db") {
      o.db_path = get_string(v, key);
      if (o.db_path.empty()) bad(key, "must not be empty");
    } else if (key == "imu") {
      require_object(v, "imu");
      for (const auto& [k, x] : v.items()) {
        const std::string ik = "imu." + k;
        if (k == "device")
          o.imu_device = get_string(x, ik);
        else if (k == "baud")
          o.imu_baud = get_baud(x, ik);
        else if (k == "rate_hz") {
          o.imu_rate_hz = get_number(x, ik);
          if (!(o.imu_rate_hz > 0) || o.imu_rate_hz > 10000) bad(ik, "must be > 0 and ≤ 10000");
        } else
          bad(ik, "unknown key");
      }
    } else if (key == "units") {
      o.units = units_options(v);
    } else if (key == "http") {
      require_object(v, "http");
      for (const auto& [k, x] : v.items()) {
        const std::string hk = "http." + k;
        if (k == "bind")
          o.http_bind = get_string(x, hk);
        else if (k == "port") {
          const long long p = get_int(x, hk);
          if (p < -1 || p > 65535) bad(hk, "must be -1 (no HTTP), 0 (any free port) or 1..65535");
          o.http_port = static_cast<int>(p);
        } else if (k == "static_dir") {
          o.static_dir = get_string(x, hk);
        } else if (k == "read_timeout_ms") {
          const long long ms = get_int(x, hk);
          if (ms < 100 || ms > 600000) bad(hk, "must be 100..600000");
          o.http_read_timeout = std::chrono::milliseconds(ms);
        } else if (k == "max_body_bytes") {
          const long long n = get_int(x, hk);
          if (n < 1024 || n > (1LL << 30)) bad(hk, "must be 1024..1073741824");
          o.http_body_limit = static_cast<std::size_t>(n);
        } else if (k == "max_connections" || k == "max_connections_per_address") {
          const long long n = get_int(x, hk);
          if (n < 1 || n > 100000) bad(hk, "must be 1..100000");
          (k == "max_connections" ? o.http_max_connections : o.http_max_connections_per_address) =
              static_cast<std::size_t>(n);
        } else {
          bad(hk, "unknown key");
        }
      }
    } else if (key == "turntable") {
      o.turntable = turntable_options(v, o.turntable_axes, o.zero_azimuth_deg);
    } else if (key == "chamber") {
      o.chamber = chamber_options(v);
    } else if (key == "ambient_c") {
      o.ambient_c = get_number(v, key);
      if (o.ambient_c < -40 || o.ambient_c > 60) bad(key, "must be a room temperature −40..60 °C");
    } else if (key == "poll_interval_ms") {
      const long long ms = get_int(v, key);
      if (ms < 50 || ms > 600000) bad(key, "must be 50..600000");
      o.poll_interval = std::chrono::milliseconds(ms);
    } else if (key == "auth") {
      o.auth = auth_options(v);
    } else if (key == "equipment") {
      o.equipment = equipment_options(v);
    } else if (key == "rig") {
      if (!v.is_object()) bad(key, "must be an object");
      o.rig_config = v;
    } else if (key == "station") {
      require_object(v, key);
      for (const auto& [k, x] : v.items()) {
        const std::string sk = "station." + k;
        if (k == "id") {
          o.station_id = get_string(x, sk);
          const bool ok = !o.station_id.empty() && o.station_id.size() <= 64 &&
                          std::all_of(o.station_id.begin(), o.station_id.end(), [](unsigned char c) {
                            return std::isalnum(c) || c == '_' || c == '-' || c == '.';
                          });
          if (!ok) bad(sk, "must be 1..64 of A-Z a-z 0-9 _ - . (it is part of each certificate id)");
        } else if (k == "name") {
          o.station_name = get_string(x, sk);
        } else if (k == "key") {
          o.station_key = get_string(x, sk);
          if (o.station_key.empty()) bad(sk, "must not be empty (omit it: no certificates over HTTP)");
        } else {
          bad(sk, "unknown key");
        }
      }
    } else if (key == "acceptance") {
      require_object(v, key);
      for (const auto& [k, x] : v.items()) {
        if (k == "specs_dir")
          o.specs_dir = get_string(x, "acceptance." + k);
        else
          bad("acceptance." + k, "unknown key");
      }
    } else {
      bad(key, "unknown key");
    }
  }
  if (!o.units.empty()) {
    if (j.contains("imu")) bad("imu", "give either \"imu\" (one unit) or \"units\" (a list), not both");
    o.imu_device = o.units.front().device;  // the primary's, for the start line
    o.imu_baud = o.units.front().baud;
    o.imu_rate_hz = o.units.front().rate_hz;
  }
  if (o.imu_device.empty()) bad("imu.device", "is required (or a \"units\" list)");
  if (o.turntable && !std::isfinite(o.zero_azimuth_deg))
    bad("turntable.zero_azimuth_deg", kZeroAzimuthRequired);
  if (!o.auth.enabled && o.http_port >= 0 && !web::is_loopback_address(o.http_bind))
    bad("auth", "is required when http.bind is not a loopback address (got " + o.http_bind + ")");
  return o;
}

}  // namespace fogrig::app
