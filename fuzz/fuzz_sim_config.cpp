// libFuzzer target for the virtual rig's sim config (sim/sim_config.hpp, docs/sim-config.md):
// what `fogrig sim --sim-config FILE` and the simulated runs read. Properties on every JSON
// input:
//  * parse_sim_config either accepts it or throws SimConfigError whose message starts with its
//    key path (no other exception, no crash, no UB);
//  * an accepted config round-trips as the header promises: to_json() (dumped to text and parsed
//    again, as it is stored with a run) is accepted and resolves to the same config;
//  * to_json() is the resolved config: every value finite.
// Run: fuzz_sim_config fuzz/corpus/fuzz_sim_config -max_total_time=60
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "sim/sim_config.hpp"

using namespace fogrig::sim;
using nlohmann::json;

namespace {

[[noreturn]] void fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "fuzz_sim_config: property failed: %s\n%s\n", what, detail.c_str());
  std::abort();
}

void check_finite(const json& j) {
  if (j.is_number_float() && !std::isfinite(j.get<double>()))
    fail("a resolved value is not finite", j.dump());
  if (j.is_structured())
    for (const auto& v : j) check_finite(v);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const json j = json::parse(data, data + size, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) return 0;
  SimConfig c;
  try {
    c = parse_sim_config(j);
  } catch (const SimConfigError& e) {
    if (!e.path().empty() && std::strncmp(e.what(), e.path().c_str(), e.path().size()) != 0)
      fail("SimConfigError message does not start with its path", e.what());
    return 0;
  }
  const json resolved = to_json(c);
  check_finite(resolved);
  SimConfig again;
  try {
    again = parse_sim_config(json::parse(resolved.dump()));
  } catch (const SimConfigError& e) {
    fail("an accepted config's to_json() is refused", std::string(e.what()) + "\n" + resolved.dump());
  }
  if (to_json(again) != resolved)
    fail("the round trip changed the config", resolved.dump() + "\n" + to_json(again).dump());
  return 0;
}
