// Test support (pipelines_testing): the coverage count of a Monte-Carlo campaign — how many
// errors lie beyond 2, 3 and 5 of their standard errors, and the median |error|/SE (0.674 for
// normal errors; well below it, the SEs are inflated) — and the campaign's length (a short
// mode in the suite, a long one with FOGRIG_LONG, as scripts/test --long sets).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

namespace fogrig::pipelines {

struct ErrorCoverage {
  int n = 0, beyond2 = 0, beyond3 = 0, beyond5 = 0;
  double worst = 0.0;          // largest |error| / SE
  std::vector<double> ratios;  // every |error| / SE

  // One estimate: its error against the truth and its standard error (> 0).
  void add(double error, double std_error) {
    const double z = std::abs(error) / std_error;
    ++n;
    beyond2 += z > 2.0;
    beyond3 += z > 3.0;
    beyond5 += z > 5.0;
    worst = std::max(worst, z);
    ratios.push_back(z);
  }
  double pct2() const { return n ? 100.0 * beyond2 / n : 0.0; }
  double pct3() const { return n ? 100.0 * beyond3 / n : 0.0; }
  double median() const {
    if (ratios.empty()) return 0.0;
    std::vector<double> s = ratios;
    std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(s.size() / 2), s.end());
    return s[s.size() / 2];
  }
  // The goal for a family: at most 2 % beyond 3 SE (one allowed in a short campaign),
  // none beyond 5.
  bool within_goal() const { return beyond5 == 0 && beyond3 <= std::max(1, n / 50); }
  std::string summary(const std::string& family) const {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "%s: %d errors, beyond 2/3/5 SE %.1f %% / %.1f %% / %d (worst %.1f SE, median %.2f SE)",
                  family.c_str(), n, pct2(), pct3(), beyond5, worst, median());
    return buf;
  }
};

// Seeds of a campaign: `short_seeds` in the suite, `long_seeds` with FOGRIG_LONG set.
inline int campaign_seeds(int short_seeds, int long_seeds) {
  return std::getenv("FOGRIG_LONG") ? long_seeds : short_seeds;
}

}  // namespace fogrig::pipelines
