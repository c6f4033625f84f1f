// Library templates on the turntable: multiposition, rate-ladder, axes-m1, axes-m2, magnetic,
// and the whole ground sequence (ground-calibration). Segment conditions as the pipelines read
// them (procedures/pipelines/segment_data.hpp): setup, shield, azimuth_deg (ψ = ψ0 − θ1,
// measured at the first sample), and for turns and rate segments turn_deg / rate_dps.
#include <array>
#include <cmath>

#include "procedures/library.hpp"

namespace fogrig::procedures::library {

using nlohmann::json;

namespace {
std::string num(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", x);
  return buf;
}
}  // namespace

void append_multiposition(Builder& b, int positions, double dwell_s, const std::vector<std::string>& setups) {
  for (const auto& setup : setups) {
    b.mount(setup);
    for (int k = 0; k < positions; ++k) {
      const double psi = 360.0 * k / positions;
      b.table_position(b.table_for_azimuth(psi));
      b.static_segment("pos" + std::to_string(k + 1) + "-" + setup, dwell_s);
    }
  }
}

void append_rate_ladder(Builder& b, const std::vector<double>& rates_dps, double dwell_s,
                        const std::vector<std::string>& setups) {
  for (const auto& setup : setups) {
    b.mount(setup);
    b.table_position(0.0);
    for (double r : rates_dps) {
      for (double sign : {1.0, -1.0}) {
        const double rate = sign * std::abs(r);
        b.table_rate(rate);
        b.rate_segment("rate" + std::string(rate > 0 ? "+" : "") + num(rate) + "-" + setup, dwell_s);
      }
    }
    b.table_stop();
  }
}

void append_axes_m1(Builder& b, double static_s, double turn_deg, double rate_dps, bool both_directions) {
  const double from = -turn_deg / 2.0, to = turn_deg / 2.0;
  for (const std::string setup : {"Z", "X", "Y"}) {
    b.mount(setup);
    b.table_position(from);
    b.static_segment("m1-static-" + setup, static_s);
    b.turn("m1-turn+" + setup, to, rate_dps);
    if (both_directions) {
      b.static_segment("m1-static-end-" + setup, static_s);
      b.turn("m1-turn-" + setup, from, rate_dps);
    }
  }
}

void append_axes_m2(Builder& b, double static_s, double rate_dps, bool back_turn) {
  for (const std::string setup : {"Z", "X", "Y"}) {
    b.mount(setup);
    // The first horizontal axis of the setup points North before the flat turn.
    const double north = b.table_for_azimuth(0.0);
    b.table_position(north);
    b.static_segment("m2-before-" + setup, static_s);
    b.turn("m2-flat-" + setup, north + 180.0, rate_dps);
    b.static_segment("m2-after-" + setup, static_s);
    if (back_turn) {
      b.turn("m2-back-" + setup, north, rate_dps);
      b.static_segment("m2-back-after-" + setup, static_s);
    }
  }
}

void append_magnetic(Builder& b, int positions, double step_deg, double start_azimuth_deg, double dwell_s,
                     double coil_current_a, double coil_dwell_s) {
  b.mount("Z");
  // θ1 of the first azimuth in [0, 360): the sequence then turns down to ≥ −360.
  double theta1 = std::fmod(b.rig().zero_azimuth_deg - start_azimuth_deg, 360.0);
  if (theta1 < 0) theta1 += 360.0;
  for (const bool fitted : {false, true}) {
    b.shield(fitted);
    for (int i = 0; i < positions; ++i) {
      b.table_position(theta1 - step_deg * i);
      const std::string n = std::to_string(i + 1);
      if (coil_current_a > 0.0) b.coil(0.0);
      b.static_segment(std::string(fitted ? "mag-shielded-" : "mag-open-") + n, dwell_s);
      if (fitted || coil_current_a <= 0.0) continue;
      // +I then −I, and −I then +I at the next azimuth: a slow drift of the bias cancels from
      // the sequence's differences instead of adding the same sign at every azimuth.
      for (const double sign : i % 2 == 0 ? std::array{1.0, -1.0} : std::array{-1.0, 1.0}) {
        b.coil(sign * coil_current_a);
        b.static_segment(std::string(sign > 0 ? "mag-coil+" : "mag-coil-") + n, coil_dwell_s);
      }
    }
    if (coil_current_a > 0.0) b.coil(0.0);
  }
}

namespace {

ParamSpec number(const std::string& name, const std::string& unit, const std::string& what, double def,
                 double lo, double hi) {
  return {name, "number", unit, what, def, lo, hi, {}};
}
ParamSpec integer(const std::string& name, const std::string& what, int def, int lo, int hi) {
  return {name, "integer", "", what, def, lo, hi, {}};
}
ParamSpec boolean(const std::string& name, const std::string& what, bool def) {
  return {name, "boolean", "", what, def, std::nullopt, std::nullopt, {}};
}
ParamSpec text(const std::string& name, const std::string& what, const std::string& def) {
  return {name, "string", "", what, def, std::nullopt, std::nullopt, {}};
}

double d(const json& p, const char* k) { return p.at(k).get<double>(); }
int i(const json& p, const char* k) { return p.at(k).get<int>(); }
bool flag(const json& p, const char* k) { return p.at(k).get<bool>(); }

}  // namespace

ProcedureSpec multiposition() {
  ProcedureSpec s;
  s.name = "multiposition";
  s.title = "Multi-position static test (bias)";
  s.description =
      "Static segments at equally spaced azimuths in each setup (docs/methods/ground.md §7); the Earth rate "
      "is the "
      "reference of the bias estimate.";
  s.params = {integer("positions", "azimuths per setup, equally spaced over 360°", 8, 2, 72),
              number("dwell_s", "s", "static acquisition per position", 300.0, 1.0, 36000.0),
              text("setups", "setups in order (letters Z, X, Y)", "Z")};
  s.expand = [](const json& p, const RigInfo& rig) {
    Builder b(rig);
    append_multiposition(b, i(p, "positions"), d(p, "dwell_s"), setup_list(p, "setups"));
    return b.finish({"multiposition"});
  };
  return s;
}

ProcedureSpec rate_ladder() {
  ProcedureSpec s;
  s.name = "rate-ladder";
  s.title = "Rate ladder (scale factor)";
  s.description =
      "± table rates over the range with each gyro axis in turn along the rotation axis (setups Z, X, Y), "
      "one constant-rate segment per rate (docs/methods/ground.md §7).";
  s.params = {text("rates_dps", "magnitudes of the ladder, °/s, comma separated (each run + and −)",
                   "0.1,0.5,1,2,5,10"),
              number("dwell_s", "s", "acquisition per rate", 60.0, 1.0, 36000.0),
              text("setups", "setups in order (letters Z, X, Y)", "ZXY")};
  s.expand = [](const json& p, const RigInfo& rig) {
    const auto rates = number_list(p, "rates_dps");
    for (double r : rates)
      if (!(std::abs(r) > 0) || std::abs(r) > 400)
        throw PlanError("params.rates_dps",
                        "rates must be non-zero and within ±400 °/s (got " + num(r) + ")");
    Builder b(rig);
    append_rate_ladder(b, rates, d(p, "dwell_s"), setup_list(p, "setups"));
    return b.finish({"rate-ladder"});
  };
  return s;
}

ProcedureSpec axes_m1() {
  ProcedureSpec s;
  s.name = "axes-m1";
  s.title = "Sensitive axes, method 1 (direct measurements)";
  s.description =
      "Per setup (Z, X, Y up): static drift segment, then the calibration turn by turn_deg at rate_dps "
      "recorded "
      "whole (docs/methods/ground.md §6 method 1); with both_directions also the turn back and a second "
      "static.";
  s.params = {
      number("static_s", "s", "static drift acquisition per setup", 300.0, 1.0, 36000.0),
      number("turn_deg", "deg", "calibration turn angle (from −turn/2 to +turn/2)", 360.0, 10.0, 720.0),
      number("rate_dps", "deg/s", "table rate of the turns", 10.0, 0.1, 100.0),
      boolean("both_directions", "also turn back (cancels drift, separates scale factor and asymmetry)",
              true)};
  s.expand = [](const json& p, const RigInfo& rig) {
    Builder b(rig);
    append_axes_m1(b, d(p, "static_s"), d(p, "turn_deg"), d(p, "rate_dps"), flag(p, "both_directions"));
    return b.finish({"axes-m1"});
  };
  return s;
}

ProcedureSpec axes_m2() {
  ProcedureSpec s;
  s.name = "axes-m2";
  s.title = "Sensitive axes, method 2 (180° flat turns)";
  s.description =
      "Per setup (Z, X, Y up): the first horizontal axis to North, static, a 180° flat turn recorded whole, "
      "static (docs/methods/ground.md §6 method 2); with back_turn also the turn back and a static.";
  s.params = {number("static_s", "s", "static acquisition before and after each turn", 120.0, 1.0, 36000.0),
              number("rate_dps", "deg/s", "table rate of the flat turns", 10.0, 0.1, 100.0),
              boolean("back_turn", "also turn back by 180°", true)};
  s.expand = [](const json& p, const RigInfo& rig) {
    Builder b(rig);
    append_axes_m2(b, d(p, "static_s"), d(p, "rate_dps"), flag(p, "back_turn"));
    return b.finish({"axes-m2"});
  };
  return s;
}

ProcedureSpec magnetic() {
  ProcedureSpec s;
  s.name = "magnetic";
  s.title = "Magnetic sensitivity";
  s.description =
      "Z up, level: static segments at 25 azimuths 15° apart (a full turn and the closing point), without "
      "and "
      "then with the magnetic shield (docs/methods/ground.md §4). With coil_current_a the Helmholtz coil "
      "applies +I and −I at each open azimuth: each gyro's sensitivity vector (magnitude, direction in its "
      "coil plane, axial part).";
  s.params = {integer("positions", "azimuths per shield state", 25, 4, 145),
              number("step_deg", "deg", "azimuth step", 15.0, 1.0, 90.0),
              number("start_azimuth_deg", "deg", "first azimuth ψ_start", 0.0, -360.0, 360.0),
              number("dwell_s", "s", "static acquisition per azimuth", 120.0, 1.0, 36000.0),
              number("coil_current_a", "A",
                     "Helmholtz coil current applied as ±I at each open azimuth (0 = Earth field only)", 0.0,
                     0.0, 1000.0),
              number("coil_dwell_s", "s", "static acquisition per coil polarity", 30.0, 1.0, 36000.0)};
  s.expand = [](const json& p, const RigInfo& rig) {
    if (d(p, "step_deg") * (i(p, "positions") - 1) > 360.0 + 1e-9)
      throw PlanError("params.positions", "positions × step_deg must span at most 360° (the table range)");
    const double coil = d(p, "coil_current_a");
    if (coil > 0.0 && !(rig.coil_max_current_a > 0.0))
      throw PlanError("params.coil_current_a", "this rig has no Helmholtz coil (daemon config coil)");
    if (coil > rig.coil_max_current_a)
      throw PlanError("params.coil_current_a",
                      "exceeds the coil source's limit of " + num(rig.coil_max_current_a) + " A");
    if (coil > 0.0 && i(p, "positions") < 5)
      throw PlanError("params.positions", "the coil fit needs at least 5 azimuths");
    Builder b(rig);
    append_magnetic(b, i(p, "positions"), d(p, "step_deg"), d(p, "start_azimuth_deg"), d(p, "dwell_s"), coil,
                    d(p, "coil_dwell_s"));
    return b.finish({"magnetic"});
  };
  return s;
}

ProcedureSpec ground_calibration() {
  ProcedureSpec s;
  s.name = "ground-calibration";
  s.title = "Ground calibration (the whole sequence)";
  s.description =
      "The ground sequence in one run: noise, magnetic (open, then shielded), thermal cyclogram, axes method "
      "1 "
      "and 2, multi-position bias and the rate ladder, the shield fitted after the magnetic test. Segment "
      "labels "
      "are prefixed with the part (\"axes-m1/m1-turn+Z\") and conditions carry \"part\".";
  s.params = {number("noise_s", "s", "noise acquisition (0 = skip)", 3600.0, 0.0, 360000.0),
              number("static_s", "s", "static acquisitions of the magnetic, axes and multi-position parts",
                     120.0, 1.0, 36000.0),
              number("rate_dwell_s", "s", "acquisition per rate of the ladder", 120.0, 1.0, 36000.0),
              boolean("thermal", "include the thermal cyclogram", true),
              integer("thermal_segment_samples", "samples per thermal segment", 240000, 200, 2400000)};
  s.expand = [](const json& p, const RigInfo& rig) {
    Builder b(rig);
    const double st = d(p, "static_s");
    if (d(p, "noise_s") > 0) {
      b.set_part("noise");
      b.shield(false);
      append_noise(b, d(p, "noise_s"), 0.0);
    }
    b.set_part("magnetic");
    append_magnetic(b, 25, 15.0, 0.0, st);
    if (flag(p, "thermal")) {
      b.set_part("thermal");
      ThermalDesign td;
      td.segment_samples = p.at("thermal_segment_samples").get<std::int64_t>();
      b.mount("Z");
      append_thermal(b, td);
    }
    b.set_part("axes-m1");
    append_axes_m1(b, st, 360.0, 10.0, true);
    b.set_part("axes-m2");
    append_axes_m2(b, st, 10.0, true);
    b.set_part("multiposition");
    append_multiposition(b, 8, st, {"Z", "X", "Y"});
    b.set_part("rate-ladder");
    append_rate_ladder(b, {0.1, 0.5, 1, 2, 5, 10}, d(p, "rate_dwell_s"), {"Z", "X", "Y"});
    return b.finish({"ground-calibration"});
  };
  return s;
}

}  // namespace fogrig::procedures::library
