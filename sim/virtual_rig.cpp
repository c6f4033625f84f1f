#include "sim/virtual_rig.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cmath>
#include <set>

#include "core/units.hpp"

namespace fogrig::sim {

using nlohmann::json;

namespace {

constexpr const char* kHost = "127.0.0.1";
constexpr int kTurntableSerialBaud = 115200;  // reported; a pty has no real baud rate
// A person does not remount on a turning table; a settled axis still creeping by less than
// this (the follower's last convergence) is at rest for the purpose.
constexpr double kMountMaxRateDps = 0.01;

// --- request fields ------------------------------------------------------------------------

// The request's keys must be among `allowed` (plus "op").
void only_keys(const json& r, const std::string& what, std::initializer_list<const char*> allowed) {
  for (const auto& [k, v] : r.items()) {
    if (k == "op") continue;
    bool ok = false;
    for (const char* a : allowed) ok = ok || k == a;
    if (!ok) throw ControlError(fmt::format("{}: {}: unknown key", what, k));
  }
}

const json& need(const json& r, const std::string& what, const char* key) {
  const auto it = r.find(key);
  if (it == r.end()) throw ControlError(fmt::format("{}: {}: is required", what, key));
  return *it;
}

std::string need_string(const json& r, const std::string& what, const char* key) {
  const json& v = need(r, what, key);
  if (!v.is_string())
    throw ControlError(fmt::format("{}: {}: must be a string, got {}", what, key, v.dump()));
  return v.get<std::string>();
}

bool need_bool(const json& r, const std::string& what, const char* key) {
  const json& v = need(r, what, key);
  if (!v.is_boolean())
    throw ControlError(fmt::format("{}: {}: must be true or false, got {}", what, key, v.dump()));
  return v.get<bool>();
}

int need_int(const json& r, const std::string& what, const char* key) {
  const json& v = need(r, what, key);
  if (!v.is_number_integer())
    throw ControlError(fmt::format("{}: {}: must be an integer, got {}", what, key, v.dump()));
  return v.get<int>();
}

double number_or(const json& r, const std::string& what, const char* key, double fallback, double lo,
                 double hi) {
  const auto it = r.find(key);
  if (it == r.end()) return fallback;
  if (!it->is_number())
    throw ControlError(fmt::format("{}: {}: must be a number, got {}", what, key, it->dump()));
  const double v = it->get<double>();
  if (!(v >= lo && v <= hi))
    throw ControlError(fmt::format("{}: {}: {} is out of range [{}, {}]", what, key, v, lo, hi));
  return v;
}

enum class Device { imu, turntable, chamber };

Device need_device(const json& r, const std::string& what) {
  const std::string d = need_string(r, what, "device");
  if (d == "imu") return Device::imu;
  if (d == "turntable") return Device::turntable;
  if (d == "chamber") return Device::chamber;
  throw ControlError(
      fmt::format("{}: device: \"{}\" is not one of \"imu\", \"turntable\", \"chamber\"", what, d));
}

const char* name(Device d) {
  switch (d) {
    case Device::imu:
      return "imu";
    case Device::turntable:
      return "turntable";
    case Device::chamber:
      return "chamber";
  }
  return "?";
}

// --- state words ---------------------------------------------------------------------------

const char* mode_name(AxisMode m) {
  switch (m) {
    case AxisMode::position:
      return "position";
    case AxisMode::rate:
      return "rate";
    default:
      return "off";
  }
}
const char* interlock_name(InterlockState s) {
  switch (s) {
    case InterlockState::closed:
      return "closed";
    case InterlockState::open:
      return "open";
    default:
      return "fault";
  }
}
const char* axis_state_name(AxisState s) {
  switch (s) {
    case AxisState::moving:
      return "moving";
    case AxisState::settled:
      return "settled";
    default:
      return "fault";
  }
}
const char* profile_name(ChamberProfileState s) {
  switch (s) {
    case ChamberProfileState::running:
      return "running";
    case ChamberProfileState::holding:
      return "holding";
    default:
      return "idle";
  }
}
const char* comm_fault_name(ChamberCommFault f) {
  switch (f) {
    case ChamberCommFault::no_reply:
      return "no_reply";
    case ChamberCommFault::disconnect:
      return "comm_loss";
    default:
      return "none";
  }
}

SimConfig with_free_ports(SimConfig c, bool free_ports) {
  if (free_ports) {
    c.turntable.port = 0;
    c.chamber.port = 0;
    c.control.port = 0;
  }
  return c;
}

}  // namespace

VirtualRig::VirtualRig(SimConfig config, VirtualRigOptions options)
    : world_(with_free_ports(std::move(config), options.free_ports)) {
  const double psi0 = units::deg_to_rad(world_.config().turntable.zero_azimuth_deg);
  faces_ = {sim::R_T_P(FixtureSetup::z_up, psi0), sim::R_T_P(FixtureSetup::x_up, psi0),
            sim::R_T_P(FixtureSetup::y_up, psi0)};
  const SimConfig& c = world_.config();
  auto clock = [this] { return world_.time_s(); };

  io_ = std::make_unique<boost::asio::io_context>();
  turntable_ = std::make_unique<TurntableEmulator>(*io_, c.turntable, c.seed, clock, options.turntable);
  turntable_->start(kHost);
  turntable_serial_ = turntable_->serve_pty();  // the same controller on its serial port
  ChamberModelParams chamber = ChamberModelParams::from_config(c.chamber);
  chamber.imu_starts_warm = true;  // the unit has been powered in the closed chamber
  try {
    chamber_ = std::make_unique<ChamberEmulator>(chamber, c.chamber.port, clock);
    control_ =
        std::make_unique<ControlServer>(kHost, c.control.port, [this](const json& r) { return control(r); });
  } catch (...) {
    io_->stop();  // the turntable's stop() need not wait for a loop that never ran
    throw;
  }
  io_thread_ = std::thread([this] {
    auto work = boost::asio::make_work_guard(*io_);
    io_->run();
  });

  // The world's state at t = 0, then per sample from the table and chamber models.
  WorldState s = world_.state();
  pre_sample(0.0, s);
  world_.set_state(s);
  const std::size_t followers = c.units.size();
  if (followers > 0) clock_ = std::make_unique<UnitClock>(followers);
  world_.set_pre_sample_hook([this](std::int64_t n, double t_s, WorldState& st) {
    pre_sample(t_s, st);
    if (clock_) clock_->publish(n, st);  // the other units' sample n sees this state
  });

  ImuEmulatorOptions imu;
  imu.record_path = std::move(options.record_path);
  imu.clock = clock_.get();
  imu_ = std::make_unique<ImuEmulator>(world_, std::move(imu));
  for (std::size_t k = 1; k <= followers; ++k) {
    auto w = std::make_unique<World>(c.unit_config(k));
    w->set_state(s);
    w->set_pre_sample_hook(
        [clock = clock_.get()](std::int64_t n, double, WorldState& st) { st = clock->state(n); });
    ImuEmulatorOptions fo;
    fo.clock = clock_.get();
    fo.follower = static_cast<int>(k - 1);
    followers_.push_back(std::make_unique<ImuEmulator>(*w, std::move(fo)));
    follower_worlds_.push_back(std::move(w));
  }
}

VirtualRig::~VirtualRig() { stop(); }

void VirtualRig::start(Speed speed) {
  for (auto& f : followers_) f->start(speed);
  imu_->start(speed);
}

void VirtualRig::set_speed(Speed speed) {
  imu_->set_speed(speed);
  for (auto& f : followers_) f->set_speed(speed);
}

void VirtualRig::stop() {
  if (stopped_.exchange(true)) return;
  if (imu_) imu_->stop();  // the clock stops: no more pre-sample calls
  for (auto& f : followers_) f->stop();
  if (control_) control_->stop();
  if (turntable_) turntable_->stop();
  io_->stop();
  if (io_thread_.joinable()) io_thread_.join();
  chamber_.reset();  // its server thread ends
}

void VirtualRig::pre_sample(double t_s, WorldState& s) {
  const TurntableTruth table = turntable_->advance_to(t_s);
  const ChamberThermalState thermal = chamber_->advance_to(t_s);
  const core::Mat3& face = faces_[static_cast<std::size_t>(setup_.load(std::memory_order_relaxed))];
  s.R_L_P = table.R_L_T * face;
  s.omega_rel_P = face.transpose() * table.omega_T;
  s.temp_c = thermal.imu_temp_c;
  s.temp_rate_c_per_s = thermal.imu_temp_rate_c_per_s;
}

json VirtualRig::endpoints() const {
  json units = json::array();
  for (std::size_t k = 0; k < unit_count(); ++k) {
    const ImuConfig& u = unit(k).config().imu;
    units.push_back({{"device", unit(k).device()},
                     {"baud", unit(k).baud()},
                     {"serial", u.serial},
                     {"type", u.type},
                     {"rate_hz", u.rate_hz}});
  }
  return json{{"imu", {{"device", imu_->device()}, {"baud", imu_->baud()}}},
              {"units", units},
              {"turntable", {{"host", kHost}, {"port", turntable_->port()}}},
              {"turntable_serial", {{"device", turntable_serial_}, {"baud", kTurntableSerialBaud}}},
              {"chamber", {{"host", kHost}, {"port", chamber_->port()}}},
              {"control", {{"host", kHost}, {"port", control_->port()}}}};
}

void VirtualRig::apply_chamber_link() {
  std::lock_guard lock(chamber_link_mu_);
  chamber_->set_comm_fault(chamber_cable_ ? chamber_fault_ : ChamberCommFault::disconnect);
}

json VirtualRig::control(const json& r) {
  if (stopped_) throw ControlError("the virtual rig is stopped");
  if (!r.is_object()) throw ControlError("request must be a JSON object, e.g. {\"op\":\"state\"}");
  const auto it = r.find("op");
  if (it == r.end())
    throw ControlError("op: is required (mount, shield, cable, power_cycle, interlock, fault, state)");
  if (!it->is_string()) throw ControlError(fmt::format("op: must be a string, got {}", it->dump()));
  const std::string op = it->get<std::string>();
  if (op == "mount") return op_mount(r);
  if (op == "shield") return op_shield(r);
  if (op == "cable") return op_cable(r);
  if (op == "power_cycle") return op_power_cycle(r);
  if (op == "interlock") return op_interlock(r);
  if (op == "fault") return op_fault(r);
  if (op == "state") {
    only_keys(r, "state", {});
    return state();
  }
  throw ControlError(
      fmt::format("op: \"{}\" is not one of mount, shield, cable, power_cycle, interlock, fault, state", op));
}

json VirtualRig::op_mount(const json& r) {
  only_keys(r, "mount", {"setup"});
  const std::string s = need_string(r, "mount", "setup");
  const auto setup = parse_fixture_setup(s);
  if (!setup) throw ControlError(fmt::format("mount: setup: \"{}\" is not one of \"Z\", \"X\", \"Y\"", s));
  const TurntableTruth t = turntable_->truth();
  for (std::size_t i = 0; i < t.rate_dps.size(); ++i)
    if (std::abs(t.rate_dps[i]) > kMountMaxRateDps)
      throw ControlError(
          fmt::format("mount: the table is moving (axis {} at {:.6g} deg/s): stop it before remounting",
                      i + 1, t.rate_dps[i]));
  setup_.store(static_cast<int>(*setup));
  return {{"setup", to_string(*setup)}};
}

json VirtualRig::op_shield(const json& r) {
  only_keys(r, "shield", {"fitted"});
  const bool fitted = need_bool(r, "shield", "fitted");
  world_.set_shielded(fitted);
  return {{"shield", fitted}};
}

json VirtualRig::op_cable(const json& r) {
  only_keys(r, "cable", {"device", "connected", "unit_index", "unit_serial"});
  const Device d = need_device(r, "cable");
  const bool connected = need_bool(r, "cable", "connected");
  if (d != Device::imu && (r.contains("unit_index") || r.contains("unit_serial")))
    throw ControlError("cable: unit_index, unit_serial: only with device \"imu\"");
  switch (d) {
    case Device::imu:
      for (const std::size_t k : target_units(r, "cable")) unit(k).set_cable_connected(connected);
      break;
    case Device::turntable:
      turntable_->set_cable_connected(connected);
      break;
    case Device::chamber: {
      {
        std::lock_guard lock(chamber_link_mu_);
        chamber_cable_ = connected;
      }
      apply_chamber_link();
      break;
    }
  }
  return {{"device", name(d)}, {"connected", connected}};
}

json VirtualRig::op_power_cycle(const json& r) {
  only_keys(r, "power_cycle", {"device", "unit_index", "unit_serial"});
  const Device d = need_device(r, "power_cycle");
  if (d != Device::imu && (r.contains("unit_index") || r.contains("unit_serial")))
    throw ControlError("power_cycle: unit_index, unit_serial: only with device \"imu\"");
  switch (d) {
    case Device::imu:
      for (const std::size_t k : target_units(r, "power_cycle")) unit(k).power_cycle();
      break;
    case Device::turntable:
      turntable_->power_cycle();
      break;
    case Device::chamber:
      chamber_->with_model([](ChamberModel& m) { m.terminate(); });
      chamber_->drop_connections();
      break;
  }
  return {{"device", name(d)}};
}

json VirtualRig::op_interlock(const json& r) {
  only_keys(r, "interlock", {"axis", "open"});
  const int axis = need_int(r, "interlock", "axis");
  const bool open = need_bool(r, "interlock", "open");
  const int axes = turntable_->with_model([](TurntableModel& m) { return m.axes(); });
  if (axis < 1 || axis > axes)
    throw ControlError(fmt::format("interlock: axis: {} is not an axis of the table (1..{})", axis, axes));
  try {
    turntable_->with_model([&](TurntableModel& m) {
      if (open)
        m.interlock_open(axis);
      else
        m.interlock_close(axis);
    });
  } catch (const TableCommandError& e) {
    throw ControlError(fmt::format("interlock: {}", e.what()));
  }
  return {{"axis", axis}, {"open", open}};
}

json VirtualRig::op_fault(const json& r) {
  const Device d = need_device(r, "fault");
  const std::string kind = need_string(r, "fault", "kind");
  const std::string what = fmt::format("fault {} {}", name(d), kind);
  json reply = {{"device", name(d)}, {"kind", kind}};
  if (d == Device::turntable) {
    if (kind == "axis_fault") {
      only_keys(r, what, {"device", "kind", "axis", "code", "after_s"});
      const int axis = need_int(r, what, "axis");
      const int axes = turntable_->with_model([](TurntableModel& m) { return m.axes(); });
      if (axis < 1 || axis > axes)
        throw ControlError(fmt::format("{}: axis: {} is not an axis of the table (1..{})", what, axis, axes));
      int code = 99;
      if (r.contains("code")) code = need_int(r, what, "code");
      if (code < 1 || code > 9999)
        throw ControlError(fmt::format("{}: code: {} is out of range [1, 9999]", what, code));
      if (r.contains("after_s")) {
        const double after = number_or(r, what, "after_s", 0.0, 0.0, 1e6);
        turntable_->arm_fault(axis, code, after);
        reply["after_s"] = after;
      } else {
        turntable_->fault_axis(axis, code);
      }
      reply["axis"] = axis;
      reply["code"] = code;
    } else if (kind == "slow_replies") {
      only_keys(r, what, {"device", "kind", "delay_s"});
      need(r, what, "delay_s");
      const double delay = number_or(r, what, "delay_s", 0.0, 0.0, 60.0);
      turntable_->set_reply_delay(delay);
      reply["delay_s"] = delay;
    } else if (kind == "drop_connections") {
      only_keys(r, what, {"device", "kind"});
      turntable_->drop_connections();
    } else if (kind == "clear") {
      only_keys(r, what, {"device", "kind"});
      turntable_->set_reply_delay(0.0);
      turntable_->disarm_faults();
    } else {
      throw ControlError(fmt::format(
          "fault: kind: \"{}\" is not a turntable fault (axis_fault, slow_replies, drop_connections, clear)",
          kind));
    }
  } else if (d == Device::chamber) {
    only_keys(r, what, {"device", "kind", "delay_s"});
    if (kind != "slow_replies" && r.contains("delay_s"))
      throw ControlError(fmt::format("{}: delay_s: unknown key", what));
    if (kind == "comm_loss" || kind == "no_reply" || kind == "clear") {
      {
        std::lock_guard lock(chamber_link_mu_);
        chamber_fault_ = kind == "comm_loss"  ? ChamberCommFault::disconnect
                         : kind == "no_reply" ? ChamberCommFault::no_reply
                                              : ChamberCommFault::none;
      }
      if (kind == "clear") chamber_->set_reply_delay_s(0.0);
      apply_chamber_link();
    } else if (kind == "slow_replies") {
      need(r, what, "delay_s");
      const double delay = number_or(r, what, "delay_s", 0.0, 0.0, 60.0);
      chamber_->set_reply_delay_s(delay);
      reply["delay_s"] = delay;
    } else {
      throw ControlError(fmt::format(
          "fault: kind: \"{}\" is not a chamber fault (comm_loss, no_reply, slow_replies, clear)", kind));
    }
  } else {
    // The IMU's built-in test result (docs/protocols/imu.md): what its next BIT replies report.
    const std::vector<std::size_t> targets = target_units(r, what);
    const SimConfig& uc = unit(targets.front()).config();
    const bool lv = uc.imu.launch_vehicle();
    const int sensors = lv ? 6 : 4;
    if (kind == "bit_failure") {
      only_keys(r, what, {"device", "kind", "sensors", "unit", "unit_index", "unit_serial"});
      std::uint16_t failed = 0;
      json list = json::array();
      if (r.contains("sensors")) {
        if (!r.at("sensors").is_array())
          throw ControlError(fmt::format("{}: sensors: must be an array of sensor numbers", what));
        for (const auto& v : r.at("sensors")) {
          if (!v.is_number_integer() || v.get<int>() < 1 || v.get<int>() > sensors)
            throw ControlError(fmt::format("{}: sensors: {} is not a sensor of the {} unit (1..{})", what,
                                           v.dump(), uc.imu.unit, sensors));
          failed = static_cast<std::uint16_t>(failed | (1u << (v.get<int>() - 1)));
          list.push_back(v);
        }
      }
      const bool unit = r.contains("unit") && need_bool(r, what, "unit");
      if (unit) failed = static_cast<std::uint16_t>(failed | daq::kBitUnitFailure);
      if (failed == 0)
        throw ControlError(fmt::format("{}: give sensors (1..{}) or unit: true", what, sensors));
      for (const std::size_t k : targets) this->unit(k).set_bit_failures(failed);
      reply["sensors"] = list;
      reply["unit"] = unit;
    } else if (kind == "line_noise") {
      // Bit errors and dropped bytes on the serial line (the bytes the unit writes).
      only_keys(r, what, {"device", "kind", "ber", "drop_byte_rate", "unit_index", "unit_serial"});
      if (!r.contains("ber") && !r.contains("drop_byte_rate"))
        throw ControlError(fmt::format("{}: give ber and/or drop_byte_rate (0..0.5)", what));
      LineNoiseConfig noise;
      noise.ber = number_or(r, what, "ber", 0.0, 0.0, 0.5);
      noise.drop_byte_rate = number_or(r, what, "drop_byte_rate", 0.0, 0.0, 0.5);
      for (const std::size_t k : targets) unit(k).set_line_noise(noise);
      reply["ber"] = noise.ber;
      reply["drop_byte_rate"] = noise.drop_byte_rate;
    } else if (kind == "clear") {
      only_keys(r, what, {"device", "kind", "unit_index", "unit_serial"});
      for (const std::size_t k : targets) {
        unit(k).set_bit_failures(0);
        unit(k).set_line_noise({});
      }
    } else {
      throw ControlError(
          fmt::format("fault: kind: \"{}\" is not an imu fault (bit_failure, line_noise, clear)", kind));
    }
  }
  return reply;
}

json VirtualRig::state() const {
  if (stopped_) throw ControlError("the virtual rig is stopped");
  const WorldState ws = world_.state();
  const SimConfig& c = world_.config();

  json axes = json::array();
  const TurntableTruth truth = turntable_->truth();
  turntable_->with_model([&](TurntableModel& m) {
    for (int a = 1; a <= m.axes(); ++a) {
      const AxisStatus st = m.status(a);
      axes.push_back({{"axis", a},
                      {"position_deg", m.true_position_deg(a)},
                      {"rate_dps", m.true_rate_dps(a)},
                      {"mode", mode_name(m.mode(a))},
                      {"interlock", interlock_name(m.interlock(a))},
                      {"state", axis_state_name(st.state)},
                      {"fault_code", st.code}});
    }
  });
  json chamber;
  chamber_->with_model([&](ChamberModel& m) {
    chamber = {{"air_c", m.air_c()},
               {"set_point_c", m.set_point_c()},
               {"imu_temp_c", m.imu_temp_c()},
               {"heat_pct", m.heat_power_pct()},
               {"cool_pct", m.cool_power_pct()},
               {"profile", profile_name(m.state())}};
  });
  bool chamber_cable = true;
  ChamberCommFault chamber_fault = ChamberCommFault::none;
  {
    std::lock_guard lock(chamber_link_mu_);
    chamber_cable = chamber_cable_;
    chamber_fault = chamber_fault_;
  }
  chamber["comm_fault"] = comm_fault_name(chamber_fault);
  chamber["reply_delay_s"] = chamber_->reply_delay_s();
  chamber["requests"] = chamber_->requests_served();

  const FixtureSetup setup = this->setup();
  const double theta1 = truth.position_deg[0];
  json units = json::array();
  for (std::size_t k = 0; k < unit_count(); ++k) units.push_back(unit_state(k));
  return {{"sim_time_s", world_.time_s()},
          {"samples", world_.samples()},
          {"setup", to_string(setup)},
          {"shield", ws.shielded},
          {"azimuth_deg", fixture_azimuth_deg(theta1, c.turntable.zero_azimuth_deg)},
          {"imu", units[0]},
          {"units", units},
          {"turntable", {{"axes", axes}, {"reply_delay_s", turntable_->reply_delay()}}},
          {"chamber", chamber},
          {"cables",
           {{"imu", imu_->cable_connected()},
            {"turntable", turntable_->cable_connected()},
            {"chamber", chamber_cable}}}};
}

json VirtualRig::unit_state(std::size_t k) const {
  const ImuEmulator& u = unit(k);
  const World& w = unit_world(k);
  const ImuConfig& imu = u.config().imu;
  const WorldState ws = w.state();
  const ImuEmulatorStats st = u.stats();
  const LineNoiseConfig noise = u.line_noise();
  return {{"unit_index", k + 1},
          {"device", u.device()},
          {"serial", imu.serial},
          {"part_number", imu.part_number},
          {"hardware_revision", imu.hardware_revision},
          {"samples", w.samples()},
          {"power_cycles", u.power_cycles()},
          {"turn_on_bias_dph", w.turn_on_bias_dph()},
          {"temp_c", ws.temp_c},
          {"temp_rate_c_per_min", ws.temp_rate_c_per_s * 60.0},
          {"streaming", st.streaming},
          {"output_rate_hz", st.output_rate_hz},
          {"reader_connected", st.reader_connected},
          {"cable", u.cable_connected()},
          {"frames_written", st.frames_written},
          {"frames_dropped", st.frames_dropped_no_reader + st.frames_dropped_overrun},
          {"line_noise",
           {{"ber", noise.ber},
            {"drop_byte_rate", noise.drop_byte_rate},
            {"bits_flipped", st.line_bits_flipped},
            {"bytes_dropped", st.line_bytes_dropped},
            {"frames_hit", st.line_frames_hit}}}};
}

std::vector<std::size_t> VirtualRig::target_units(const json& r, const std::string& what) const {
  const bool by_index = r.contains("unit_index"), by_serial = r.contains("unit_serial");
  if (by_index && by_serial)
    throw ControlError(fmt::format("{}: give unit_index or unit_serial, not both", what));
  if (by_index) {
    const int i = need_int(r, what, "unit_index");
    if (i < 1 || static_cast<std::size_t>(i) > unit_count())
      throw ControlError(
          fmt::format("{}: unit_index: {} is not a unit on the fixture (1..{})", what, i, unit_count()));
    return {static_cast<std::size_t>(i - 1)};
  }
  if (by_serial) {
    const std::string serial = need_string(r, what, "unit_serial");
    std::vector<std::string> known;
    for (std::size_t k = 0; k < unit_count(); ++k) {
      if (!serial.empty() && unit(k).config().imu.serial == serial) return {k};
      known.push_back(unit(k).config().imu.serial);
    }
    throw ControlError(fmt::format("{}: unit_serial: no unit '{}' on the fixture (units: {})", what, serial,
                                   fmt::join(known, ", ")));
  }
  std::vector<std::size_t> all(unit_count());
  for (std::size_t k = 0; k < all.size(); ++k) all[k] = k;
  return all;
}

}  // namespace fogrig::sim
