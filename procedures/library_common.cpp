// The library's plan builder and the noise procedure.
#include <cmath>
#include <sstream>

#include "procedures/library.hpp"

namespace fogrig::procedures::library {

using nlohmann::json;

namespace {
double wrap180(double d) {
  d = std::fmod(d, 360.0);
  if (d > 180.0) d -= 360.0;
  if (d <= -180.0) d += 360.0;
  return d;
}
}  // namespace

Builder::Builder(const RigInfo& rig) : rig_(rig) {}

Step& Builder::add(Step s) {
  s.id = "s" + std::to_string(next_id_++);
  plan_.steps.push_back(std::move(s));
  return plan_.steps.back();
}

json Builder::conditions(json extra) const {
  json c = json::object();
  c["setup"] = setup_.empty() ? "Z" : setup_;
  c["shield"] = shield_;
  if (!part_.empty()) c["part"] = part_;
  for (const auto& [k, v] : extra.items()) c[k] = v;
  return c;
}

void Builder::mount(const std::string& setup) {
  if (setup_ == setup) return;
  mount_force(setup);
}

void Builder::mount_force(const std::string& setup) {
  Step s;
  s.title = "Mount the IMU with " + setup + "_P up";
  s.body = PromptStep{
      .text = "Remount the IMU on the fixture face with " + setup + "_P pointing up, level, then confirm.",
      .choices = {"done"},
      .action = {{"op", "mount"}, {"setup", setup}}};
  add(std::move(s));
  setup_ = setup;
}

void Builder::shield(bool fitted) {
  if (shield_known_ && shield_ == fitted) return;
  Step s;
  s.title = fitted ? "Fit the magnetic shield" : "Remove the magnetic shield";
  s.body = PromptStep{.text = fitted ? "Fit the magnetic shield over the IMU, then confirm."
                                     : "Make sure the magnetic shield is removed, then confirm.",
                      .choices = {"done"},
                      .action = {{"op", "shield"}, {"fitted", fitted}}};
  add(std::move(s));
  shield_known_ = true;
  shield_ = fitted;
}

void Builder::coil(double current_a) {
  if (used_coil_ && coil_a_ == current_a) return;
  add_coil_step(current_a);
}

void Builder::add_coil_step(double current_a) {
  Step s;
  s.title = current_a == 0.0 ? "Coil off" : "Coil current " + json(current_a).dump() + " A";
  s.body = CoilStep{.current_a = current_a};
  s.expected_s = 1.0;
  add(std::move(s));
  used_coil_ = true;
  coil_a_ = current_a;
}

void Builder::table_position(double position_deg, double rate_dps, int axis) {
  Step s;
  s.title = "Table axis " + std::to_string(axis) + " to " + json(position_deg).dump() + "°";
  s.body = TurntableStep{.axis = axis,
                         .mode = MotionMode::position,
                         .position_deg = position_deg,
                         .rate_dps = rate_dps,
                         .wait_settled = true};
  s.expected_s = std::abs(position_deg - position_) / rate_dps + 1.0;
  add(std::move(s));
  position_ = position_deg;
  used_table_ = true;
  rate_dps_.reset();
}

void Builder::table_rate(double rate_dps, int axis) {
  Step s;
  s.title = "Table axis " + std::to_string(axis) + " at " + json(rate_dps).dump() + " °/s";
  s.body = TurntableStep{.axis = axis, .mode = MotionMode::rate, .rate_dps = rate_dps, .wait_settled = true};
  s.expected_s = 1.0;
  add(std::move(s));
  used_table_ = true;
  rate_dps_ = rate_dps;
}

void Builder::table_stop(int axis) {
  Step s;
  s.title = "Stop table axis " + std::to_string(axis);
  s.body = TurntableStep{.axis = axis, .mode = MotionMode::stop, .wait_settled = true};
  s.expected_s = 1.0;
  add(std::move(s));
  used_table_ = true;
  rate_dps_.reset();
}

AcquireStep& Builder::static_samples(const std::string& l, std::int64_t samples, json extra,
                                     const std::string& kind) {
  Step s;
  s.title = "Acquire " + label(l);
  AcquireStep a{.samples = samples,
                .label = label(l),
                .kind = kind,
                .conditions = conditions(std::move(extra)),
                .measure = {"azimuth_deg"}};
  if (used_coil_) a.measure.emplace_back(kMeasureCoilCurrent);
  s.body = std::move(a);
  used_table_ = true;
  return add(std::move(s)).as<AcquireStep>();
}

AcquireStep& Builder::static_segment(const std::string& l, double seconds, json extra,
                                     const std::string& kind) {
  return static_samples(l, static_cast<std::int64_t>(std::llround(seconds * rig_.imu_rate_hz)),
                        std::move(extra), kind);
}

AcquireStep& Builder::turn(const std::string& l, double to_deg, double rate_dps, json extra) {
  Step s;
  s.title = "Turn " + label(l) + ": " + json(position_).dump() + "° → " + json(to_deg).dump() + "° at " +
            json(rate_dps).dump() + " °/s";
  s.body = AcquireStep{.samples = 0,
                       .label = label(l),
                       .kind = "turn",
                       .conditions = conditions(std::move(extra)),
                       .motion = TableMotion{.axis = 1, .position_deg = to_deg, .rate_dps = rate_dps},
                       .measure = {"azimuth_deg", "turn_deg", "rate_dps"}};
  s.expected_s = std::abs(to_deg - position_) / rate_dps + 1.0;
  position_ = to_deg;
  used_table_ = true;
  return add(std::move(s)).as<AcquireStep>();
}

AcquireStep& Builder::rate_segment(const std::string& l, double seconds, json extra) {
  // The commanded rate is the segment's reference: the table's rate read once at the segment's
  // start is a single sample of its rate instability (≈ 5 ppm off on the virtual rig's table),
  // while the commanded rate is what the table holds on average (docs/methods/ground.md §7).
  if (rate_dps_) extra["rate_cmd_dps"] = *rate_dps_;
  AcquireStep& a = static_segment(l, seconds, std::move(extra), "rate");
  a.measure = {"azimuth_deg", "rate_dps"};
  return a;
}

void Builder::wait(double seconds, const std::string& title) {
  Step s;
  s.title = title.empty() ? "Wait " + json(seconds).dump() + " s" : title;
  s.body = WaitStep{.duration_s = seconds};
  add(std::move(s));
}

void Builder::chamber_set(double c, double expected_s) {
  Step s;
  s.title = "Chamber set point " + json(c).dump() + " °C";
  s.body = ChamberStep{.action = ChamberAction::set_point, .set_point_c = c};
  s.expected_s = expected_s;
  add(std::move(s));
  used_chamber_ = true;
}

void Builder::chamber_ramp(double target_c, double rate_c_per_min, double expected_s) {
  Step s;
  s.title = "Chamber ramp to " + json(target_c).dump() + " °C at " + json(rate_c_per_min).dump() + " °C/min";
  s.body = ChamberStep{.action = ChamberAction::ramp, .target_c = target_c, .rate_c_per_min = rate_c_per_min};
  s.expected_s = expected_s;
  add(std::move(s));
  used_chamber_ = true;
}

void Builder::chamber_profile(std::vector<ChamberPhase> phases, const std::string& title) {
  Step s;
  s.title = title;
  s.body = ChamberStep{.action = ChamberAction::profile, .phases = std::move(phases)};
  add(std::move(s));
  used_chamber_ = true;
}

void Builder::wait_temp(double target_c, double band_c, double stable_s, double timeout_s, double expected_s,
                        const std::string& title) {
  Step s;
  char buf[96];
  std::snprintf(buf, sizeof buf, "Wait for the IMU at %.2f ± %.2f °C", target_c, band_c);
  s.title = title.empty() ? std::string(buf) : title;
  s.body = ChamberStep{.action = ChamberAction::wait_temp,
                       .target_c = target_c,
                       .band_c = band_c,
                       .stable_s = stable_s,
                       .source = TempSource::imu,
                       .timeout_s = timeout_s};
  s.expected_s = expected_s;
  add(std::move(s));
  used_chamber_ = true;
}

void Builder::wait_cross(double target_c, bool up, double timeout_s, double expected_s,
                         const std::string& title) {
  Step s;
  s.title = title;
  s.body = ChamberStep{.action = ChamberAction::wait_temp,
                       .target_c = target_c,
                       .source = TempSource::imu,
                       .cross = up ? Crossing::up : Crossing::down,
                       .timeout_s = timeout_s};
  s.expected_s = expected_s;
  add(std::move(s));
  used_chamber_ = true;
}

void Builder::cleanup() {
  const std::size_t first = plan_.steps.size();
  if (used_table_) {
    table_stop();
    table_position(0.0);
  }
  if (used_coil_) add_coil_step(0.0);  // whatever the sequence left it at when it was stopped
  if (used_chamber_) {
    Step t;
    t.title = "Chamber profile off";
    t.body = ChamberStep{.action = ChamberAction::terminate};
    add(std::move(t));
    chamber_set(rig_.ambient_c);
  }
  for (std::size_t i = first; i < plan_.steps.size(); ++i) plan_.steps[i].group = StepGroup::cleanup;
}

double Builder::table_for_azimuth(double psi_deg) const { return wrap180(rig_.zero_azimuth_deg - psi_deg); }

Plan Builder::finish(std::vector<std::string> pipelines) {
  cleanup();
  plan_.pipelines = std::move(pipelines);
  return plan_;
}

std::vector<double> number_list(const json& params, const std::string& name) {
  const std::string text = params.at(name).get<std::string>();
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto b = item.find_first_not_of(" \t"), e = item.find_last_not_of(" \t");
    if (b == std::string::npos) throw PlanError("params." + name, "empty item in '" + text + "'");
    const std::string t = item.substr(b, e - b + 1);
    try {
      std::size_t used = 0;
      const double x = std::stod(t, &used);
      if (used != t.size() || !std::isfinite(x)) throw std::invalid_argument(t);
      out.push_back(x);
    } catch (const std::exception&) {
      throw PlanError("params." + name, "'" + t + "' is not a number");
    }
  }
  if (out.empty()) throw PlanError("params." + name, "needs at least one number");
  return out;
}

std::vector<std::string> setup_list(const json& params, const std::string& name) {
  const std::string text = params.at(name).get<std::string>();
  std::vector<std::string> out;
  for (char c : text) {
    if (c != 'Z' && c != 'X' && c != 'Y')
      throw PlanError("params." + name, "must be a sequence of setups Z, X, Y (got '" + text + "')");
    out.emplace_back(1, c);
  }
  if (out.empty()) throw PlanError("params." + name, "needs at least one setup");
  return out;
}

void append_noise(Builder& b, double seconds, double azimuth_deg) {
  b.mount("Z");
  b.table_position(b.table_for_azimuth(azimuth_deg));
  b.static_segment("static", seconds);
}

ProcedureSpec noise() {
  ProcedureSpec s;
  s.name = "noise";
  s.title = "Noise (Allan deviation)";
  s.description =
      "Static acquisition on a level base in one segment; on completion the noise pipeline "
      "computes the Allan deviation, PSD and the IEEE-952 coefficients Q, N, B, K, R per gyro. "
      "Needs no turntable: the azimuth is the recorded condition.";
  s.params = {
      {"duration_s", "number", "s", "length of the static acquisition", 3600.0, 1.0, 360000.0, {}},
      {"azimuth_deg",
       "number",
       "deg",
       "azimuth of X_P during the acquisition (recorded condition)",
       0.0,
       -360.0,
       360.0,
       {}},
  };
  s.expand = [](const json& p, const RigInfo& rig) {
    // No table: one explicit acquisition with the stated azimuth (runs on any rig).
    Plan plan;
    Step acq;
    acq.id = "s1";
    acq.group = StepGroup::main;
    acq.title = "Static acquisition";
    acq.body = AcquireStep{
        .samples =
            static_cast<std::int64_t>(std::llround(p.at("duration_s").get<double>() * rig.imu_rate_hz)),
        .label = "static",
        .kind = "static",
        .conditions = {{"setup", "Z"}, {"azimuth_deg", p.at("azimuth_deg")}, {"shield", false}}};
    plan.steps.push_back(acq);
    plan.pipelines = {"noise"};
    return plan;
  };
  return s;
}

}  // namespace fogrig::procedures::library
