// Decision rules with the measurement uncertainty (docs/acceptance.md "Decision rules").
//
// For an estimate x with standard error u, coverage factor k (U = k·u) and limits [L, H]
// (either may be infinite; max_abs M is [−M, M]), with d = min(x − L, H − x) the distance
// inside the limits (negative outside):
//   simple   — pass when d ≥ 0 (the estimate against the limits), else fail;
//   guarded  — pass when d ≥ U (acceptance limits moved in by U), else fail;
//   ilac-g8  — pass when d ≥ U, conditional_pass when 0 ≤ d < U, conditional_fail when
//              −U < d < 0, fail when d ≤ −U.
// A limit exactly reached counts as inside (d = 0). The probability of conformance is
// P = Φ((H − x)/u) − Φ((L − x)/u) (normal model, JCGM 106); for u = 0 it is 1 inside, 0 outside.
// A non-finite estimate or standard error, or a negative standard error, gives `error`, never
// pass. With no standard error, `simple` still decides (P and U are then unknown); guarded and
// ilac-g8 give `error`. Pure, thread-safe.
#pragma once

#include <optional>
#include <string>

#include "acceptance/spec.hpp"

namespace fogrig::acceptance {

enum class Verdict { pass, conditional_pass, conditional_fail, fail, error };
std::string to_string(Verdict v);  // "pass", "conditional_pass", "conditional_fail", "fail", "error"

struct Limits {
  double lower;  // may be -inf
  double upper;  // may be +inf
};

struct Decision {
  Verdict verdict = Verdict::error;
  std::optional<double> expanded_uncertainty;        // U = k·u
  std::optional<double> probability_of_conformance;  // in [0, 1]
  std::string note;                                  // why, for `error`
};

// Φ(z), the standard normal distribution function (Φ(±inf) = 1, 0).
double normal_cdf(double z);

// P(L ≤ X ≤ H) for X ~ N(x, u²); u = 0: 1 when L ≤ x ≤ H, else 0. Needs finite x and u ≥ 0.
double probability_of_conformance(double x, double u, Limits lim);

// Needs finite k > 0 and lower ≤ upper (the sheet guarantees both).
Decision decide(DecisionRule rule, double estimate, std::optional<double> std_error, double k, Limits lim);

}  // namespace fogrig::acceptance
