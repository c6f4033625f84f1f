// Routes backed by ApiHooks; each exists only when its hook is set.
#include <fmt/format.h>

#include "web/api_routes.hpp"

namespace fogrig::web::detail {
namespace {

void only_body_keys(const nlohmann::json& body, std::initializer_list<std::string_view> allowed) {
  for (const auto& [key, value] : body.items()) {
    bool known = false;
    for (auto a : allowed) known = known || a == key;
    if (!known) throw BadRequest(fmt::format("unknown body field {}", key), key);
  }
}

std::string string_field(const nlohmann::json& body, const std::string& key, bool required) {
  if (!body.contains(key)) {
    if (required) throw BadRequest(fmt::format("{} is required", key), key);
    return {};
  }
  if (!body[key].is_string()) throw BadRequest(fmt::format("{} must be a string", key), key);
  return body[key].get<std::string>();
}

}  // namespace

void add_control_routes(Router& r, const ApiEnv& env) {
  const ApiHooks& hooks = env.ctx->hooks;
  if (hooks.start_run || hooks.start_run_with_units) {
    r.add("POST", "/api/v1/runs", [env](const Request& req, const PathParams&) {
      req.query.only_keys({});
      const auto body = json_body(req);
      only_body_keys(body, {"procedure", "params", "operator", "unit_serial", "unit_serials"});
      const auto procedure = string_field(body, "procedure", true);
      const auto params = body.value("params", nlohmann::json::object());
      if (!params.is_object()) throw BadRequest("params must be an object", "params");
      const auto operator_name = string_field(body, "operator", false);
      nlohmann::json units = nlohmann::json::object();
      for (const char* key : {"unit_serial", "unit_serials"})
        if (body.contains(key)) units[key] = body[key];
      std::int64_t id = 0;
      if (env.ctx->hooks.start_run_with_units) {
        id = env.ctx->hooks.start_run_with_units(procedure, params, operator_name, units);
      } else {
        if (!units.empty()) {
          const std::string key = units.begin().key();
          throw BadRequest(fmt::format("{}: this server cannot check unit serials", key), key);
        }
        id = env.ctx->hooks.start_run(procedure, params, operator_name);
      }
      Response resp = Response::json({{"id", id}}, 201);
      resp.headers["Location"] = fmt::format("/api/v1/runs/{}", id);
      return resp;
    });
  }
  if (hooks.control_run) {
    for (const char* action : {"pause", "resume", "stop", "abort"}) {
      r.add("POST", fmt::format("/api/v1/runs/{{id}}/{}", action),
            [env, a = std::string(action)](const Request& req, const PathParams& p) {
              req.query.only_keys({});
              const auto id = p.id("id");
              storage::RunStatus status;
              {
                auto stores = env.stores->lease();
                status = require_run(stores.runs(), id).status;
              }
              if (a == "resume" && status == storage::RunStatus::interrupted) {
                if (!env.ctx->hooks.resume_interrupted)
                  throw Conflict(fmt::format("run {} is interrupted and this daemon cannot resume runs", id));
                env.ctx->hooks.resume_interrupted(id);
                return Response::json({{"id", id}, {"action", a}, {"resumed", true}}, 202);
              }
              env.ctx->hooks.control_run(id, a);
              return Response::json({{"id", id}, {"action", a}}, 202);
            });
    }
  }
  if (hooks.answer_prompt) {
    r.add("POST", "/api/v1/runs/{id}/prompt", [env](const Request& req, const PathParams& p) {
      req.query.only_keys({});
      const auto id = p.id("id");
      const auto body = json_body(req);
      only_body_keys(body, {"answer"});
      const auto answer = string_field(body, "answer", true);
      {
        auto stores = env.stores->lease();
        require_run(stores.runs(), id);
      }
      env.ctx->hooks.answer_prompt(id, answer);
      return Response::json({{"id", id}, {"answer", answer}}, 202);
    });
  }
  if (hooks.rig_status) {
    r.add("GET", "/api/v1/rig", [env](const Request& req, const PathParams&) {
      req.query.only_keys({});
      return Response::json(env.ctx->hooks.rig_status());
    });
  }
  if (hooks.list_procedures) {
    r.add("GET", "/api/v1/procedures", [env](const Request& req, const PathParams&) {
      req.query.only_keys({});
      return Response::json({{"procedures", env.ctx->hooks.list_procedures()}});
    });
  }
}

}  // namespace fogrig::web::detail
