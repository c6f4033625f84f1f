// Managed tokens and the audit trail (docs/api.md "Tokens", "Audit"): GET /api/v1/whoami,
// GET|POST /api/v1/tokens, DELETE /api/v1/tokens/{name}, GET /api/v1/audit, and the audit
// entry of every changing request (record_audit, called by Api::handle).
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cctype>
#include <ctime>

#include "core/sha256.hpp"
#include "storage/database.hpp"  // utc_now_iso
#include "web/api_routes.hpp"
#include "web/body_reader.hpp"

namespace fogrig::web::detail {
namespace {

constexpr std::size_t kSummaryMax = 256;

nlohmann::json token_json(const storage::TokenRecord& t, const std::string& now) {
  return {{"name", t.name},
          {"role", t.role},
          {"source", "database"},
          {"state", storage::token_state(t, now)},
          {"created_at", t.created_at},
          {"created_by", t.created_by},
          {"expires_at", t.expires_at},
          {"revoked_at", t.revoked_at},
          {"revocable", true}};
}

const TokenEntry* config_token(const ApiEnv& env, const std::string& name) {
  for (const auto& t : env.ctx->auth.tokens)
    if (t.name == name) return &t;
  return nullptr;
}

bool secret_key(std::string key) {
  std::transform(key.begin(), key.end(), key.begin(), [](unsigned char c) { return std::tolower(c); });
  for (const char* word : {"secret", "token", "password", "authorization"})
    if (key.find(word) != std::string::npos) return true;
  return false;
}

// "key=value key=value" of a JSON object body, each value cut, secret-looking keys hidden.
std::string body_summary(const std::string& body) {
  if (body.empty()) return {};
  const auto j = nlohmann::json::parse(body, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return fmt::format("({} bytes, not a JSON object)", body.size());
  std::string out;
  for (const auto& [key, value] : j.items()) {
    std::string v =
        secret_key(key) ? "(hidden)" : value.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
    if (v.size() > 60) v = v.substr(0, 57) + "...";
    if (!out.empty()) out += ' ';
    out += key.substr(0, 40) + "=" + v;
    if (out.size() > kSummaryMax) {
      out.resize(kSummaryMax - 3);
      out += "...";
      break;
    }
  }
  return out;
}

std::string outcome_of(const Response& resp) {
  const auto j = nlohmann::json::parse(resp.body, nullptr, false);
  if (resp.status >= 400) {
    if (!j.is_discarded() && j.contains("error") && j["error"].is_object() &&
        j["error"].contains("message") && j["error"]["message"].is_string())
      return j["error"]["message"].get<std::string>();
    return fmt::format("status {}", resp.status);
  }
  std::string out = "ok";
  if (!j.is_discarded() && j.is_object()) {
    for (const char* key : {"id", "action", "name", "outcome"})
      if (j.contains(key) && (j[key].is_string() || j[key].is_number_integer()))
        out += fmt::format(" {}={}", key, j[key].is_string() ? j[key].get<std::string>() : j[key].dump());
  }
  return out;
}

}  // namespace

bool is_mutating(const std::string& method) {
  return method != "GET" && method != "HEAD" && method != "OPTIONS";
}

void record_audit(storage::AuditStore& audit, const Request& req, const AuthDecision& d,
                  const Response& resp) {
  try {
    storage::AuditEntry e;
    e.token = d.who;
    e.role = d.role ? to_string(*d.role) : "";
    e.client = req.remote_address;
    e.method = req.method;
    e.path = req.path;
    e.summary = body_summary(req.body);
    e.status = resp.status;
    e.outcome = outcome_of(resp);
    audit.append(std::move(e));
  } catch (const std::exception& ex) {
    spdlog::error("web: could not append the audit entry of {} {}: {}", req.method, req.path, ex.what());
  }
}

namespace {
std::string iso_utc_ms(AuditCap::Clock::time_point t) {
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch()).count();
  const std::time_t s = static_cast<std::time_t>(ms / 1000);
  std::tm tm{};
  ::gmtime_r(&s, &tm);
  return fmt::format("{:04}-{:02}-{:02}T{:02}:{:02}:{:02}.{:03}Z", tm.tm_year + 1900, tm.tm_mon + 1,
                     tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(ms % 1000));
}
}  // namespace

void record_suppressed(storage::AuditStore& audit, const AuditCap::Suppressed& s,
                       const AuditCap::Options& o) {
  try {
    storage::AuditEntry e;
    e.client = s.client;
    e.method = "*";
    e.path = "*";
    e.summary = fmt::format(
        "{} refused requests (401/403/429) not recorded one by one: the audit records at most {} "
        "refusals per address in {} s",
        s.count, o.per_window, o.window.count());
    e.status = 429;
    e.outcome = fmt::format("suppressed {} from {} to {}", s.count, iso_utc_ms(s.first), iso_utc_ms(s.last));
    audit.append(std::move(e));
  } catch (const std::exception& ex) {
    spdlog::error("web: could not append the audit summary of {} refusals from {}: {}", s.count, s.client,
                  ex.what());
  }
}

void add_token_routes(Router& r, const ApiEnv& env) {
  r.add("GET", "/api/v1/whoami", [env](const Request& req, const PathParams&) {
    req.query.only_keys({});
    return Response::json(
        {{"auth_enabled", env.ctx->auth.enabled},
         {"name", req.auth_name},
         {"role", req.auth_role.empty() ? nlohmann::json(nullptr) : nlohmann::json(req.auth_role)},
         {"source", req.auth_source}});
  });
  r.add("GET", "/api/v1/tokens", [env](const Request& req, const PathParams&) {
    req.query.only_keys({});
    nlohmann::json list = nlohmann::json::array();
    for (const auto& t : env.ctx->auth.tokens)  // the seed: read-only at run time
      list.push_back({{"name", t.name},
                      {"role", to_string(t.role)},
                      {"source", "config"},
                      {"state", "active"},
                      {"created_at", ""},
                      {"created_by", ""},
                      {"expires_at", ""},
                      {"revoked_at", ""},
                      {"revocable", false}});
    const std::string now = storage::utc_now_iso();
    for (const auto& t : env.tokens->list()) list.push_back(token_json(t, now));
    return Response::json({{"tokens", std::move(list)}});
  });
  r.add("POST", "/api/v1/tokens", [env](const Request& req, const PathParams&) {
    req.query.only_keys({});
    struct NewToken {
      std::string name, role, expires;
    };
    const auto q = read_body(json_body(req), [](core::ObjectReader& rd) {
      rd.only_keys({"name", "role", "expires"});
      NewToken t;
      rd.required("name");
      rd.get("name", t.name);
      rd.required("role");
      rd.get("role", t.role);
      rd.get("expires", t.expires);
      return t;
    });
    try {
      role_from_string(q.role);
    } catch (const std::invalid_argument& e) {
      throw BadRequest(e.what(), "role");
    }
    std::string expires;
    try {
      expires = storage::normalize_expiry(q.expires);
    } catch (const std::invalid_argument& e) {
      throw BadRequest(e.what(), "expires");
    }
    if (!expires.empty() && expires <= storage::utc_now_iso())
      throw BadRequest(fmt::format("expires is in the past ({})", expires), "expires");
    if (config_token(env, q.name))
      throw Conflict(fmt::format("a token named '{}' is in the daemon config", q.name));
    const std::string secret = new_token_secret();
    const auto digest = core::sha256(secret);
    storage::TokenRecord t;
    try {
      t = env.tokens->add(q.name, q.role, core::to_hex(digest.data(), digest.size()), expires,
                          req.auth_name.empty() ? "api" : req.auth_name);
    } catch (const std::invalid_argument& e) {
      throw BadRequest(e.what(), "name");
    } catch (const storage::StorageError& e) {
      if (e.kind() == storage::StorageErrorKind::constraint)
        throw Conflict(fmt::format("a token named '{}' already exists", q.name));
      throw;
    }
    nlohmann::json j = token_json(t, storage::utc_now_iso());
    j["secret"] = secret;  // shown once: only its SHA-256 is kept
    Response resp = Response::json(j, 201);
    resp.headers["Location"] = "/api/v1/tokens/" + t.name;
    resp.headers["Cache-Control"] = "no-store";
    return resp;
  });
  r.add("DELETE", "/api/v1/tokens/{name}", [env](const Request& req, const PathParams& p) {
    req.query.only_keys({});
    const std::string& name = p.str("name");
    if (config_token(env, name))
      throw Conflict(fmt::format(
          "the token '{}' is in the daemon config: it cannot be revoked at run time (remove it from the "
          "config and restart the daemon)",
          name));
    if (!env.tokens->revoke(name)) throw NotFound(fmt::format("no token is named '{}'", name), "name");
    const auto t = env.tokens->find_by_name(name);
    return Response::json(token_json(*t, storage::utc_now_iso()));
  });
  r.add("GET", "/api/v1/audit", [env](const Request& req, const PathParams&) {
    req.query.only_keys({"since", "token", "limit"});
    storage::AuditFilter f;
    try {
      f.since = storage::normalize_expiry(req.query.get_or("since", ""));
    } catch (const std::invalid_argument&) {
      throw BadRequest("since must be a date YYYY-MM-DD or a UTC time YYYY-MM-DDTHH:MM:SSZ", "since");
    }
    f.token = req.query.get_or("token", "");
    f.limit = static_cast<int>(req.query.integer("limit", 1, 1000, 100));
    nlohmann::json list = nlohmann::json::array();
    for (const auto& e : env.audit->list(f))
      list.push_back({{"id", e.id},
                      {"time", e.time},
                      {"token", e.token},
                      {"role", e.role},
                      {"client", e.client},
                      {"method", e.method},
                      {"path", e.path},
                      {"summary", e.summary},
                      {"status", e.status},
                      {"outcome", e.outcome}});
    return Response::json({{"entries", std::move(list)}});
  });
}

}  // namespace fogrig::web::detail
