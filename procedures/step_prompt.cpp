#include "procedures/step_prompt.hpp"

namespace fogrig::procedures::detail {

using nlohmann::json;

void prompt_step(StepContext& ctx, const Step& s, const PromptStep& p, bool interruptible) {
  RunControl& ctl = ctx.ctl;
  {
    std::lock_guard lk(ctl.mu);
    ctl.prompt = {{"run", ctx.run},           {"step", s.id},      {"text", p.text}, {"choices", p.choices},
                  {"timeout_s", p.timeout_s}, {"action", p.action}};
    ctl.answer.reset();
  }
  ctx.set_step_clock(0, 0);
  ctx.event("info", "operator prompt: " + p.text,
            {{"step", s.id}, {"choices", p.choices}, {"action", p.action}});
  ctx.emit({{"type", "prompt"},
            {"run", ctx.run},
            {"step", s.id},
            {"text", p.text},
            {"choices", p.choices},
            {"action", p.action}});
  std::unique_lock lk(ctl.mu);
  auto done = [&] { return ctl.answer.has_value() || (interruptible && ctl.end_requested != Ending::none); };
  if (p.timeout_s > 0) {
    // On the engine's wall clock; an answer or an ending notifies ctl.cv and wakes it.
    if (!ctx.opt.clock->wait_for(ctl.cv, lk, std::chrono::duration<double>(p.timeout_s), done)) {
      ctl.prompt = nullptr;
      throw StepFailed("operator prompt timed out after " + json(p.timeout_s).dump() + " s");
    }
  } else {
    ctl.cv.wait(lk, done);
  }
  const auto a = ctl.answer;
  const Ending e = ctl.end_requested;
  ctl.prompt = nullptr;
  lk.unlock();
  if (!a) throw Interrupted{e};
  ctx.event("info", "operator answered: " + *a, {{"step", s.id}, {"answer", *a}}, "operator");
}

}  // namespace fogrig::procedures::detail
