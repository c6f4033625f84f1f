// libFuzzer target for plan and procedure JSON (procedures/plan.hpp, procedures/catalog.hpp):
// what POST /api/v1/runs and `fogrig acquire` hand to the planner. The input is JSON; a
// document with "steps" is a user's plan (Plan::from_json), any other object is a procedure
// request {"procedure": name, "params": {...}} (Catalog::builtin().expand). Properties:
//  * either the input is accepted or PlanError is thrown with a non-empty field and a message
//    that starts with the field (no other exception, no crash, no UB);
//  * an accepted plan round-trips through its JSON form: Plan::from_json of to_json().dump()
//    is accepted and gives the same to_json() and the same planned duration;
//  * an expanded procedure passes the same (the catalogue validates its own output).
// Run: fuzz_plan_json fuzz/corpus/fuzz_plan_json -max_total_time=60
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "procedures/catalog.hpp"
#include "procedures/plan.hpp"

using namespace fogrig::procedures;
using nlohmann::json;

namespace {

[[noreturn]] void fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "fuzz_plan_json: property failed: %s\n%s\n", what, detail.c_str());
  std::abort();
}

void check_error(const PlanError& e) {
  if (e.field().empty()) fail("PlanError without a field", e.what());
  if (std::strncmp(e.what(), e.field().c_str(), e.field().size()) != 0)
    fail("PlanError message does not start with its field", e.what());
}

bool same(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

void check_round_trip(const Plan& p) {
  const json first = p.to_json();
  Plan again;
  try {
    again = Plan::from_json(json::parse(first.dump()));
  } catch (const PlanError& e) {
    fail("an accepted plan's JSON is refused", std::string(e.what()) + "\n" + first.dump());
  }
  if (again.to_json() != first)
    fail("round trip changed the plan", first.dump() + "\n" + again.to_json().dump());
  if (!same(again.duration_s(), p.duration_s())) fail("round trip changed the duration", first.dump());
  if (!std::isfinite(p.duration_s()) || p.duration_s() < 0)
    fail("an accepted plan has no finite duration", first.dump());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const json j = json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return 0;
  try {
    if (j.is_object() && !j.contains("steps") && j.contains("procedure") && j["procedure"].is_string()) {
      const json params = j.value("params", json::object());
      check_round_trip(Catalog::builtin().expand(j["procedure"].get<std::string>(), params, RigInfo{}));
    } else {
      check_round_trip(Plan::from_json(j));
    }
  } catch (const PlanError& e) {
    check_error(e);
  }
  return 0;
}
