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
#include "procedures/pipelines/ground_calibration.hpp"
#include "procedures/pipelines/magnetic.hpp"
#include "procedures/pipelines/multiposition.hpp"
#include "procedures/pipelines/noise.hpp"
#include "procedures/pipelines/rate_ladder.hpp"
#include "procedures/pipelines/thermal.hpp"
#include "procedures/plan.hpp"
#include "procedures/run_analysis.hpp"
#include "procedures/run_truth.hpp"
#include "storage/unit_store.hpp"

namespace fogrig::procedures {

namespace {
using nlohmann::json;
using pipelines::Result;
using RunPipeline =
    std::function<Result(std::int64_t run, int stream, const std::string& db_path, core::Executor* executor)>;
using SegmentFilter = std::function<bool(const storage::SegmentRecord&)>;

std::string run_label(std::int64_t run) { return "run " + std::to_string(run); }

// A run's samples in the pipelines' shape, with its truth when simulated.
struct Loaded {
  storage::RunRecord run;
  storage::StreamLayout layout;
  pipelines::RunData data;
  std::optional<RunTruth> truth;
  LoadStats stats;
};

// The truth of stream `stream` of a stored run (its unit's, procedures/run_truth.hpp).
std::optional<RunTruth> stream_truth(const storage::RunRecord& rec, int stream, const std::string& db) {
  if (!rec.sim_config.is_object() || rec.sim_config.empty()) return std::nullopt;
  return run_truth(rec, stream, stream_unit_serial(db, rec.id, stream));
}

Loaded load(std::int64_t run, int stream, const std::string& db, const SegmentFilter& want) {
  Loaded l;
  LoadOptions o;
  o.stream = stream;
  o.want = want;
  StoredRun raw = load_run_data(db, run, o);
  l.run = raw.run;
  l.layout = raw.layout;
  l.data = to_pipeline_data(std::move(raw), &l.stats);
  l.truth = stream_truth(l.run, stream, db);
  return l;
}

bool has(const json& c, const char* key) { return c.is_object() && c.contains(key) && !c[key].is_null(); }
bool is_thermal_segment(const storage::SegmentRecord& s) {
  return pipelines::is_thermal_conditions(s.conditions);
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

// The static error of gyro g averaged over the segments (duration-weighted): bias + thermal
// drift at each segment's temperature and gradient + magnetic error of the field there.
double static_error_truth(const RunTruth& t, const std::vector<const pipelines::SegmentData*>& segs, int g,
                          double rate_hz) {
  double sum = 0, total = 0;
  for (const auto* s : segs) {
    const auto [temp, grad] = pipelines::segment_temperature(*s, g, rate_hz);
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
  for (const auto& c : pipelines::coil_sensitivity_truth(t.gyros, t.misalignment)) {
    const std::string g = "_g" + std::to_string(c.gyro);
    r.set_truth("mag_sens" + g, c.sens_dph_per_ut);
    r.set_truth("mag_dir" + g, c.dir_deg);
    r.set_truth("mag_axial" + g, c.axial_dph_per_ut);
  }
  // Phases compare on the circle.
  for (auto& p : r.parameters)
    if (p.unit == "deg" && p.truth) {
      double e = std::fmod(p.estimate - *p.truth + 540.0, 360.0) - 180.0;
      p.truth = p.estimate - e;
    }
}

// --- pipelines on runs ----------------------------------------------------------------------

Result noise_on_run(std::int64_t run, int stream, const std::string& db, core::Executor* executor) {
  LoadOptions only_rates;
  only_rates.want = [](const storage::SegmentRecord& s) { return s.kind == "static"; };
  only_rates.temperatures = only_rates.indices = false;
  only_rates.rate_counts = true;  // 4 bytes a sample: the pipeline applies the LSB (bit-identical)
  only_rates.stream = stream;
  StoredRun d = load_run_data(db, run, only_rates);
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
    pipelines::CountSeries series;
    series.scale = d.layout.rate_lsb(c);
    if (d.segments.size() == 1) {
      series.counts = std::move(d.segments.front().rate_counts[c]);
    } else {
      std::size_t n = 0;
      for (const auto& seg : d.segments) n += seg.rate_counts[c].size();
      series.counts.reserve(n);
      for (auto& seg : d.segments) {
        series.counts.insert(series.counts.end(), seg.rate_counts[c].begin(), seg.rate_counts[c].end());
        core::CountColumn().swap(seg.rate_counts[c]);
      }
    }
    // The launch-vehicle unit's accelerometers (lv6 channels 4..6, m/s²) are not gyros: the
    // pipeline reports them in their own units (pipelines/noise.hpp).
    const bool accel = d.layout.unit_type == "lv6" && c >= 3;
    (accel ? in.accel_names : in.names).push_back(name);
    (accel ? in.accel_counts : in.rate_counts).push_back(std::move(series));
  }
  for (const auto& seg : d.segments) missing += seg.missing;
  const std::vector<std::string> names = in.names, accel_names = in.accel_names;
  Result r = pipelines::run_noise(std::move(in));
  r.diagnostics["segments"] = d.segments.size();
  r.diagnostics["missing_samples"] = missing;
  if (missing > 0) r.diagnostics["note"] = "lost samples were skipped (series concatenated)";
  if (auto t = stream_truth(d.run, stream, db)) {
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

Result multiposition_on_run(std::int64_t run, int stream, const std::string& db) {
  Loaded l = load(run, stream, db, static_for_bias(run, db));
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

Result rate_ladder_on_run(std::int64_t run, int stream, const std::string& db) {
  Loaded l = load(run, stream, db, kinds({"rate"}));
  require(l, run, "rate-ladder", "rate", "constant-rate segments with setup, rate_dps and azimuth_deg");
  pipelines::RateLadderOptions opt;
  // The table's specified wobble, from the rig's configuration stored with the run (never the
  // simulator's truth): the skew gyro's budget.
  const json& tt =
      l.run.rig_config.is_object() ? l.run.rig_config.value("turntable", json::object()) : json();
  if (tt.is_object() && tt.contains("wobble_arcsec") && tt["wobble_arcsec"].is_number())
    opt.rotation_axis_error_arcsec = tt["wobble_arcsec"].get<double>();
  Result r = pipelines::analyze_rate_ladder(l.data, opt);
  note_common(r, l);
  r.diagnostics["axes"] =
      "nominal priors; a gyro turned about three axes (the skew gyro) gets its sensitivity vector fitted";
  if (l.truth) {
    set_sf_truth(r, *l.truth);
    set_axes_truth(r, *l.truth);
  }
  return r;
}

Result axes_on_run(std::int64_t run, int stream, const std::string& db, const std::string& name,
                   const std::function<Result(const pipelines::RunData&)>& f) {
  Loaded l = load(run, stream, db, kinds({"static", "turn"}));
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

Result axes_m1_on_run(std::int64_t run, int stream, const std::string& db) {
  return axes_on_run(run, stream, db, "axes-m1",
                     [](const pipelines::RunData& d) { return pipelines::analyze_axes_m1(d); });
}
Result axes_m2_on_run(std::int64_t run, int stream, const std::string& db) {
  return axes_on_run(run, stream, db, "axes-m2",
                     [](const pipelines::RunData& d) { return pipelines::analyze_axes_m2(d); });
}
Result axes_joint_on_run(std::int64_t run, int stream, const std::string& db) {
  return axes_on_run(run, stream, db, "axes-joint",
                     [](const pipelines::RunData& d) { return pipelines::analyze_axes_joint(d); });
}

// The rig's Helmholtz coil from its configuration stored with the run (daemon config coil:
// ut_per_a, azimuth_deg, elevation_deg, ut_per_a_rel_uncertainty); nullopt without one.
std::optional<pipelines::CoilGeometry> rig_coil(const storage::RunRecord& run) {
  if (!run.rig_config.is_object() || !run.rig_config.contains("coil")) return std::nullopt;
  const json& c = run.rig_config["coil"];
  if (!c.is_object() || !c.contains("ut_per_a") || !c["ut_per_a"].is_number()) return std::nullopt;
  auto num = [&](const char* k, double fallback) {
    return c.contains(k) && c[k].is_number() ? c[k].get<double>() : fallback;
  };
  pipelines::CoilGeometry g;
  g.ut_per_a = c["ut_per_a"].get<double>();
  g.axis_L = core::lab_direction(units::deg_to_rad(num("azimuth_deg", 0.0)),
                                 units::deg_to_rad(num("elevation_deg", 0.0)));
  g.ut_per_a_rel_uncertainty = num("ut_per_a_rel_uncertainty", 0.0);
  return g;
}

Result magnetic_on_run(std::int64_t run, int stream, const std::string& db) {
  Loaded l = load(run, stream, db, [](const storage::SegmentRecord& s) {
    return s.kind == "static" && has(s.conditions, "shield") && !is_thermal_segment(s);
  });
  require(l, run, "magnetic", "static", "static Z-up segments at azimuths with shield set");
  pipelines::MagneticOptions opt;
  opt.coil = rig_coil(l.run);
  Result r = pipelines::analyze_magnetic(l.data, opt);
  note_common(r, l);
  if (l.truth) set_magnetic_truth(r, *l.truth);
  return r;
}

Result thermal_on_run(std::int64_t run, int stream, const std::string& db) {
  Loaded l = load(run, stream, db, [](const storage::SegmentRecord& s) { return is_thermal_segment(s); });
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
// The I/O edge of pipelines::run_ground_calibration (procedures/pipelines/ground_calibration.hpp).

// The run's closed segments (of stream `stream`, segments_stream) that hold stored samples on
// that stream, as the plan sees them, and
// the gyros' temperature range over them — both from the chunk summaries (cached in memory:
// one read, then a binary search per segment; only a segment's two edge chunks are decoded).
struct StoredSegments {
  std::vector<pipelines::GroundSegment> segments;
  std::optional<std::pair<double, double>> temp_range_c;
};
StoredSegments stored_segments(const storage::RunStore& store, const storage::SampleReader& reader,
                               std::int64_t run, int stream, const storage::StreamLayout& layout) {
  StoredSegments out;
  double tmin = 1e9, tmax = -1e9;
  const auto segments = store.segments(run);
  const int seg_stream = segments_stream(segments, stream);
  for (const auto& seg : segments) {
    if (seg.stream != seg_stream || seg.last_sample < seg.first_sample) continue;
    bool stored = false;  // a bucket of the segment's range is not empty
    for (int t = 0; t < layout.temp_channels; ++t)
      for (const auto& p :
           reader.decimate(run, stream, "t" + std::to_string(t + 1), seg.first_sample, seg.last_sample, 1)) {
        stored = true;
        tmin = std::min(tmin, p.min), tmax = std::max(tmax, p.max);
      }
    if (layout.temp_channels == 0)
      stored = !reader.decimate(run, stream, "g1", seg.first_sample, seg.last_sample, 1).empty();
    if (stored) out.segments.push_back({seg.id, seg.label, seg.kind, seg.conditions});
  }
  if (tmin <= tmax) out.temp_range_c = std::make_pair(tmin, tmax);
  return out;
}

// One part's segments with only the channels it needs, in the pipelines' shape. A segment in
// two parts (a magnetic static is also an "other static") enters the load statistics once.
pipelines::RunData load_part(const std::string& db, std::int64_t run, int stream,
                             const pipelines::GroundPartPlan& part, LoadStats& stats,
                             std::set<std::int64_t>& counted) {
  const std::set<std::int64_t> ids(part.segments.begin(), part.segments.end());
  LoadOptions o;
  o.stream = stream;
  o.want = [&ids](const storage::SegmentRecord& s) { return ids.count(s.id) > 0; };
  o.temperatures = part.temperatures;
  o.indices = part.indices;
  StoredRun raw = load_run_data(db, run, o);
  // What to_pipeline_data reads of the record (its id and the rig's site), without a copy of the
  // plan and configs for every segment.
  storage::RunRecord record;
  record.id = raw.run.id;
  if (raw.run.rig_config.is_object() && raw.run.rig_config.contains("site"))
    record.rig_config = {{"site", raw.run.rig_config["site"]}};
  pipelines::RunData out;
  for (auto& seg : raw.segments) {
    const std::int64_t id = seg.segment.id;
    StoredRun one{record, raw.layout, {}};
    one.segments.push_back(std::move(seg));
    LoadStats st;
    pipelines::RunData d = to_pipeline_data(std::move(one), &st);
    if (counted.insert(id).second) {
      stats.filled += st.filled;
      stats.trimmed += st.trimmed;
      for (auto& [label, n] : st.trimmed_segments.items()) stats.trimmed_segments[label] = n;
    }
    for (auto& s : d.segments) out.segments.push_back(std::move(s));
  }
  return out;
}

// The truth of a simulated run on each sub-result.
void add_ground_truth(const std::optional<RunTruth>& truth, const std::string& name, Result& r,
                      const pipelines::RunData& data) {
  if (name == "multiposition") set_bias_truth(r, truth, data);
  if (name == "thermal") set_thermal_truth(r, truth, data, pipelines::ThermalOptions{}.reference_temp_c);
  if (!truth) return;
  if (name == "axes-m1" || name == "axes-m2") set_axes_truth(r, *truth);
  if (name == "rate-ladder") set_sf_truth(r, *truth);
  if (name == "magnetic") set_magnetic_truth(r, *truth);
  if (name == "noise")
    for (std::size_t g = 1; g <= truth->gyros.size(); ++g) {
      const std::string sfx = "_g" + std::to_string(g);
      r.set_truth("N" + sfx, truth->gyros[g - 1].arw_deg_rth);
      r.set_truth("B" + sfx, truth->gyros[g - 1].bias_instability_dph);
      r.set_truth("K" + sfx, truth->gyros[g - 1].rrw_dph_rth);
    }
}

// The calibration file (daq/compensation.hpp) of the pipeline's values.
daq::Calibration calibration_file(const pipelines::GroundCalibrationFile& v, std::int64_t run,
                                  const storage::RunRecord& rec) {
  daq::Calibration cal;
  cal.run = run;
  cal.created_at = rec.ended_at.empty() ? rec.created_at : rec.ended_at;
  cal.rate_hz = v.rate_hz;
  cal.misalignment = v.misalignment;
  cal.axes.resize(4, 3);
  for (int g = 1; g <= 4; ++g) {
    const pipelines::GroundGyroCalibration& e = v.gyros[g - 1];
    cal.gyros.push_back({e.name, e.bias_dph, e.sf_ppm, e.asym_ppm, e.thermal});
    cal.axes.row(g - 1) = core::sensitive_axis(g, cal.misalignment).transpose();
  }
  if (v.temp_range_c)
    cal.validity.temp_min_c = v.temp_range_c->first, cal.validity.temp_max_c = v.temp_range_c->second;
  cal.validity.grad_min_c_per_min = v.grad_min_c_per_min;
  cal.validity.grad_max_c_per_min = v.grad_max_c_per_min;
  cal.validity.max_rate_dps = v.max_rate_dps;
  return cal;
}

// The metadata first, the parts planned from it, then each part loaded only while its
// pipelines run.
Result ground_calibration_on_run(std::int64_t run, int stream, const std::string& db,
                                 core::Executor* executor) {
  storage::RunStore store(db);
  const auto rec = store.get_run(run);
  if (!rec) throw std::invalid_argument(run_label(run) + " does not exist in " + db);
  const storage::SampleReader reader(db, std::make_shared<storage::SummaryCache>());
  const auto info = reader.stream(run, stream);
  if (!info)
    throw std::invalid_argument(run_label(run) + " has no recorded samples" +
                                (stream == 0 ? std::string() : " on stream " + std::to_string(stream)));
  const StoredSegments stored = stored_segments(store, reader, run, stream, info->layout);
  if (stored.segments.empty())
    throw std::invalid_argument("ground-calibration: " + run_label(run) + " has no closed segments");
  const pipelines::GroundPlan plan = pipelines::plan_ground_calibration(stored.segments);

  pipelines::GroundCalibrationInput in;
  in.run = run;
  in.site = run_site(*rec);
  in.rate_hz = info->layout.rate_hz;
  for (int c = 0; c < info->layout.rate_channels; ++c)
    in.gyro_names.push_back(info->layout.rate_channel_name(c));
  in.temp_range_c = stored.temp_range_c;
  const std::optional<RunTruth> truth = stream_truth(*rec, stream, db);
  in.simulated = truth.has_value();
  in.executor = executor;
  LoadStats stats;
  std::set<std::int64_t> counted;
  pipelines::GroundCalibration gc = pipelines::run_ground_calibration(
      in, plan,
      [&](pipelines::GroundPart, const pipelines::GroundPartPlan& part) {
        return load_part(db, run, stream, part, stats, counted);
      },
      [&](const std::string& name, Result& r, const pipelines::RunData& data) {
        add_ground_truth(truth, name, r, data);
      });

  Result& out = gc.result;
  out.diagnostics["calibration"] = calibration_file(gc.calibration, run, *rec).to_json();
  out.diagnostics["segments_used"] = stored.segments.size();
  if (stats.filled > 0) out.diagnostics["interpolated_samples"] = stats.filled;
  if (stats.trimmed > 0) {
    out.diagnostics["unsettled_samples_trimmed"] = stats.trimmed;
    out.diagnostics["unsettled_segments"] = stats.trimmed_segments;
  }
  out.diagnostics["site"] = {{"lat_deg", units::rad_to_deg(in.site.lat_rad)},
                             {"lon_deg", units::rad_to_deg(in.site.lon_rad)}};
  out.diagnostics["simulated"] = in.simulated;
  return std::move(gc.result);
}

const std::map<std::string, RunPipeline>& table() {
  // The pipelines without a long parallel loop run on the calling thread.
  auto serial = [](Result (*f)(std::int64_t, int, const std::string&)) -> RunPipeline {
    return [f](std::int64_t run, int stream, const std::string& db, core::Executor*) {
      return f(run, stream, db);
    };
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
                              core::Executor* executor, int stream) {
  auto it = table().find(name);
  if (it == table().end()) {
    std::string list;
    for (const auto& [k, f] : table()) list += (list.empty() ? "" : ", ") + k;
    throw PlanError("pipeline", "unknown pipeline '" + name + "' (available: " + list + ")");
  }
  if (stream < 0) throw std::invalid_argument("stream must be >= 0 (got " + std::to_string(stream) + ")");
  pipelines::Result r = it->second(run, stream, db_path, executor);
  r.run = run;
  r.stream = stream;
  r.unit_serial = stream_unit_serial(db_path, run, stream);
  return r;
}

std::vector<int> recorded_streams(const std::string& db_path, std::int64_t run) {
  const storage::SampleReader reader(db_path);
  std::vector<int> out;
  for (const auto& s : reader.streams(run))
    if (s.samples > 0) out.push_back(s.stream);
  std::sort(out.begin(), out.end());
  return out;
}

std::string stream_unit_serial(const std::string& db_path, std::int64_t run, int stream) {
  for (const auto& u : storage::UnitStore(db_path).units_of_run(run))
    if (u.stream == stream && !u.serial.empty()) return u.serial;
  const storage::SampleReader reader(db_path);
  if (const auto info = reader.stream(run, stream)) return info->layout.unit_name;
  return "";
}

}  // namespace fogrig::procedures
