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

// --- state words ---------------------------------------------------------------------------

const char* status_mode_name(AxisMode m) {
  switch (m) {
    case AxisMode::position:
      return "position";
    case AxisMode::rate:
      return "rate";
    default:
      return "off";
  }
}
const char* status_interlock_name(InterlockState s) {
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
    c.coil.port = 0;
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
  coil_ = std::make_unique<CoilEmulator>(*io_, c.coil, clock);
  coil_->start(kHost);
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
  if (coil_) coil_->stop();
  io_->stop();
  if (io_thread_.joinable()) io_thread_.join();
  chamber_.reset();  // its server thread ends
}

void VirtualRig::pre_sample(double t_s, WorldState& s) {
  const TurntableTruth table = turntable_->advance_to(t_s);
  const ChamberThermalState thermal = chamber_->advance_to(t_s);
  s.coil_field_L_tesla = coil_->advance_to(t_s).field_L_tesla;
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
                     {"type", core::name_of(u.unit, kImuTypeNames)},
                     {"rate_hz", u.rate_hz}});
  }
  return json{{"imu", {{"device", imu_->device()}, {"baud", imu_->baud()}}},
              {"units", units},
              {"turntable", {{"host", kHost}, {"port", turntable_->port()}}},
              {"turntable_serial", {{"device", turntable_serial_}, {"baud", kTurntableSerialBaud}}},
              {"chamber", {{"host", kHost}, {"port", chamber_->port()}}},
              {"coil", {{"host", kHost}, {"port", coil_->port()}}},
              {"control", {{"host", kHost}, {"port", control_->port()}}}};
}

void VirtualRig::apply_chamber_link() {
  std::lock_guard lock(chamber_link_mu_);
  chamber_->set_comm_fault(chamber_cable_ ? chamber_fault_ : ChamberCommFault::disconnect);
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
                      {"mode", status_mode_name(m.mode(a))},
                      {"interlock", status_interlock_name(m.interlock(a))},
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
          {"coil", coil_->state()},
          {"cables",
           {{"imu", imu_->cable_connected()},
            {"turntable", turntable_->cable_connected()},
            {"chamber", chamber_cable},
            {"coil", coil_->cable_connected()}}}};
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

}  // namespace fogrig::sim
