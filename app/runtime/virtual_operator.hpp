// The demo's virtual operator: the person at the rig, for `fogrig demo`.
//
// It watches the engine's open prompt. A prompt with an `action` (a sim control request, e.g.
// {"op":"mount","setup":"X"}) is performed through `perform` (the demo passes
// sim::ControlClient::call on the virtual rig's control endpoint); then the prompt is answered
// with its first choice through the daemon's own HTTP API (POST /api/v1/runs/{id}/prompt, with
// the operator token `api_token`), as a person at the operator page would. A prompt without an action gets
// the first choice too. Every prompt it answers is recorded as an event (source "operator",
// data.virtual_operator = true), and so is every action it performed. An action that fails (the control
// endpoint refuses or is unreachable) is recorded as an error event and the run is aborted through the API:
// the virtual operator never leaves a run waiting.
//
// Threads: one thread of its own, started by the constructor, stopped and joined by the
// destructor. The engine must outlive it. answered()/performed() are thread-safe.
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "procedures/engine.hpp"
#include "web/client.hpp"

namespace fogrig::app {

struct VirtualOperatorOptions {
  std::string api_url;  // http(s)://127.0.0.1:PORT of the daemon; empty = answer the engine directly
  web::ClientTlsOptions api_tls;  // for an https:// api_url: the CA (or the certificate) to trust
  std::string api_token;          // bearer token (operator role) for the API; "" = the API has no auth
  std::string db_path;            // the run database (events)
  // Performs a control request and returns its reply; throws std::runtime_error on failure.
  // Empty = no control endpoint (every action fails).
  std::function<nlohmann::json(const nlohmann::json& request)> perform;
  std::chrono::milliseconds poll_interval{5};
  // false: perform the prompt's action (the virtual rig has no hands) but leave the answer to a
  // person, e.g. on the operator page (`fogrig demo --manual-prompts`).
  bool answer_prompts = true;
};

class VirtualOperator {
 public:
  VirtualOperator(procedures::Engine& engine, VirtualOperatorOptions options);
  ~VirtualOperator();
  VirtualOperator(const VirtualOperator&) = delete;
  VirtualOperator& operator=(const VirtualOperator&) = delete;

  int answered() const { return answered_.load(); }    // prompts answered
  int performed() const { return performed_.load(); }  // actions performed

 private:
  void loop();
  void handle(const nlohmann::json& prompt);

  procedures::Engine& engine_;
  VirtualOperatorOptions opt_;
  std::atomic<bool> stop_{false};
  std::atomic<int> answered_{0}, performed_{0};
  std::thread thread_;
};

}  // namespace fogrig::app
