#include "procedures/pipelines/ground_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include "core/units.hpp"
#include "procedures/pipelines/axes_m1.hpp"
#include "procedures/pipelines/axes_m2.hpp"
#include "procedures/pipelines/magnetic.hpp"
#include "procedures/pipelines/multiposition.hpp"
#include "procedures/pipelines/noise.hpp"
#include "procedures/pipelines/rate_ladder.hpp"
#include "procedures/pipelines/thermal.hpp"

namespace fogrig::pipelines {

using nlohmann::json;

namespace {

bool has(const json& c, const char* key) { return c.is_object() && c.contains(key) && !c[key].is_null(); }

std::string part_of(const json& c) {
  return has(c, "part") && c["part"].is_string() ? c["part"].get<std::string>() : std::string();
}

GroundPartPlan& slot(GroundPlan& p, GroundPart part) { return p.parts[static_cast<int>(part)]; }

// Thermal model of gyro g from the thermal result's c_pq_gN parameters, without c_00.
std::optional<core::ThermalModel> fitted_thermal(const Result& th, int g, double ref_c) {
  const std::string sfx = "_g" + std::to_string(g);
  core::ThermalModel m;
  m.preset = "custom";
  m.reference_temp_c = ref_c;
  bool any = false;
  for (const auto& p : th.parameters) {
    if (p.name.size() != 4 + sfx.size() || p.name.rfind("c_", 0) != 0 || p.name.substr(4) != sfx) continue;
    any = true;
    const int pp = p.name[2] - '0', qq = p.name[3] - '0';
    if (pp == 0 && qq == 0) continue;
    m.terms.push_back({pp, qq, p.estimate});
  }
  if (!any) return std::nullopt;
  return m;
}

core::Misalignment misalignment_from(const Result* m1, const Result* m2, json& source) {
  core::Misalignment m;
  double* slot_of[8] = {&m.d12, &m.d13, &m.d21, &m.d23, &m.d31, &m.d32, &m.d42, &m.d43};
  const char* names[8] = {"d12", "d13", "d21", "d23", "d31", "d32", "d42", "d43"};
  for (int k = 0; k < 8; ++k) {
    const Parameter* p = m2 ? m2->find(names[k]) : nullptr;
    std::string from = "axes-m2";
    if (!p && m1) p = m1->find(names[k]), from = "axes-m1";
    if (!p) {
      source[names[k]] = "nominal (not determined)";
      continue;
    }
    *slot_of[k] = units::arcsec_to_rad(p->estimate);
    source[names[k]] = from;
  }
  return m;
}

// The accuracy table of a simulated run: "before" is the injected error an uncalibrated unit
// shows, "after" the error left once the estimate is applied (docs/methods/orbital.md, accuracy
// figures).
json accuracy_summary(const Result& out) {
  auto row = [&](const std::string& what, const std::string& unit, const std::string& prefix,
                 double paper_before, double paper_after) {
    double before = 0, after = 0;
    int n = 0;
    for (const auto& p : out.parameters) {
      if (!p.truth || p.name.rfind(prefix, 0) != 0 || p.unit != unit) continue;
      if (prefix == "d" && p.name.size() != 3) continue;
      before = std::max(before, std::abs(*p.truth));
      after = std::max(after, std::abs(*p.error()));
      ++n;
    }
    if (n == 0) return json();
    return json{{"quantity", what},          {"unit", unit},       {"parameters", n},
                {"before_max", before},      {"after_max", after}, {"paper_before", paper_before},
                {"paper_after", paper_after}};
  };
  json table = json::array();
  for (json r : {row("bias", "deg/h", "bias_g", 0.3, 0.05), row("scale factor", "ppm", "sf_g", 1000.0, 20.0),
                 row("asymmetry", "ppm", "sf_asym", std::nan(""), std::nan("")),
                 row("axis orientation", "arcsec", "d", 306.0, 20.0)})
    if (!r.is_null()) table.push_back(r);
  return table;
}

}  // namespace

bool is_thermal_conditions(const json& c) {
  return has(c, "temp_level_c") || has(c, "grad_level_c_per_min") || has(c, "cycle");
}

GroundPlan plan_ground_calibration(std::span<const GroundSegment> segments) {
  GroundPlan plan;
  // Static segments for bias estimates: not thermal cells; the shielded ones when there are any.
  std::set<std::int64_t> all_statics, shielded;
  bool part_statics = false;
  for (const auto& s : segments) {
    plan.marked_parts = plan.marked_parts || !part_of(s.conditions).empty();
    part_statics = part_statics || (part_of(s.conditions) == "multiposition" && s.kind == "static");
    if (s.kind != "static" || is_thermal_conditions(s.conditions)) continue;
    all_statics.insert(s.id);
    if (has(s.conditions, "shield") && s.conditions["shield"].is_boolean() &&
        s.conditions["shield"].get<bool>())
      shielded.insert(s.id);
  }
  const std::set<std::int64_t>& bias_set = shielded.empty() ? all_statics : shielded;
  for (const auto& s : segments) {
    SegmentConditions c;
    try {
      c = SegmentConditions::from_json(s.conditions);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument("segment '" + s.label + "': " + e.what());
    }
    const std::string part = part_of(s.conditions);
    const bool th = is_thermal_conditions(s.conditions);
    const bool bias_static =
        s.kind == "static" && (part_statics ? part == "multiposition" : bias_set.count(s.id) > 0);
    auto add = [&](GroundPart p) { slot(plan, p).segments.push_back(s.id); };
    if (bias_static)
      add(GroundPart::statics);
    else if (s.kind == "static" && !th)
      add(GroundPart::other_statics);
    if (plan.marked_parts) {
      if (part == "axes-m1" || part == "axes-m2") add(GroundPart::motion);
      if (part == "rate-ladder" && s.kind == "rate") add(GroundPart::rates);
      if (part == "thermal") add(GroundPart::thermal);
      if (part == "magnetic" && s.kind == "static") add(GroundPart::magnetic);
      if (part == "noise" && s.kind == "static") add(GroundPart::noise);
    } else {
      if (bias_static || s.kind == "turn") add(GroundPart::motion);
      if (s.kind == "rate" && !th) add(GroundPart::rates);
      if (th) add(GroundPart::thermal);
      if (s.kind == "static" && !th && c.shield) add(GroundPart::magnetic);
    }
    const bool in_thermal = !slot(plan, GroundPart::thermal).segments.empty() &&
                            slot(plan, GroundPart::thermal).segments.back() == s.id;
    if (in_thermal && c.grad_level_c_per_min) {
      plan.grad_min_c_per_min = std::min(plan.grad_min_c_per_min, *c.grad_level_c_per_min);
      plan.grad_max_c_per_min = std::max(plan.grad_max_c_per_min, *c.grad_level_c_per_min);
    }
    if (c.rate_dps) plan.max_rate_dps = std::max(plan.max_rate_dps, std::abs(*c.rate_dps));
    if (s.kind == "turn" || s.kind == "rate")
      for (auto& p : plan.parts)
        if (!p.segments.empty() && p.segments.back() == s.id) p.indices = true;
  }
  // The thermal pipeline fits the drift on temp_c; the bias statics' temperatures refer the
  // biases to T_ref (and give a simulated run's truth).
  slot(plan, GroundPart::statics).temperatures = true;
  slot(plan, GroundPart::thermal).temperatures = true;
  return plan;
}

std::pair<double, double> segment_temperature(const SegmentData& s, int g, double rate_hz) {
  if (s.temp_c.size() < static_cast<std::size_t>(g) || s.temp_c[g - 1].empty()) return {25.0, 0.0};
  const auto& v = s.temp_c[g - 1];
  const double n = static_cast<double>(v.size());
  long double sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const long double x = static_cast<long double>(i) / rate_hz;
    sx += x, sy += v[i], sxx += x * x, sxy += x * v[i];
  }
  const long double den = n * sxx - sx * sx;
  const double slope = den > 0 ? static_cast<double>((n * sxy - sx * sy) / den) : 0.0;
  return {static_cast<double>(sy / n), slope * 60.0};
}

GroundCalibration run_ground_calibration(const GroundCalibrationInput& input, const GroundPlan& plan,
                                         const GroundPartLoader& load, const GroundAnnotator& annotate) {
  const std::string run_label = input.run ? "run " + std::to_string(*input.run) : std::string("the run");
  // One part at a time: loaded when its pipelines run, dropped after.
  auto fetch = [&](GroundPart part) {
    RunData d;
    const GroundPartPlan& p = plan[part];
    if (!p.segments.empty()) {
      d = load(part, p);
      validate(d, 4);
    }
    d.run = input.run;
    d.site = input.site;
    d.rate_hz = input.rate_hz;
    return d;
  };
  json sub = json::object(), skipped = json::object();
  auto attempt = [&](const std::string& name, const RunData& data,
                     const std::function<Result()>& f) -> std::optional<Result> {
    try {
      Result r = f();
      if (annotate) annotate(name, r, data);
      r.run = input.run;
      sub[name] = r.to_json();
      return r;
    } catch (const std::invalid_argument& e) {
      skipped[name] = e.what();
      return std::nullopt;
    }
  };

  // Biases, with the other statics' own means for the bias-instability term.
  struct StaticTemperature {
    double samples;
    std::array<std::pair<double, double>, 4> temp_grad;  // per gyro: °C, °C/min
  };
  std::vector<StaticTemperature> static_temps;
  std::optional<Result> mp;
  {
    const RunData statics = fetch(GroundPart::statics);
    const RunData others = fetch(GroundPart::other_statics);
    mp = attempt("multiposition", statics, [&] {
      if (statics.segments.empty()) throw std::invalid_argument("no static segments");
      MultipositionOptions o;
      o.executor = input.executor;
      for (const auto& s : others.segments) o.instability_segments.push_back(&s);
      return analyze_multiposition(statics, o);
    });
    for (const auto& s : statics.segments) {
      StaticTemperature t{static_cast<double>(s.samples()), {}};
      for (int g = 1; g <= 4; ++g) t.temp_grad[g - 1] = segment_temperature(s, g, input.rate_hz);
      static_temps.push_back(t);
    }
  }
  if (!mp)
    throw std::invalid_argument("ground-calibration: " + run_label + ": the biases need static segments (" +
                                skipped["multiposition"].get<std::string>() + ")");

  // Axes: method 1, then method 2 with method 1 as its prior.
  std::optional<Result> m1, m2;
  {
    const RunData motion = fetch(GroundPart::motion);
    m1 = attempt("axes-m1", motion, [&] { return analyze_axes_m1(motion); });
    m2 = attempt("axes-m2", motion, [&] {
      AxesM2Options o;
      if (m1) {
        json ignore = json::object();
        o.prior = misalignment_from(&*m1, nullptr, ignore);
      }
      return analyze_axes_m2(motion, o);
    });
  }
  json axes_source = json::object();
  const core::Misalignment axes = misalignment_from(m1 ? &*m1 : nullptr, m2 ? &*m2 : nullptr, axes_source);

  std::optional<Result> rl;
  {
    const RunData rates = fetch(GroundPart::rates);
    rl = attempt("rate-ladder", rates, [&] {
      RateLadderOptions o;
      o.axes = axes;
      return analyze_rate_ladder(rates, o);
    });
  }
  const ThermalOptions topt = [&] {
    ThermalOptions o;
    o.executor = input.executor;
    return o;
  }();
  std::optional<Result> th;
  {
    const RunData thermal = fetch(GroundPart::thermal);
    th = attempt("thermal", thermal, [&] {
      if (thermal.segments.empty()) throw std::invalid_argument("no thermal segments");
      return analyze_thermal(thermal, topt);
    });
  }
  std::optional<Result> mg;
  {
    const RunData mag = fetch(GroundPart::magnetic);
    mg = attempt("magnetic", mag, [&] { return analyze_magnetic(mag); });
  }
  std::optional<Result> nz;
  {
    RunData noise = fetch(GroundPart::noise);
    nz = attempt("noise", noise, [&] {
      if (noise.segments.empty()) throw std::invalid_argument("no noise segment (part \"noise\")");
      NoiseInput in;
      in.rate_hz = noise.rate_hz;
      in.options.executor = input.executor;
      for (std::size_t c = 0; c < noise.segments.front().rate_rads.size(); ++c) {
        in.names.push_back("g" + std::to_string(c + 1));
        std::vector<double> series;
        for (const auto& seg : noise.segments)
          series.insert(series.end(), seg.rate_rads[c].begin(), seg.rate_rads[c].end());
        in.rates_rads.push_back(std::move(series));
      }
      return run_noise(std::move(in));
    });
  }

  GroundCalibration gc;
  Result& out = gc.result;
  out.pipeline = "ground-calibration";
  out.version = 1;
  auto take = [&](const std::optional<Result>& r, const std::function<bool(const std::string&)>& pick) {
    if (!r) return;
    for (const auto& p : r->parameters)
      if (pick(p.name) && !out.find(p.name)) out.parameters.push_back(p);
  };
  take(mp, [](const std::string& n) { return n.rfind("bias_g", 0) == 0; });
  take(rl, [](const std::string& n) { return n.rfind("sf", 0) == 0; });
  take(m2, [](const std::string&) { return true; });
  take(m1, [](const std::string&) { return true; });
  take(th, [](const std::string&) { return true; });
  take(mg, [](const std::string& n) { return n.size() > 4 && n.substr(n.size() - 4) == "_mag"; });
  take(nz, [](const std::string& n) { return n.rfind("N_g", 0) == 0 || n.rfind("B_g", 0) == 0; });
  for (auto& t : th ? th->tests : std::vector<HypothesisTest>{}) out.tests.push_back(t);

  // The calibration file's values.
  GroundCalibrationFile& cal = gc.calibration;
  cal.rate_hz = input.rate_hz;
  cal.misalignment = axes;
  for (int g = 1; g <= 4; ++g) {
    GroundGyroCalibration gyro;
    gyro.name = static_cast<std::size_t>(g) <= input.gyro_names.size() ? input.gyro_names[g - 1]
                                                                       : "g" + std::to_string(g);
    const std::string s = "_g" + std::to_string(g);
    gyro.bias_dph = mp->find("bias" + s) ? mp->find("bias" + s)->estimate : 0.0;
    if (rl && rl->find("sf" + s)) gyro.sf_ppm = rl->find("sf" + s)->estimate;
    if (rl && rl->find("sf_asym" + s)) gyro.asym_ppm = rl->find("sf_asym" + s)->estimate;
    if (th) gyro.thermal = fitted_thermal(*th, g, topt.reference_temp_c);
    if (gyro.thermal) {
      // Refer the bias to T_ref: remove the model's drift at the static segments' temperature.
      double sum = 0, total = 0;
      for (const auto& t : static_temps) {
        const auto [temp, grad] = t.temp_grad[g - 1];
        sum += t.samples * gyro.thermal->drift_dph(temp, grad);
        total += t.samples;
      }
      if (total > 0) gyro.bias_dph -= sum / total;
    }
    cal.gyros.push_back(gyro);
  }
  cal.temp_range_c = input.temp_range_c;
  cal.grad_min_c_per_min = plan.grad_min_c_per_min;
  cal.grad_max_c_per_min = plan.grad_max_c_per_min;
  cal.max_rate_dps = plan.max_rate_dps > 0 ? plan.max_rate_dps : 10.0;

  out.diagnostics["pipelines"] = sub;
  out.diagnostics["skipped"] = skipped;
  out.diagnostics["axes_source"] = axes_source;
  if (input.simulated) out.diagnostics["accuracy_summary"] = accuracy_summary(out);
  std::string verdict = "calibration file from";
  for (auto& [k, v] : sub.items()) verdict += " " + k;
  if (!skipped.empty()) {
    verdict += "; skipped:";
    for (auto& [k, v] : skipped.items()) verdict += " " + k;
  }
  out.verdict = verdict;
  return gc;
}

}  // namespace fogrig::pipelines
