#include "app/runtime/virtual_operator.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "storage/run_store.hpp"
#include "web/client.hpp"

namespace fogrig::app {

using nlohmann::json;

namespace {

// The prompt's action: from the open prompt, else from the stored plan's step of that id.
json prompt_action(const json& prompt, const storage::RunStore& store) {
  if (prompt.contains("action") && prompt["action"].is_object()) return prompt["action"];
  const auto run = store.get_run(prompt.value("run", std::int64_t{0}));
  if (!run || !run->plan.contains("steps")) return nullptr;
  for (const auto& s : run->plan["steps"])
    if (s.value("id", "") == prompt.value("step", "") && s.contains("action") && s["action"].is_object())
      return s["action"];
  return nullptr;
}

}  // namespace

VirtualOperator::VirtualOperator(procedures::Engine& engine, VirtualOperatorOptions options)
    : engine_(engine), opt_(std::move(options)) {
  thread_ = std::thread([this] { loop(); });
}

VirtualOperator::~VirtualOperator() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void VirtualOperator::loop() {
  std::string handled;  // "run/step" of the prompt last answered, until it closes
  while (!stop_) {
    json prompt;
    try {
      prompt = engine_.open_prompt();
    } catch (const std::exception&) {
      prompt = nullptr;
    }
    if (prompt.is_null()) {
      handled.clear();
    } else {
      const std::string key =
          fmt::format("{}/{}", prompt.value("run", std::int64_t{0}), prompt.value("step", ""));
      if (key != handled) {
        handled = key;
        try {
          handle(prompt);
        } catch (const std::exception& e) {
          spdlog::error("virtual operator: prompt {}: {}", key, e.what());
        }
      }
    }
    std::this_thread::sleep_for(opt_.poll_interval);
  }
}

void VirtualOperator::handle(const json& prompt) {
  const std::int64_t run = prompt.value("run", std::int64_t{0});
  const std::string step = prompt.value("step", "");
  const std::string text = prompt.value("text", "");
  storage::RunStore store(opt_.db_path);
  std::optional<web::HttpClient> http;
  if (!opt_.api_url.empty()) {
    http.emplace(web::HttpClient::from_url(opt_.api_url, std::chrono::seconds(10), opt_.api_tls));
    http->set_bearer_token(opt_.api_token);
  }

  const json action = prompt_action(prompt, store);
  if (action.is_object()) {
    json reply;
    try {
      if (!opt_.perform) throw std::runtime_error("no control endpoint to perform it on");
      reply = opt_.perform(action);
    } catch (const std::exception& e) {
      store.add_event(run, "error", "operator",
                      fmt::format("virtual operator could not perform {}: {}", action.dump(), e.what()),
                      {{"step", step}, {"action", action}, {"error", e.what()}, {"virtual_operator", true}});
      spdlog::error("virtual operator: {} failed: {}; aborting run {}", action.dump(), e.what(), run);
      if (http)
        http->post(fmt::format("/api/v1/runs/{}/abort", run), json::object());
      else
        engine_.control(run, procedures::Control::abort);
      return;
    }
    ++performed_;
    store.add_event(run, "info", "operator", "virtual operator performed " + action.dump(),
                    {{"step", step}, {"action", action}, {"reply", reply}, {"virtual_operator", true}});
  }

  if (!opt_.answer_prompts) {
    store.add_event(run, "info", "operator", "virtual operator: waiting for a person to answer: " + text,
                    {{"step", step}, {"action", action}, {"virtual_operator", true}});
    return;
  }
  const auto& choices = prompt.value("choices", json::array());
  if (!choices.is_array() || choices.empty() || !choices[0].is_string()) {
    store.add_event(run, "warning", "operator", "virtual operator: the prompt has no choice to answer with",
                    {{"step", step}, {"virtual_operator", true}});
    return;
  }
  const std::string answer = choices[0].get<std::string>();
  if (http) {
    const auto r = http->post(fmt::format("/api/v1/runs/{}/prompt", run), {{"answer", answer}});
    if (r.status != 202)
      throw std::runtime_error(fmt::format("POST prompt answer: HTTP {} {}", r.status, r.body));
  } else {
    engine_.answer_prompt(run, answer);
  }
  ++answered_;
  store.add_event(run, "info", "operator",
                  action.is_object()
                      ? fmt::format("virtual operator answered '{}' after {}: {}", answer,
                                    action.value("op", "the action"), text)
                      : fmt::format("virtual operator answered '{}' (no action requested): {}", answer, text),
                  {{"step", step}, {"answer", answer}, {"action", action}, {"virtual_operator", true}});
}

}  // namespace fogrig::app
