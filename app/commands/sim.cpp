// fogrig sim [--sim-config FILE] [--speed max|<factor>] [--record FILE] [--free-ports]
//
// Runs the whole virtual rig alone (sim::VirtualRig: IMU pty, turntable, chamber and control
// endpoints on one sim clock). Its first stdout line is one JSON object with the endpoints,
// e.g. {"chamber":{"host":"127.0.0.1","port":1502},"control":{"host":"127.0.0.1","port":9890},
// "imu":{"baud":921600,"device":"/dev/pts/7"},"turntable":{"host":"127.0.0.1","port":9888},
// "survey":{"zero_azimuth_deg":…,"site":{…}}} (survey: what a daemon config takes, with the
// modelled survey error, never the truth);
// stdout is flushed after it and nothing else is printed there. It then runs until
// SIGINT/SIGTERM and exits 0, with a one-line summary on stderr. A bad sim config (or speed)
// prints the problem naming the key and exits 2; a port in use, naming the address.
#include <pthread.h>

#include <csignal>
#include <cstdio>
#include <iostream>
#include <memory>

#include "app/commands/registry.hpp"
#include "sim/virtual_rig.hpp"

namespace fogrig::app {
namespace {

struct SimOptions {
  std::string sim_config;
  std::string speed = "1";
  std::string record;
  bool free_ports = false;
};

int run_sim(const SimOptions& o) {
  sim::Speed speed;
  sim::SimConfig config;
  try {
    speed = sim::parse_speed(o.speed);
    config = o.sim_config.empty() ? sim::SimConfig::defaults() : sim::load_sim_config_file(o.sim_config);
  } catch (const sim::SimConfigError& e) {
    throw CommandError(std::string("bad --sim-config: ") + e.what());
  } catch (const std::invalid_argument& e) {
    throw CommandError(std::string("bad --speed: ") + e.what());
  }
  // Block the signals before any thread starts, so only sigwait below sees them.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  sim::VirtualRigOptions options;
  options.record_path = o.record;
  options.free_ports = o.free_ports;
  std::unique_ptr<sim::VirtualRig> rig_ptr;
  try {
    rig_ptr = std::make_unique<sim::VirtualRig>(std::move(config), std::move(options));
  } catch (const std::runtime_error& e) {  // a port in use, a pty that cannot be opened
    throw CommandError(std::string("cannot start the virtual rig: ") + e.what());
  }
  sim::VirtualRig& rig = *rig_ptr;
  rig.start(speed);
  // The first stdout line, flushed, in one write (the rig's threads may log to stdout already).
  // With the endpoints, what the rig's survey gives a daemon config (never the truth): ψ0 with
  // the survey error the sim config models (turntable.survey_error_arcsec) and the site.
  nlohmann::json line = rig.endpoints();
  line["survey"] = {{"zero_azimuth_deg", rig.world().config().surveyed_zero_azimuth_deg()},
                    {"site",
                     {{"lat_deg", rig.world().config().site.lat_deg},
                      {"lon_deg", rig.world().config().site.lon_deg},
                      {"height_m", rig.world().config().site.height_m}}}};
  const std::string endpoints = line.dump() + "\n";
  std::fwrite(endpoints.data(), 1, endpoints.size(), stdout);
  std::fflush(stdout);

  int sig = 0;
  sigwait(&signals, &sig);
  rig.stop();
  const auto st = rig.imu().stats();
  std::cerr << "fogrig sim: stopped by " << (sig == SIGINT ? "SIGINT" : "SIGTERM") << " after "
            << rig.samples_emitted() << " samples (" << rig.world().time_s()
            << " s sim time); imu frames written " << st.frames_written << ", dropped "
            << st.frames_dropped_no_reader << " (no reader) + " << st.frames_dropped_overrun
            << " (overrun)\n";
  return 0;
}

FOGRIG_COMMAND("sim", "Run the virtual rig alone; prints its endpoints as JSON", [](CLI::App& sub) {
  auto o = std::make_shared<SimOptions>();
  sub.add_option("--sim-config", o->sim_config, "Simulation config (JSON, docs/sim-config.md)");
  sub.add_option("--speed", o->speed, "max, or sim seconds per wall second (1 = real time)")
      ->capture_default_str();
  sub.add_option("--record", o->record, "Append every byte the IMU writes to this capture file");
  sub.add_flag("--free-ports", o->free_ports,
               "Turntable, chamber and control endpoints on free ports (whatever the config says)");
  return [o] { return run_sim(*o); };
});

}  // namespace
}  // namespace fogrig::app
