// fogrig analyze orbital --input FILE.csv [--json] [--settle-s S] [--zeta Z] [--rls-baseline-s B]
// In-orbit calibration (drift, scale factor, IMU-to-star-tracker misalignment) on recorded
// telemetry; the CSV format is in procedures/pipelines/orbital_telemetry.hpp and
// docs/methods/orbital.md.
#include <cstdio>
#include <fstream>
#include <iostream>

#include "app/commands/registry.hpp"
#include "procedures/pipelines/orbital_calibration.hpp"

namespace fogrig::app {
namespace {

namespace orb = pipelines::orbital;

struct Args {
  std::string input;
  bool json = false;
  orb::OrbitalOptions opt;
};

int run(const Args& a) {
  std::ifstream in(a.input, std::ios::binary);
  if (!in) throw CommandError("cannot open --input '" + a.input + "'");
  orb::Telemetry tm;
  try {
    tm = orb::read_telemetry_csv(in);
  } catch (const orb::TelemetryFormatError& e) {
    throw CommandError(a.input + ": " + e.what());
  }
  if (!(a.opt.settle_s > 0.0) || !(a.opt.zeta > 0.0) || !(a.opt.rls_baseline_s > 0.0))
    throw CommandError("--settle-s, --zeta and --rls-baseline-s must be > 0");
  pipelines::Result r;
  try {
    r = orb::to_result(orb::calibrate_orbital(tm, a.opt), a.opt);
  } catch (const std::invalid_argument& e) {
    throw CommandError(a.input + ": " + e.what());
  }
  if (a.json) {
    std::cout << r.to_json().dump(1) << "\n";
    return 0;
  }
  std::printf("%-8s %-7s %16s %12s\n", "name", "unit", "estimate", "std_error");
  for (const auto& p : r.parameters)
    std::printf("%-8s %-7s %16.8g %12.4g\n", p.name.c_str(), p.unit.c_str(), p.estimate,
                p.std_error.value_or(0.0));
  for (const auto& n : r.diagnostics["notes"]) std::printf("note: %s\n", n.get<std::string>().c_str());
  std::printf("%s\n", r.verdict.c_str());
  return 0;
}

CommandAction setup_analyze_orbital(CLI::App& sub) {
  auto a = std::make_shared<Args>();
  sub.add_option("--input", a->input,
                 "telemetry CSV: t_s, wx_rads..wz_rads (or g1_rads..g4_rads), q0..q3, st_valid")
      ->required();
  sub.add_flag("--json", a->json, "print the result contract as JSON");
  sub.add_option("--settle-s", a->opt.settle_s, "observer 2 % settling time, s (default 60)");
  sub.add_option("--zeta", a->opt.zeta, "observer damping (default 0.7)");
  sub.add_option("--rls-baseline-s", a->opt.rls_baseline_s,
                 "tracker pair baseline for the misalignment RLS, s (default 30)");
  return [a] { return run(*a); };
}

}  // namespace

FOGRIG_COMMAND("analyze/orbital",
               "In-orbit calibration on recorded FOG + star-tracker telemetry (docs/methods/orbital.md)",
               setup_analyze_orbital);

}  // namespace fogrig::app
