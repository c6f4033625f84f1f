// The virtual rig as one object: the config, the World, and around it the device emulators —
// the IMU on a pty, the ACUTROL-style turntable controller (TCP), the Watlow chamber (Modbus
// TCP), the Helmholtz coil's current source (SCPI, TCP) — and the sim's control endpoint
// (docs/protocols/control.md). `fogrig sim` and `fogrig demo` use it; the daemon never does (it only sees the
// endpoints).
//
// One sim clock: the IMU sample counter (World::samples(), t = n·T0). Before each IMU sample
// the world's pre-sample hook advances the turntable and chamber models to t_n and sets
//   R_L_P       = R_L_T(table angles, with the table's own errors) · R_T_P(fixture face)
//   omega_rel_P = R_T_Pᵀ · ω_T                      (the table rate seen in P)
//   T, dT/dt    = the chamber model's IMU temperature and its rate
// coil_field_L = the coil's field at its current, and the shield state (control "shield")
// divides the dipole and coil fields. The emulators also advance
// their models to the sim clock before each command, so the table and chamber run on sim time:
// at --speed max a 10 h thermal test takes as long as the reader needs for its samples. (At max
// speed with nobody reading the IMU the clock stands still — and so do table and chamber.)
//
// Several units (sim config `units`, docs/sim-config.md "Several units"): every unit has its own
// World (errors, noise, seed), ImuEmulator and pty, on one clock (sim/unit_clock.hpp): the first
// unit's World is the sim clock and steps the table and chamber; the others emit the sample of
// the same index with the same attitude, rate, temperature and field. imu()/world() are the
// first unit; unit(k) any. Control ops on the IMU take an optional "unit" (1-based index or
// serial; omitted: every unit).
//
// Lifetime: construction opens the ptys, binds every port (config ports; 0 or
// VirtualRigOptions::free_ports = a free one) and serves the turntable, chamber and control
// endpoints at once, at sim time 0 — endpoints() is valid and connectable right after it.
// start(speed) starts the IMU stream, i.e. the clock. stop() (also the destructor) ends it all.
// Threads: start/stop from one owner thread; everything else from any thread.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "sim/chamber_emulator.hpp"
#include "sim/coil_emulator.hpp"
#include "sim/control_server.hpp"
#include "sim/fixture.hpp"
#include "sim/imu_emulator.hpp"
#include "sim/sim_config.hpp"
#include "sim/speed.hpp"
#include "sim/turntable_emulator.hpp"
#include "sim/unit_clock.hpp"
#include "sim/world.hpp"

namespace fogrig::sim {

struct VirtualRigOptions {
  std::string record_path;  // IMU byte capture ("" = none), see ImuEmulatorOptions
  // Every TCP endpoint on a free port, whatever the config says (tests, and several rigs on
  // one machine). endpoints() tells the ports.
  bool free_ports = false;
  // The turntable's motion options (profile, follower, settle band) — TurntableModelOptions.
  TurntableModelOptions turntable;
};

class VirtualRig {
 public:
  explicit VirtualRig(SimConfig config, VirtualRigOptions options = {});
  ~VirtualRig();
  VirtualRig(const VirtualRig&) = delete;
  VirtualRig& operator=(const VirtualRig&) = delete;

  void start(Speed speed);
  void stop();
  // The IMU's pace — the sim clock's — from now on (see ImuEmulator::set_speed).
  void set_speed(Speed speed);

  // {"imu": {"device": "/dev/pts/N", "baud": 921600},
  //  "turntable": {"host": "127.0.0.1", "port": P},
  //  "turntable_serial": {"device": "/dev/pts/M", "baud": 115200},  (the same controller on a pty)
  //  "chamber": {"host": "127.0.0.1", "port": P},
  //  "coil": {"host": "127.0.0.1", "port": P},
  //  "control": {"host": "127.0.0.1", "port": P},
  //  "units": [{"device", "baud", "serial", "type", "rate_hz"}, …]} (every unit, the first = "imu")
  //  — the first stdout line of `fogrig sim`.
  nlohmann::json endpoints() const;

  // A control request executed in process, exactly as the control endpoint does it (without the
  // "ok" key). Throws ControlError for a bad request (message names the op and field).
  nlohmann::json control(const nlohmann::json& request);
  // {"op":"state"}'s reply: setup, shield, table, chamber, imu, cables, faults.
  nlohmann::json state() const;

  // The sim clock: world samples produced so far.
  std::int64_t samples_emitted() const { return world_.samples(); }
  double sim_time_s() const { return world_.time_s(); }

  const SimConfig& config() const { return world_.config(); }
  // The resolved config: the truth stored with each simulated run.
  nlohmann::json truth() const { return to_json(world_.config()); }
  World& world() { return world_; }
  const World& world() const { return world_; }
  ImuEmulator& imu() { return *imu_; }
  const ImuEmulator& imu() const { return *imu_; }
  // Units on the fixture (1 + sim config units); unit 0 is imu().
  std::size_t unit_count() const { return 1 + followers_.size(); }
  ImuEmulator& unit(std::size_t k) { return k == 0 ? *imu_ : *followers_.at(k - 1); }
  const ImuEmulator& unit(std::size_t k) const { return k == 0 ? *imu_ : *followers_.at(k - 1); }
  const World& unit_world(std::size_t k) const { return k == 0 ? world_ : *follower_worlds_.at(k - 1); }
  TurntableEmulator& turntable() { return *turntable_; }
  ChamberEmulator& chamber() { return *chamber_; }
  CoilEmulator& coil() { return *coil_; }
  ControlServer& control_server() { return *control_; }

  FixtureSetup setup() const { return static_cast<FixtureSetup>(setup_.load()); }
  // The fixture face in use: P in the table-plate frame T.
  core::Mat3 R_T_P() const { return faces_[static_cast<std::size_t>(setup_.load())]; }

 private:
  void pre_sample(double t_s, WorldState& state);
  void apply_chamber_link();
  nlohmann::json op_mount(const nlohmann::json& r);
  nlohmann::json op_shield(const nlohmann::json& r);
  nlohmann::json op_cable(const nlohmann::json& r);
  nlohmann::json op_power_cycle(const nlohmann::json& r);
  nlohmann::json op_interlock(const nlohmann::json& r);
  nlohmann::json op_fault(const nlohmann::json& r);
  nlohmann::json op_imu_fault(const nlohmann::json& r, const std::string& kind, const std::string& what);
  // The units an IMU op names ("unit": 1-based index or serial), or all of them.
  std::vector<std::size_t> target_units(const nlohmann::json& r, const std::string& what) const;
  nlohmann::json unit_state(std::size_t k) const;

  World world_;
  std::array<core::Mat3, 3> faces_;
  std::atomic<int> setup_{0};
  std::unique_ptr<boost::asio::io_context> io_;
  std::thread io_thread_;
  std::unique_ptr<UnitClock> clock_;  // with several units
  std::vector<std::unique_ptr<World>> follower_worlds_;
  std::unique_ptr<ImuEmulator> imu_;
  std::vector<std::unique_ptr<ImuEmulator>> followers_;
  std::unique_ptr<TurntableEmulator> turntable_;
  std::string turntable_serial_;  // slave path of the turntable's serial pty
  std::unique_ptr<ChamberEmulator> chamber_;
  std::unique_ptr<CoilEmulator> coil_;
  std::unique_ptr<ControlServer> control_;
  // Chamber link: the cable and the injected fault combine into the emulator's comm fault.
  mutable std::mutex chamber_link_mu_;
  bool chamber_cable_ = true;
  ChamberCommFault chamber_fault_ = ChamberCommFault::none;
  std::atomic<bool> stopped_{false};
};

}  // namespace fogrig::sim
