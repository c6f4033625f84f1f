#include "acceptance/catalog.hpp"

#include <algorithm>
#include <set>

namespace fogrig::acceptance {
namespace {

const char* const kAngles8[] = {"d12", "d13", "d21", "d23", "d31", "d32", "d42", "d43"};

void add(std::vector<CatalogEntry>& v, const std::string& pipeline, const std::string& name,
         const std::string& unit, const std::string& emitted = "") {
  v.push_back({pipeline, name, unit, emitted.empty() ? unit : emitted});
}

void noise(std::vector<CatalogEntry>& v, const std::string& pipeline, int gyros, bool all_terms) {
  for (int g = 1; g <= gyros; ++g) {
    const std::string s = "_g" + std::to_string(g);
    if (all_terms) add(v, pipeline, "Q" + s, "arcsec");
    add(v, pipeline, "N" + s, "deg/rth");
    add(v, pipeline, "B" + s, "deg/h");
    if (all_terms) {
      add(v, pipeline, "K" + s, "deg/h/rth");
      add(v, pipeline, "R" + s, "deg/h/h");
    }
  }
}

void per_gyro(std::vector<CatalogEntry>& v, const std::string& pipeline, int gyros, const std::string& prefix,
              const std::string& unit) {
  for (int g = 1; g <= gyros; ++g) add(v, pipeline, prefix + "_g" + std::to_string(g), unit);
}

void angles(std::vector<CatalogEntry>& v, const std::string& pipeline, int first, int count) {
  for (int k = first; k < first + count; ++k) add(v, pipeline, kAngles8[k], "arcsec");
}

// c_pq for p + q ≤ 3 (the drift model's terms, pipelines/thermal_model.cpp).
std::string thermal_unit(int p, int q) {
  static const char* const t[] = {"", "/C", "/C^2", "/C^3"};
  static const char* const g[] = {"", "/(C/min)", "/(C/min)^2", "/(C/min)^3"};
  return std::string("deg/h") + t[p] + g[q];
}

void thermal(std::vector<CatalogEntry>& v, const std::string& pipeline, int gyros) {
  for (int g = 1; g <= gyros; ++g)
    for (int d = 0; d <= 3; ++d)
      for (int q = 0; q <= d; ++q) {
        const int p = d - q;
        add(v, pipeline, "c_" + std::to_string(p) + std::to_string(q) + "_g" + std::to_string(g),
            thermal_unit(p, q), "deg/h");
      }
}

void magnetic(std::vector<CatalogEntry>& v, const std::string& pipeline, bool all) {
  for (const char* sfx : {"_open", "_shielded", "_mag"}) {
    if (!all && std::string(sfx) != "_mag") continue;
    for (const char* axis : {"x", "y"}) {
      add(v, pipeline, std::string("dOmega_") + axis + sfx, "deg/h");
      add(v, pipeline, std::string("S_") + axis + sfx, "deg/h");
      add(v, pipeline, std::string("dphi_") + axis + sfx, "deg");
    }
  }
}

}  // namespace

std::vector<CatalogEntry> parameter_catalog(int gyros) {
  gyros = std::clamp(gyros, 1, 4);
  const int angle_count = gyros == 4 ? 8 : 2 * gyros;
  std::vector<CatalogEntry> v;
  noise(v, "noise", gyros, true);
  if (gyros == 3)
    for (int a = 1; a <= 3; ++a) {
      add(v, "noise", "N_a" + std::to_string(a), "ug/rtHz");
      add(v, "noise", "B_a" + std::to_string(a), "ug");
    }
  per_gyro(v, "multiposition", gyros, "bias", "deg/h");
  for (const char* p : {"rate-ladder", "axes-joint"}) {
    per_gyro(v, p, gyros, "sf", "ppm");
    per_gyro(v, p, gyros, "sf_asym", "ppm");
  }
  per_gyro(v, "rate-ladder", gyros, "sf_nonlin", "ppm");
  if (gyros == 4) angles(v, "rate-ladder", 6, 2);
  angles(v, "axes-m1", 0, angle_count);
  angles(v, "axes-m2", 0, std::min(angle_count, 6));
  angles(v, "axes-joint", 0, angle_count);
  per_gyro(v, "axes-joint", gyros, "bias", "deg/h");
  magnetic(v, "magnetic", true);
  thermal(v, "thermal", gyros);
  // ground-calibration: the parameters it takes from its sub-pipelines (run_pipelines.cpp).
  per_gyro(v, "ground-calibration", gyros, "bias", "deg/h");
  per_gyro(v, "ground-calibration", gyros, "sf", "ppm");
  per_gyro(v, "ground-calibration", gyros, "sf_asym", "ppm");
  per_gyro(v, "ground-calibration", gyros, "sf_nonlin", "ppm");
  angles(v, "ground-calibration", 0, angle_count);
  thermal(v, "ground-calibration", gyros);
  magnetic(v, "ground-calibration", false);
  noise(v, "ground-calibration", gyros, false);
  return v;
}

std::vector<std::string> catalog_pipelines() {
  std::set<std::string> s;
  for (const auto& e : parameter_catalog(4)) s.insert(e.pipeline);
  return {s.begin(), s.end()};
}

bool glob_match(std::string_view pattern, std::string_view name) {
  // Iterative matcher with one backtrack point for the last '*'.
  std::size_t p = 0, n = 0, star = std::string_view::npos, mark = 0;
  while (n < name.size()) {
    if (p < pattern.size() && (pattern[p] == '?' || pattern[p] == name[n])) {
      ++p, ++n;
    } else if (p < pattern.size() && pattern[p] == '*') {
      star = p++;
      mark = n;
    } else if (star != std::string_view::npos) {
      p = star + 1;
      n = ++mark;
    } else {
      return false;
    }
  }
  while (p < pattern.size() && pattern[p] == '*') ++p;
  return p == pattern.size();
}

}  // namespace fogrig::acceptance
