#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>

#include "core/units.hpp"
#include "daq/compensation.hpp"
#include "procedures/pipelines/axes_m1.hpp"
#include "procedures/pipelines/axes_m2.hpp"
#include "procedures/pipelines/magnetic.hpp"
#include "procedures/pipelines/multiposition.hpp"
#include "procedures/pipelines/noise.hpp"
#include "procedures/pipelines/rate_ladder.hpp"
#include "procedures/pipelines/thermal.hpp"
#include "procedures/plan.hpp"
#include "procedures/run_analysis.hpp"
#include "procedures/run_truth.hpp"

namespace fogrig::procedures {

namespace {
using nlohmann::json;
using pipelines::Result;
using RunPipeline =
    std::function<Result(std::int64_t run, const std::string& db_path, core::Executor* executor)>;
using SegmentFilter = std::function<bool(const storage::SegmentRecord&)>;

std::string run_label(std::int64_t run) { return "run " + std::to_string(run); }

// A run's samples in the pipelines' shape, with its truth when simulated.
struct Loaded {
  storage::RunRecord run;
  storage::StreamLayout layout;
  pipelines::RunData data;
  std::vector<storage::SegmentRecord> records;  // of data.segments, same order
  std::optional<RunTruth> truth;
  LoadStats stats;
};

Loaded load(std::int64_t run, const std::string& db, const SegmentFilter& want) {
  Loaded l;
  RunData raw = load_run_data(db, run, LoadOptions{want});
  for (const auto& s : raw.segments)
    if (!s.rate.empty() && !s.rate.front().empty()) l.records.push_back(s.segment);
  l.run = raw.run;
  l.layout = raw.layout;
  l.data = to_pipeline_data(std::move(raw), &l.stats);
  l.truth = run_truth(l.run);
  return l;
}

bool has(const json& c, const char* key) { return c.is_object() && c.contains(key) && !c[key].is_null(); }
bool is_thermal_segment(const storage::SegmentRecord& s) {
  return has(s.conditions, "temp_level_c") || has(s.conditions, "grad_level_c_per_min") ||
         has(s.conditions, "cycle");
}

void note_common(Result& r, const Loaded& l) {
  r.diagnostics["segments_used"] = l.data.segments.size();
  if (l.stats.filled > 0) r.diagnostics["interpolated_samples"] = l.stats.filled;
  if (l.stats.trimmed > 0) {
    r.diagnostics["unsettled_samples_trimmed"] = l.stats.trimmed;
    r.diagnostics["unsettled_segments"] = l.stats.trimmed_segments;
  }
  r.diagnostics["site"] = {{"lat_deg", units::rad_to_deg(l.data.site.lat_rad)},
                           {"lon_deg", units::rad_to_deg(l.data.site.lon_rad)}};
  r.diagnostics["simulated"] = l.truth.has_value();
}

// --- truth helpers ------------------------------------------------------------------------

core::Vec3 field_P(const RunTruth& t, const pipelines::SegmentData& s) {
  const core::Mat3 R =
      pipelines::R_L_P_setup(s.conditions.setup, units::deg_to_rad(s.conditions.azimuth_deg.value_or(0.0)));
  core::Vec3 b = R.transpose() * t.field_L_tesla();
  if (s.conditions.shield.value_or(false)) b /= t.shield_attenuation;
  return b;
}

// Mean gyro temperature (°C) and its slope (°C/min) over a segment; 25 °C, 0 without a series.
std::pair<double, double> temp_and_gradient(const pipelines::SegmentData& s, int g, double rate_hz) {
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

// The static error of gyro g averaged over the segments (duration-weighted): bias + thermal
// drift at each segment's temperature and gradient + magnetic error of the field there.
double static_error_truth(const RunTruth& t, const std::vector<const pipelines::SegmentData*>& segs, int g,
                          double rate_hz) {
  double sum = 0, total = 0;
  for (const auto* s : segs) {
    const auto [temp, grad] = temp_and_gradient(*s, g, rate_hz);
    const double w = static_cast<double>(s->samples());
    sum += w * t.static_error_dph(g, field_P(t, *s), temp, grad);
    total += w;
  }
  return total > 0 ? sum / total : 0.0;
}

void set_axes_truth(Result& r, const RunTruth& t) {
  for (auto& p : r.parameters)
    if (p.unit == "arcsec" && p.name.size() == 3 && p.name[0] == 'd') p.truth = t.angle_arcsec(p.name);
}

void set_sf_truth(Result& r, const RunTruth& t) {
  for (std::size_t g = 1; g <= t.gyros.size(); ++g) {
    const std::string s = "_g" + std::to_string(g);
    r.set_truth("sf" + s, t.gyros[g - 1].sf_ppm);
    r.set_truth("sf_asym" + s, t.gyros[g - 1].asym_ppm);
  }
}

std::vector<const pipelines::SegmentData*> of_kind(const pipelines::RunData& d, const std::string& kind) {
  std::vector<const pipelines::SegmentData*> v;
  for (const auto& s : d.segments)
    if (s.kind == kind) v.push_back(&s);
  return v;
}

void set_bias_truth(Result& r, const std::optional<RunTruth>& truth, const pipelines::RunData& data) {
  if (!truth) return;
  const auto statics = of_kind(data, "static");
  for (std::size_t g = 1; g <= truth->gyros.size(); ++g)
    r.set_truth("bias_g" + std::to_string(g),
                static_error_truth(*truth, statics, static_cast<int>(g), data.rate_hz));
  r.diagnostics["bias_truth"] =
      "injected bias + thermal drift at the segments' gyro temperature and gradient + magnetic error of the "
      "field at "
      "each position (shield applied), duration-weighted over the static segments";
}

// Thermal truth: the injected polynomial re-expanded about the pipeline's T_ref; c_00 holds
// every constant error of the test position (bias, magnetic, scale factor and misalignment on
// the Earth rate), as the fitted constant does.
void set_thermal_truth(Result& r, const std::optional<RunTruth>& truth, const pipelines::RunData& data,
                       double ref_c) {
  if (!truth) return;
  const RunTruth& t = *truth;
  const pipelines::SegmentData* pos = nullptr;
  for (const auto& s : data.segments)
    if (s.conditions.temp_level_c) {
      pos = &s;
      break;
    }
  if (!pos) return;
  const core::Vec3 w_P = pipelines::R_L_P_setup(pos->conditions.setup,
                                                units::deg_to_rad(pos->conditions.azimuth_deg.value_or(0.0)))
                             .transpose() *
                         core::earth_rate_L(data.site);
  for (std::size_t g = 1; g <= t.gyros.size(); ++g) {
    const core::GyroErrorModel& e = t.gyros[g - 1];
    std::map<std::pair<int, int>, double> c;
    const double d = ref_c - e.thermal.reference_temp_c;
    for (const auto& term : e.thermal.terms)
      for (int i = 0; i <= term.p; ++i) {
        double binom = 1;
        for (int k = 0; k < i; ++k) binom = binom * (term.p - k) / (k + 1);
        c[{i, term.q}] += term.coeff_dph * binom * std::pow(d, term.p - i);
      }
    core::GyroErrorModel flat = e;
    flat.thermal = core::ThermalModel{};
    const core::Vec3 a = core::sensitive_axis(static_cast<int>(g), t.misalignment);
    const core::Vec3 u = core::coil_direction(static_cast<int>(g), a, e.mag_dir_deg);
    const double constant =
        units::rads_to_dph(core::gyro_output_rads(flat, a, u, w_P, field_P(t, *pos), ref_c, 0.0) -
                           core::sensitive_axis(static_cast<int>(g), core::Misalignment{}).dot(w_P));
    c[{0, 0}] += constant;
    const std::string sfx = "_g" + std::to_string(g);
    for (auto& p : r.parameters) {
      if (p.name.size() != 4 + sfx.size() || p.name.rfind("c_", 0) != 0 || p.name.substr(4) != sfx) continue;
      const int pp = p.name[2] - '0', qq = p.name[3] - '0';
      auto it = c.find({pp, qq});
      p.truth = it == c.end() ? 0.0 : it->second;
    }
  }
  r.diagnostics["thermal_truth"] =
      "injected polynomial re-expanded about T_ref; c_00 = every constant error at the test position";
}

void set_magnetic_truth(Result& r, const RunTruth& t) {
  if (t.gyros.size() < 2) return;
  const pipelines::MagneticTruth m =
      pipelines::magnetic_truth(t.gyros, t.misalignment, t.field_L_tesla(), t.shield_attenuation);
  r.set_truth("dOmega_x_mag", m.x.offset_dph);
  r.set_truth("S_x_mag", m.x.amplitude_dph);
  r.set_truth("dphi_x_mag", m.x.phase_deg);
  r.set_truth("dOmega_y_mag", m.y.offset_dph);
  r.set_truth("S_y_mag", m.y.amplitude_dph);
  r.set_truth("dphi_y_mag", m.y.phase_deg);
  // Phases compare on the circle.
  for (auto& p : r.parameters)
    if (p.unit == "deg" && p.truth) {
      double e = std::fmod(p.estimate - *p.truth + 540.0, 360.0) - 180.0;
      p.truth = p.estimate - e;
    }
}

// --- pipelines on runs ----------------------------------------------------------------------

Result noise_on_run(std::int64_t run, const std::string& db, core::Executor* executor) {
  LoadOptions only_rates;
  only_rates.want = [](const storage::SegmentRecord& s) { return s.kind == "static"; };
  only_rates.temperatures = only_rates.indices = false;
  RunData d = load_run_data(db, run, only_rates);
  if (d.segments.empty())
    throw std::invalid_argument(run_label(run) +
                                " has no closed static segment to analyse (noise needs one)");
  pipelines::NoiseInput in;
  in.rate_hz = d.layout.rate_hz;
  in.options.executor = executor;
  std::int64_t missing = 0;
  for (int c = 0; c < d.layout.rate_channels; ++c) {
    const std::string name = d.layout.rate_channel_name(c);
    // One segment's column is moved; several are joined, each freed once copied.
    std::vector<double> series;
    if (d.segments.size() == 1) {
      series = std::move(d.segments.front().rate[c]);
    } else {
      std::size_t n = 0;
      for (const auto& seg : d.segments) n += seg.rate[c].size();
      series.reserve(n);
      for (auto& seg : d.segments) {
        series.insert(series.end(), seg.rate[c].begin(), seg.rate[c].end());
        std::vector<double>().swap(seg.rate[c]);
      }
    }
    // The launch-vehicle unit's accelerometers (lv6 channels 4..6, m/s²) are not gyros: the
    // pipeline reports them in their own units (pipelines/noise.hpp).
    const bool accel = d.layout.unit_type == "lv6" && c >= 3;
    (accel ? in.accel_names : in.names).push_back(name);
    (accel ? in.accels_mps2 : in.rates_rads).push_back(std::move(series));
  }
  for (const auto& seg : d.segments) missing += seg.missing;
  const std::vector<std::string> names = in.names, accel_names = in.accel_names;
  Result r = pipelines::run_noise(std::move(in));
  r.diagnostics["segments"] = d.segments.size();
  r.diagnostics["missing_samples"] = missing;
  if (missing > 0) r.diagnostics["note"] = "lost samples were skipped (series concatenated)";
  if (auto t = run_truth(d.run)) {
    for (int g = 1; g <= static_cast<int>(names.size()) && g <= static_cast<int>(t->gyros.size()); ++g) {
      const std::string s = "_" + names[g - 1];
      const auto& e = t->gyros[g - 1];
      r.set_truth("Q" + s, e.quant_arcsec);
      r.set_truth("N" + s, e.arw_deg_rth);
      r.set_truth("B" + s, e.bias_instability_dph);
      r.set_truth("K" + s, e.rrw_dph_rth);
      r.set_truth("R" + s, 0.0);  // the virtual rig injects no rate ramp
    }
    // The accelerometers' white-noise density of the sim config (imu.accels[i].noise_ug_rthz).
    const json& sc = d.run.sim_config;
    if (sc.contains("imu") && sc["imu"].contains("accels") && sc["imu"]["accels"].is_array())
      for (std::size_t a = 0; a < accel_names.size() && a < sc["imu"]["accels"].size(); ++a)
        if (sc["imu"]["accels"][a].contains("noise_ug_rthz") &&
            sc["imu"]["accels"][a]["noise_ug_rthz"].is_number())
          r.set_truth("N_" + accel_names[a], sc["imu"]["accels"][a]["noise_ug_rthz"].get<double>());
  }
  return r;
}

// Static segments for bias estimates: not thermal cells; the shielded ones when there are any.
std::vector<std::int64_t> bias_static_ids(const std::vector<storage::SegmentRecord>& segs) {
  std::vector<std::int64_t> all, shielded;
  for (const auto& s : segs) {
    if (s.kind != "static" || is_thermal_segment(s) || s.last_sample < s.first_sample) continue;
    all.push_back(s.id);
    if (has(s.conditions, "shield") && s.conditions["shield"].is_boolean() &&
        s.conditions["shield"].get<bool>())
      shielded.push_back(s.id);
  }
  return shielded.empty() ? all : shielded;
}

SegmentFilter static_for_bias(std::int64_t run, const std::string& db) {
  std::vector<storage::SegmentRecord> segs;
  {
    storage::RunStore store(db);
    segs = store.segments(run);
  }
  const auto ids = bias_static_ids(segs);
  const std::set<std::int64_t> keep(ids.begin(), ids.end());
  return [keep](const storage::SegmentRecord& s) { return keep.count(s.id) > 0; };
}

void require(const Loaded& l, std::int64_t run, const std::string& pipeline, const std::string& kind,
             const std::string& why) {
  for (const auto& s : l.data.segments)
    if (s.kind == kind) return;
  throw std::invalid_argument(pipeline + ": " + run_label(run) + " has no closed segments of kind \"" + kind +
                              "\" (" + why + ")");
}

Result multiposition_on_run(std::int64_t run, const std::string& db) {
  Loaded l = load(run, db, static_for_bias(run, db));
  require(l, run, "multiposition", "static", "static positions with setup and azimuth_deg");
  Result r = pipelines::analyze_multiposition(l.data);
  note_common(r, l);
  set_bias_truth(r, l.truth, l.data);
  return r;
}

SegmentFilter kinds(std::set<std::string> k, bool with_thermal = false) {
  return [k = std::move(k), with_thermal](const storage::SegmentRecord& s) {
    return k.count(s.kind) > 0 && (with_thermal || !is_thermal_segment(s));
  };
}

Result rate_ladder_on_run(std::int64_t run, const std::string& db) {
  Loaded l = load(run, db, kinds({"rate"}));
  require(l, run, "rate-ladder", "rate", "constant-rate segments with setup, rate_dps and azimuth_deg");
  Result r = pipelines::analyze_rate_ladder(l.data);
  note_common(r, l);
  r.diagnostics["axes"] =
      "nominal priors; a gyro turned about three axes (the skew gyro) gets its sensitivity vector fitted";
  if (l.truth) {
    set_sf_truth(r, *l.truth);
    set_axes_truth(r, *l.truth);
  }
  return r;
}

Result axes_on_run(std::int64_t run, const std::string& db, const std::string& name,
                   const std::function<Result(const pipelines::RunData&)>& f) {
  Loaded l = load(run, db, kinds({"static", "turn"}));
  require(l, run, name, "turn", "table turns with setup, azimuth_deg and turn_deg");
  require(l, run, name, "static", "static segments for the drift estimates");
  Result r = f(l.data);
  note_common(r, l);
  if (l.truth) {
    set_axes_truth(r, *l.truth);
    set_sf_truth(r, *l.truth);
    for (std::size_t g = 1; g <= l.truth->gyros.size(); ++g)
      r.set_truth("bias_g" + std::to_string(g), l.truth->gyros[g - 1].bias_dph);
  }
  return r;
}

Result axes_m1_on_run(std::int64_t run, const std::string& db) {
  return axes_on_run(run, db, "axes-m1",
                     [](const pipelines::RunData& d) { return pipelines::analyze_axes_m1(d); });
}
Result axes_m2_on_run(std::int64_t run, const std::string& db) {
  return axes_on_run(run, db, "axes-m2",
                     [](const pipelines::RunData& d) { return pipelines::analyze_axes_m2(d); });
}
Result axes_joint_on_run(std::int64_t run, const std::string& db) {
  return axes_on_run(run, db, "axes-joint",
                     [](const pipelines::RunData& d) { return pipelines::analyze_axes_joint(d); });
}

Result magnetic_on_run(std::int64_t run, const std::string& db) {
  Loaded l = load(run, db, [](const storage::SegmentRecord& s) {
    return s.kind == "static" && has(s.conditions, "shield") && !is_thermal_segment(s);
  });
  require(l, run, "magnetic", "static", "static Z-up segments at azimuths with shield set");
  Result r = pipelines::analyze_magnetic(l.data);
  note_common(r, l);
  if (l.truth) set_magnetic_truth(r, *l.truth);
  return r;
}

Result thermal_on_run(std::int64_t run, const std::string& db) {
  Loaded l = load(run, db, [](const storage::SegmentRecord& s) { return is_thermal_segment(s); });
  if (l.data.segments.empty())
    throw std::invalid_argument("thermal: " + run_label(run) +
                                " has no closed segments with temp_level_c and grad_level_c_per_min");
  pipelines::ThermalOptions opt;
  Result r = pipelines::analyze_thermal(l.data, opt);
  note_common(r, l);
  set_thermal_truth(r, l.truth, l.data, opt.reference_temp_c);
  return r;
}

// --- ground calibration ---------------------------------------------------------------------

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
  double* slot[8] = {&m.d12, &m.d13, &m.d21, &m.d23, &m.d31, &m.d32, &m.d42, &m.d43};
  const char* names[8] = {"d12", "d13", "d21", "d23", "d31", "d32", "d42", "d43"};
  for (int k = 0; k < 8; ++k) {
    const pipelines::Parameter* p = m2 ? m2->find(names[k]) : nullptr;
    std::string from = "axes-m2";
    if (!p && m1) p = m1->find(names[k]), from = "axes-m1";
    if (!p) {
      source[names[k]] = "nominal (not determined)";
      continue;
    }
    *slot[k] = units::arcsec_to_rad(p->estimate);
    source[names[k]] = from;
  }
  return m;
}

Result ground_calibration_on_run(std::int64_t run, const std::string& db, core::Executor* executor) {
  Loaded l = load(run, db, nullptr);
  if (l.data.segments.empty())
    throw std::invalid_argument("ground-calibration: " + run_label(run) + " has no closed segments");
  pipelines::validate(l.data, 4);
  const auto bias_ids = bias_static_ids(l.records);
  const std::set<std::int64_t> bias_set(bias_ids.begin(), bias_ids.end());
  // Sub-datasets by role: by the "part" condition where the plan marks the parts (the library's
  // ground-calibration does), else by kind and conditions.
  auto part_of = [](const storage::SegmentRecord& r) {
    return has(r.conditions, "part") && r.conditions["part"].is_string()
               ? r.conditions["part"].get<std::string>()
               : std::string();
  };
  bool parts = false;
  for (const auto& rec : l.records) parts = parts || !part_of(rec).empty();
  pipelines::RunData statics, motion, rates, thermal, mag, noise;
  for (auto* d : {&statics, &motion, &rates, &thermal, &mag, &noise}) {
    d->run = l.data.run;
    d->site = l.data.site;
    d->rate_hz = l.data.rate_hz;
  }
  std::vector<const pipelines::SegmentData*> other_statics;  // for the bias-instability estimate
  bool part_statics = false;
  for (const auto& rec : l.records)
    part_statics = part_statics || (part_of(rec) == "multiposition" && rec.kind == "static");
  for (std::size_t k = 0; k < l.data.segments.size(); ++k) {
    const auto& s = l.data.segments[k];
    const auto& rec = l.records[k];
    const std::string part = part_of(rec);
    const bool th = is_thermal_segment(rec);
    const bool bias_static =
        s.kind == "static" && (part_statics ? part == "multiposition" : bias_set.count(rec.id) > 0);
    if (bias_static)
      statics.segments.push_back(s);
    else if (s.kind == "static" && !th)
      other_statics.push_back(&s);
    if (parts) {
      if (part == "axes-m1" || part == "axes-m2") motion.segments.push_back(s);
      if (part == "rate-ladder" && s.kind == "rate") rates.segments.push_back(s);
      if (part == "thermal") thermal.segments.push_back(s);
      if (part == "magnetic" && s.kind == "static") mag.segments.push_back(s);
      if (part == "noise" && s.kind == "static") noise.segments.push_back(s);
    } else {
      if (bias_static || s.kind == "turn") motion.segments.push_back(s);
      if (s.kind == "rate" && !th) rates.segments.push_back(s);
      if (th) thermal.segments.push_back(s);
      if (s.kind == "static" && !th && s.conditions.shield) mag.segments.push_back(s);
    }
  }
  json sub = json::object(), skipped = json::object();
  auto attempt = [&](const std::string& name, const std::function<Result()>& f) -> std::optional<Result> {
    try {
      Result r = f();
      r.run = run;
      sub[name] = r.to_json();
      return r;
    } catch (const std::invalid_argument& e) {
      skipped[name] = e.what();
      return std::nullopt;
    }
  };
  auto mp = attempt("multiposition", [&] {
    if (statics.segments.empty()) throw std::invalid_argument("no static segments");
    pipelines::MultipositionOptions o;
    o.instability_segments = other_statics;  // the noise, magnetic and axes statics (own means)
    Result r = pipelines::analyze_multiposition(statics, o);
    set_bias_truth(r, l.truth, statics);
    return r;
  });
  if (!mp)
    throw std::invalid_argument("ground-calibration: " + run_label(run) +
                                ": the biases need static segments (" +
                                skipped["multiposition"].get<std::string>() + ")");
  auto m1 = attempt("axes-m1", [&] {
    Result r = pipelines::analyze_axes_m1(motion);
    if (l.truth) set_axes_truth(r, *l.truth);
    return r;
  });
  auto m2 = attempt("axes-m2", [&] {
    pipelines::AxesM2Options o;
    if (m1) {
      json ignore = json::object();
      o.prior = misalignment_from(&*m1, nullptr, ignore);
    }
    Result r = pipelines::analyze_axes_m2(motion, o);
    if (l.truth) set_axes_truth(r, *l.truth);
    return r;
  });
  json axes_source = json::object();
  const core::Misalignment axes = misalignment_from(m1 ? &*m1 : nullptr, m2 ? &*m2 : nullptr, axes_source);
  auto rl = attempt("rate-ladder", [&] {
    pipelines::RateLadderOptions o;
    o.axes = axes;
    Result r = pipelines::analyze_rate_ladder(rates, o);
    if (l.truth) set_sf_truth(r, *l.truth);
    return r;
  });
  pipelines::ThermalOptions topt;
  auto th = attempt("thermal", [&] {
    if (thermal.segments.empty()) throw std::invalid_argument("no thermal segments");
    Result r = pipelines::analyze_thermal(thermal, topt);
    set_thermal_truth(r, l.truth, thermal, topt.reference_temp_c);
    return r;
  });
  auto mg = attempt("magnetic", [&] {
    Result r = pipelines::analyze_magnetic(mag);
    if (l.truth) set_magnetic_truth(r, *l.truth);
    return r;
  });
  auto nz = attempt("noise", [&] {
    if (noise.segments.empty()) throw std::invalid_argument("no noise segment (part \"noise\")");
    pipelines::NoiseInput in;
    in.rate_hz = noise.rate_hz;
    in.options.executor = executor;
    for (std::size_t c = 0; c < noise.segments.front().rate_rads.size(); ++c) {
      in.names.push_back("g" + std::to_string(c + 1));
      std::vector<double> series;
      for (const auto& seg : noise.segments)
        series.insert(series.end(), seg.rate_rads[c].begin(), seg.rate_rads[c].end());
      in.rates_rads.push_back(std::move(series));
    }
    Result r = pipelines::run_noise(std::move(in));
    if (l.truth)
      for (std::size_t g = 1; g <= l.truth->gyros.size(); ++g) {
        const std::string sfx = "_g" + std::to_string(g);
        r.set_truth("N" + sfx, l.truth->gyros[g - 1].arw_deg_rth);
        r.set_truth("B" + sfx, l.truth->gyros[g - 1].bias_instability_dph);
        r.set_truth("K" + sfx, l.truth->gyros[g - 1].rrw_dph_rth);
      }
    return r;
  });

  Result out;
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
  for (auto& t : th ? th->tests : std::vector<pipelines::HypothesisTest>{}) out.tests.push_back(t);

  // The calibration file.
  daq::Calibration cal;
  cal.run = run;
  cal.created_at = l.run.ended_at.empty() ? l.run.created_at : l.run.ended_at;
  cal.rate_hz = l.data.rate_hz;
  cal.misalignment = axes;
  cal.axes.resize(4, 3);
  double tmin = 1e9, tmax = -1e9;
  for (const auto& s : l.data.segments)
    for (const auto& ch : s.temp_c)
      for (double v : ch) tmin = std::min(tmin, v), tmax = std::max(tmax, v);
  for (int g = 1; g <= 4; ++g) {
    daq::GyroCalibration gc;
    gc.name = l.layout.rate_channel_name(g - 1);
    const std::string s = "_g" + std::to_string(g);
    gc.bias_dph = mp->find("bias" + s) ? mp->find("bias" + s)->estimate : 0.0;
    if (rl && rl->find("sf" + s)) gc.sf_ppm = rl->find("sf" + s)->estimate;
    if (rl && rl->find("sf_asym" + s)) gc.asym_ppm = rl->find("sf_asym" + s)->estimate;
    if (th) gc.thermal = fitted_thermal(*th, g, topt.reference_temp_c);
    if (gc.thermal) {
      // Refer the bias to T_ref: remove the model's drift at the static segments' temperature.
      std::vector<const pipelines::SegmentData*> ss;
      for (const auto& seg : statics.segments) ss.push_back(&seg);
      double sum = 0, total = 0;
      for (const auto* seg : ss) {
        const auto [temp, grad] = temp_and_gradient(*seg, g, l.data.rate_hz);
        sum += static_cast<double>(seg->samples()) * gc.thermal->drift_dph(temp, grad);
        total += static_cast<double>(seg->samples());
      }
      if (total > 0) gc.bias_dph -= sum / total;
    }
    cal.gyros.push_back(gc);
    cal.axes.row(g - 1) = core::sensitive_axis(g, axes).transpose();
  }
  if (tmin <= tmax) cal.validity.temp_min_c = tmin, cal.validity.temp_max_c = tmax;
  double gmin = -0.05, gmax = 0.05, rmax = 0;
  for (const auto& s : thermal.segments)
    if (s.conditions.grad_level_c_per_min)
      gmin = std::min(gmin, *s.conditions.grad_level_c_per_min),
      gmax = std::max(gmax, *s.conditions.grad_level_c_per_min);
  for (const auto& s : l.data.segments)
    if (s.conditions.rate_dps) rmax = std::max(rmax, std::abs(*s.conditions.rate_dps));
  cal.validity.grad_min_c_per_min = gmin;
  cal.validity.grad_max_c_per_min = gmax;
  cal.validity.max_rate_dps = rmax > 0 ? rmax : 10.0;

  out.diagnostics["calibration"] = cal.to_json();
  out.diagnostics["pipelines"] = sub;
  out.diagnostics["skipped"] = skipped;
  out.diagnostics["axes_source"] = axes_source;
  note_common(out, l);

  // Before / after (docs/methods/orbital.md, accuracy figures) on a simulated run: "before" is the injected
  // error an uncalibrated unit shows, "after" the error left once the estimate is applied.
  if (l.truth) {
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
    for (json r :
         {row("bias", "deg/h", "bias_g", 0.3, 0.05), row("scale factor", "ppm", "sf_g", 1000.0, 20.0),
          row("asymmetry", "ppm", "sf_asym", std::nan(""), std::nan("")),
          row("axis orientation", "arcsec", "d", 306.0, 20.0)})
      if (!r.is_null()) table.push_back(r);
    out.diagnostics["accuracy_summary"] = table;
  }
  std::string verdict = "calibration file from";
  for (auto& [k, v] : sub.items()) verdict += " " + k;
  if (!skipped.empty()) {
    verdict += "; skipped:";
    for (auto& [k, v] : skipped.items()) verdict += " " + k;
  }
  out.verdict = verdict;
  return out;
}

const std::map<std::string, RunPipeline>& table() {
  // The pipelines without a long parallel loop run on the calling thread.
  auto serial = [](Result (*f)(std::int64_t, const std::string&)) -> RunPipeline {
    return [f](std::int64_t run, const std::string& db, core::Executor*) { return f(run, db); };
  };
  static const std::map<std::string, RunPipeline> t = {
      {"noise", noise_on_run},
      {"multiposition", serial(multiposition_on_run)},
      {"rate-ladder", serial(rate_ladder_on_run)},
      {"axes-m1", serial(axes_m1_on_run)},
      {"axes-m2", serial(axes_m2_on_run)},
      {"axes-joint", serial(axes_joint_on_run)},
      {"magnetic", serial(magnetic_on_run)},
      {"thermal", serial(thermal_on_run)},
      {"ground-calibration", ground_calibration_on_run},
  };
  return t;
}
}  // namespace

std::vector<std::string> run_pipeline_names() {
  std::vector<std::string> v;
  for (const auto& [k, f] : table()) v.push_back(k);
  return v;
}

pipelines::Result analyze_run(const std::string& name, std::int64_t run, const std::string& db_path,
                              core::Executor* executor) {
  auto it = table().find(name);
  if (it == table().end()) {
    std::string list;
    for (const auto& [k, f] : table()) list += (list.empty() ? "" : ", ") + k;
    throw PlanError("pipeline", "unknown pipeline '" + name + "' (available: " + list + ")");
  }
  pipelines::Result r = it->second(run, db_path, executor);
  r.run = run;
  return r;
}

}  // namespace fogrig::procedures
