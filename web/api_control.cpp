// Routes backed by ApiHooks; each exists only when its hook is set.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "web/api_routes.hpp"
#include "web/body_reader.hpp"

namespace fogrig::web::detail {

BadRequest body_error(const core::JsonFieldError& e) {
  using Kind = core::JsonFieldError::Kind;
  const std::string& key = e.path();
  switch (e.kind()) {
    case Kind::unknown_key:
      return BadRequest(fmt::format("unknown body field {}", key), key);
    case Kind::missing:
      return BadRequest(fmt::format("{} is required", key), key);
    case Kind::wrong_type:
    case Kind::not_object:
      return BadRequest(fmt::format("{} must be {}", key, e.expected()), key);
    default:
      return BadRequest(fmt::format("{} {}", key, e.problem()), key);
  }
}

namespace {

struct RunRequest {
  std::string procedure;
  nlohmann::json params = nlohmann::json::object();
  std::string operator_name;
  nlohmann::json units = nlohmann::json::object();  // {"unit_serial"?, "unit_serials"?} as given
};

RunRequest run_request(const nlohmann::json& body) {
  return read_body(body, [&](core::ObjectReader& rd) {
    rd.only_keys({"procedure", "params", "operator", "unit_serial", "unit_serials"});
    RunRequest q;
    rd.required("procedure");
    rd.get("procedure", q.procedure);
    if (const auto* p = rd.child("params")) {
      if (!p->is_object()) rd.fail("params", "must be an object");
      q.params = *p;
    }
    rd.get("operator", q.operator_name);
    for (const char* key : {"unit_serial", "unit_serials"})
      if (const auto* u = rd.child(key)) q.units[key] = *u;
    return q;
  });
}

// The run's event naming the token that asked for `action` (source "api"), so the run's own
// record says who paused, stopped or answered it. Only with a token: without auth nobody is named.
void note_token(const ApiEnv& env, const Request& req, std::int64_t run, const std::string& action) {
  if (req.auth_name.empty()) return;
  try {
    auto stores = env.stores->lease();
    stores.runs().add_event(run, "info", "api",
                            fmt::format("{} requested by token {}", action, req.auth_name),
                            {{"action", action}, {"token", req.auth_name}, {"role", req.auth_role}});
  } catch (const std::exception& e) {
    spdlog::warn("web: could not record who asked for {} of run {}: {}", action, run, e.what());
  }
}

}  // namespace

void add_control_routes(Router& r, const ApiEnv& env) {
  const ApiHooks& hooks = env.ctx->hooks;
  if (hooks.start_run || hooks.start_run_with_units) {
    r.add("POST", "/api/v1/runs", [env](const Request& req, const PathParams&) {
      req.query.only_keys({});
      auto [procedure, params, operator_name, units] = run_request(json_body(req));
      if (operator_name.empty()) operator_name = req.auth_name;  // the token that started it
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
                note_token(env, req, id, a);
                return Response::json({{"id", id}, {"action", a}, {"resumed", true}}, 202);
              }
              env.ctx->hooks.control_run(id, a);
              note_token(env, req, id, a);
              return Response::json({{"id", id}, {"action", a}}, 202);
            });
    }
  }
  if (hooks.answer_prompt) {
    r.add("POST", "/api/v1/runs/{id}/prompt", [env](const Request& req, const PathParams& p) {
      req.query.only_keys({});
      const auto id = p.id("id");
      const auto answer = read_body(json_body(req), [](core::ObjectReader& rd) {
        rd.only_keys({"answer"});
        rd.required("answer");
        std::string a;
        rd.get("answer", a);
        return a;
      });
      {
        auto stores = env.stores->lease();
        require_run(stores.runs(), id);
      }
      env.ctx->hooks.answer_prompt(id, answer);
      note_token(env, req, id, "prompt");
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
