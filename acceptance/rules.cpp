#include "acceptance/rules.hpp"

#include <algorithm>
#include <cmath>

namespace fogrig::acceptance {

std::string to_string(Verdict v) {
  switch (v) {
    case Verdict::pass:
      return "pass";
    case Verdict::conditional_pass:
      return "conditional_pass";
    case Verdict::conditional_fail:
      return "conditional_fail";
    case Verdict::fail:
      return "fail";
    case Verdict::error:
      return "error";
  }
  return "error";
}

double normal_cdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

double probability_of_conformance(double x, double u, Limits lim) {
  if (u == 0.0) return (x >= lim.lower && x <= lim.upper) ? 1.0 : 0.0;
  const double p = normal_cdf((lim.upper - x) / u) - normal_cdf((lim.lower - x) / u);
  return std::clamp(p, 0.0, 1.0);
}

Decision decide(DecisionRule rule, double x, std::optional<double> u, double k, Limits lim) {
  Decision d;
  if (!std::isfinite(x)) {
    d.note = "the estimate is not finite";
    return d;
  }
  if (u && !(std::isfinite(*u) && *u >= 0.0)) {
    d.note = "the standard error is not a finite number ≥ 0";
    return d;
  }
  // Distance inside the limits: the nearer one decides (an infinite limit is never nearer).
  const double inside = std::min(x - lim.lower, lim.upper - x);
  if (!u) {
    if (rule != DecisionRule::simple) {
      d.note = "no standard error: the " + to_string(rule) + " rule needs one";
      return d;
    }
    d.verdict = inside >= 0.0 ? Verdict::pass : Verdict::fail;
    return d;
  }
  const double U = k * *u;
  d.expanded_uncertainty = U;
  d.probability_of_conformance = probability_of_conformance(x, *u, lim);
  switch (rule) {
    case DecisionRule::simple:
      d.verdict = inside >= 0.0 ? Verdict::pass : Verdict::fail;
      break;
    case DecisionRule::guarded:
      d.verdict = inside >= U ? Verdict::pass : Verdict::fail;
      break;
    case DecisionRule::ilac_g8:
      d.verdict = inside >= U     ? Verdict::pass
                  : inside >= 0.0 ? Verdict::conditional_pass
                  : inside > -U   ? Verdict::conditional_fail
                                  : Verdict::fail;
      break;
  }
  return d;
}

}  // namespace fogrig::acceptance
