// Helpers for the certificate tests and bench (header-only; not part of the library API): an
// acceptance record as the accept-core branch writes it, and a station context.
#pragma once

#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "certificate/document.hpp"

namespace fogrig::certificate::testing {

// A record with `n` measurements (n ≥ 4 covers a one-sided limit, a null std_error and every
// verdict), on run 7 (and run 8 when two_runs).
inline nlohmann::json acceptance_record(int n = 6, bool two_runs = false) {
  using nlohmann::json;
  json ms = json::array();
  static const char* kVerdicts[] = {"pass", "conditional_pass", "conditional_fail", "fail", "error"};
  for (int i = 0; i < n; ++i) {
    json m = {
        {"requirement", "REQ-" + std::to_string(100 + i)},
        {"parameter", "bias_g" + std::to_string(i % 4 + 1) + (i >= 4 ? "_" + std::to_string(i / 4) : "")},
        {"estimate", 0.1234 + 0.0101 * i},
        {"std_error", 0.0061 + 0.0001 * i},
        {"expanded_uncertainty", 0.0122 + 0.0002 * i},
        {"unit", i % 3 == 2 ? "ppm" : "deg/h"},
        {"lower_limit", -0.5},
        {"upper_limit", 0.5 + 0.25 * i},
        {"verdict", kVerdicts[i % 5]},
        {"probability_of_conformance", 0.95 - 0.01 * i}};
    if (i == 1) m["lower_limit"] = nullptr;  // one-sided
    if (i == 2) m["std_error"] = nullptr;
    ms.push_back(m);
  }
  json runs = two_runs ? json::array({7, 8}) : json::array({7});
  return {{"id", 42},
          {"unit", {{"serial", "SN-0042"}, {"part_number", "FOG-4A"}, {"firmware", "2.3.1"}}},
          {"spec", {{"name", "space4-acceptance"}, {"version", "1.2"}, {"sha256", std::string(64, 'a')}}},
          {"runs", runs},
          {"decision_rule", {{"rule", "guarded"}, {"k", 2}}},
          {"outcome", "conditional_pass"},
          {"measurements", ms},
          {"created_at", "2026-12-20T14:00:00.000Z"},
          {"authorised_by", "alice"}};
}

inline RunInfo run_info(std::int64_t id, const std::string& samples_sha256 = std::string(64, 'b')) {
  RunInfo r;
  r.id = id;
  r.procedure = "bias-static";
  r.plan_sha256 = std::string(64, 'c');
  r.started_at = "2026-12-20T12:00:00.000Z";
  r.ended_at = "2026-12-20T13:00:00.000Z";
  r.unit_temp_min_c = 24.75;
  r.unit_temp_max_c = 25.5;
  r.conditions = {{"ambient_c", 22.0}};
  r.samples_sha256 = samples_sha256;
  r.samples = 720000;
  return r;
}

inline CertificateContext context(bool virtual_rig = true) {
  CertificateContext c;
  c.station_id = "rigA";
  c.station_name = "Rig A, building 3";
  c.site = {"Toulouse lab 2", 43.56, 1.47, 150.0};
  c.equipment = {{"turntable", "Acutrol ACT2000", "T-1001", "2027-03-31", "table A"},
                 {"chamber", "Watlow F4T", "C-77", "2027-01-15", ""}};
  c.software_version = "fogrig 0.1.0 (git test)";
  c.virtual_rig = virtual_rig;
  c.runs = {run_info(7), run_info(8)};
  c.issued_at = "2026-12-20T15:30:00Z";
  return c;
}

// Runs a shell command; its stdout (throws when it cannot start).
inline std::string run_command(const std::string& cmd, int* status = nullptr) {
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) throw std::runtime_error("cannot run " + cmd);
  std::string out;
  char buf[4096];
  std::size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int rc = pclose(p);
  if (status) *status = rc;
  return out;
}

}  // namespace fogrig::certificate::testing
