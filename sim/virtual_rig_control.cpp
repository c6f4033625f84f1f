// VirtualRig's control ops (docs/protocols/control.md): the request fields, each op, and the
// units an IMU op names. The rest of the rig is in virtual_rig.cpp.
#include <fmt/format.h>
#include <fmt/ranges.h>

#include <climits>
#include <cmath>

#include "core/json_reader.hpp"
#include "sim/virtual_rig.hpp"

namespace fogrig::sim {

using nlohmann::json;

namespace {

// A person does not remount on a turning table; a settled axis still creeping by less than
// this (the follower's last convergence) is at rest for the purpose.
constexpr double kMountMaxRateDps = 0.01;

// --- request fields ------------------------------------------------------------------------

// The one place core's reader errors become ControlError: "<what>: <key>: <problem>", a wrong
// type showing the value given ("mount: setup: must be a string, got 3").
ControlError control_error(const std::string& what, const core::JsonFieldError& e) {
  const std::string problem = e.kind() == core::JsonFieldError::Kind::wrong_type
                                  ? fmt::format("must be {}, got {}", e.expected(), e.value().dump())
                                  : e.problem();
  return ControlError(fmt::format("{}: {}: {}", what, e.path(), problem));
}

// Runs a reading of the request, its errors as ControlError.
template <class F>
auto reading(const std::string& what, F&& read) {
  try {
    return read();
  } catch (const core::JsonFieldError& e) {
    throw control_error(what, e);
  }
}

// The request's keys must be among `allowed` (plus "op").
void only_keys(const json& r, const std::string& what, std::initializer_list<const char*> allowed) {
  reading(what, [&] {
    core::ObjectReader rd(r, "");
    rd.skip("op");
    for (const char* a : allowed) rd.skip(a);
    rd.finish();
    return 0;
  });
}

const json& need(const json& r, const std::string& what, const char* key) {
  const auto it = r.find(key);
  if (it == r.end()) throw ControlError(fmt::format("{}: {}: is required", what, key));
  return *it;
}

std::string need_string(const json& r, const std::string& what, const char* key) {
  const json& v = need(r, what, key);
  return reading(what, [&] { return core::read_string(v, key); });
}

bool need_bool(const json& r, const std::string& what, const char* key) {
  const json& v = need(r, what, key);
  return reading(what, [&] { return core::read_bool(v, key); });
}

int need_int(const json& r, const std::string& what, const char* key) {
  const json& v = need(r, what, key);
  return reading(what, [&] {
    return static_cast<int>(core::read_integer(v, key, core::IntRange{INT_MIN, INT_MAX}));
  });
}

double number_or(const json& r, const std::string& what, const char* key, double fallback, double lo,
                 double hi) {
  const auto it = r.find(key);
  if (it == r.end()) return fallback;
  return reading(what, [&] { return core::read_number(*it, key, core::Range{lo, hi}); });
}

enum class Device { imu, turntable, chamber, coil };

Device need_device(const json& r, const std::string& what) {
  const std::string d = need_string(r, what, "device");
  if (d == "imu") return Device::imu;
  if (d == "turntable") return Device::turntable;
  if (d == "chamber") return Device::chamber;
  if (d == "coil") return Device::coil;
  throw ControlError(
      fmt::format("{}: device: \"{}\" is not one of \"imu\", \"turntable\", \"chamber\", \"coil\"", what, d));
}

const char* name(Device d) {
  switch (d) {
    case Device::imu:
      return "imu";
    case Device::turntable:
      return "turntable";
    case Device::chamber:
      return "chamber";
    case Device::coil:
      return "coil";
  }
  return "?";
}

}  // namespace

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
    case Device::coil:
      coil_->set_cable_connected(connected);
      break;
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
    case Device::coil:
      coil_->power_cycle();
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
  } else if (d == Device::coil) {
    if (kind == "slow_replies") {
      only_keys(r, what, {"device", "kind", "delay_s"});
      need(r, what, "delay_s");
      const double delay = number_or(r, what, "delay_s", 0.0, 0.0, 60.0);
      coil_->set_reply_delay(delay);
      reply["delay_s"] = delay;
    } else if (kind == "drop_connections") {
      only_keys(r, what, {"device", "kind"});
      coil_->drop_connections();
    } else if (kind == "clear") {
      only_keys(r, what, {"device", "kind"});
      coil_->set_reply_delay(0.0);
    } else {
      throw ControlError(fmt::format(
          "fault: kind: \"{}\" is not a coil fault (slow_replies, drop_connections, clear)", kind));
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
                                           v.dump(), core::name_of(uc.imu.unit, kImuUnitNames), sensors));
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
