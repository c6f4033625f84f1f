// The virtual rig's configuration: the `--sim-config` JSON contract of architecture.md
// ("Simulation config"), documented key by key in docs/sim-config.md.
//
// parse_sim_config() takes the user's JSON, fills every omitted key with its documented
// default and validates types and ranges; an unknown key, a wrong type or a value out of range
// throws SimConfigError whose message starts with the key's path, e.g.
// `imu.gyros[2].bias_dpx: unknown key`. to_json() gives the fully resolved config (every key,
// every default filled in): it is stored with each simulated run as the truth, and parsing it
// again gives the same config (round trip).
//
// Units follow the JSON key suffixes (°/h, ppm, ″, °C, nT); SimConfig keeps those units and the
// world converts to SI where it uses them (gyro_error_model(), misalignment_rad()).
#pragma once

#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/earth.hpp"
#include "core/enum_names.hpp"
#include "core/gyro_model.hpp"
#include "daq/fog_frame.hpp"

namespace fogrig::sim {

class SimConfigError : public std::invalid_argument {
 public:
  SimConfigError(std::string path, const std::string& problem)
      : std::invalid_argument(path.empty() ? problem : path + ": " + problem), path_(std::move(path)) {}
  // The key's path, e.g. "imu.gyros[2].bias_dph" ("" for the document itself).
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// The names of the unit type in the sim config (contracts: the strings never change).
inline constexpr core::EnumName<daq::UnitType> kImuUnitNames[] = {
    {"space", daq::UnitType::space}, {"launch-vehicle", daq::UnitType::launch_vehicle}};
inline constexpr core::EnumName<daq::UnitType> kImuTypeNames[] = {{"space4", daq::UnitType::space},
                                                                  {"lv6", daq::UnitType::launch_vehicle}};

struct SiteConfig {
  double lat_deg = 50.0480;  // geodetic latitude, north positive
  double lon_deg = 36.2833;  // east positive
  double height_m = 150.0;
};

struct MagneticConfig {
  std::string model = "dipole";  // dipole | none
  double pole_lat_deg = 78.5;    // geomagnetic north pole
  double pole_lon_deg = -69.1;
  double b0_nt = 31000.0;            // field magnitude on the magnetic equator
  double shield_attenuation = 30.0;  // the shield divides the field by this (≥ 1)
};

struct GyroConfig {
  // The error model in the config's units (°/h, ppm, ″, °/√h, °/h/√h, °/h/µT); its
  // full_scale_dps mirrors imu.range_dps and is not a key of its own.
  core::GyroErrorModel error;
  double temp_offset_c = 0.0;  // this gyro's temperature minus the IMU temperature
};

struct MisalignmentConfig {
  double d12 = 0, d13 = 0, d21 = 0, d23 = 0, d31 = 0, d32 = 0, d42 = 0, d43 = 0;  // ″
};

// One accelerometer of the launch-vehicle unit: it reads the specific force along its body axis
// (X_P, Y_P, Z_P for a1..a3) plus a bias and white noise.
struct AccelConfig {
  double bias_ug = 0.0;        // µg (1 µg = 9.80665e-6 m/s²)
  double noise_ug_rthz = 0.0;  // white-noise density, µg/√Hz: per-sample σ = density·√rate_hz
};

// Noise on the IMU's serial line (what the emulator writes to the pty): each bit is flipped
// with probability `ber`, each byte dropped with probability `drop_byte_rate`; drawn from the
// sim seed, so the same config corrupts the same bytes. 0/0 = a clean line.
struct LineNoiseConfig {
  double ber = 0.0;
  double drop_byte_rate = 0.0;
  bool active() const { return ber > 0.0 || drop_byte_rate > 0.0; }
};

struct ImuConfig {
  // The unit under test (daq/unit_driver.hpp): space (4 FOG, 200 Hz, FE81FF5A) or
  // launch_vehicle (3 FOG + 3 accelerometers, 800 Hz, FE81FF5B). In JSON the key "unit" names it
  // (kImuUnitNames: "space" | "launch-vehicle") and "type" is the same choice in the storage's
  // names (kImuTypeNames: "space4" | "lv6"); either key selects it, both must agree, and
  // to_json writes both.
  daq::UnitType unit = daq::UnitType::space;
  double rate_hz = 200.0;   // default 800 for the launch-vehicle unit
  int baud = 921600;        // reported in the endpoints; a pty has no real baud rate
  double range_dps = 10.0;  // full scale; |rate| beyond it sets the over-range status bit
  // Convenience switches, applied when parsing (the resolved values show the zeros):
  bool noise = true;            // false: every noise term of every gyro is zero
  bool errors = true;           // false: every deterministic error, thermal model and misalignment is zero
  bool start_streaming = true;  // false: the unit is silent until the host sends =STREAM,1
  std::array<GyroConfig, 4> gyros;  // the launch-vehicle unit uses gyros 1..3 (X_P, Y_P, Z_P)
  MisalignmentConfig misalignment_arcsec;
  std::array<AccelConfig, 3> accels;  // launch-vehicle unit only
  // Built-in test: the sensors (1-based: space gyros 1..4; LV gyros 1..3 then accels 4..6) that
  // fail their BIT, and a unit-level failure; the control endpoint can change both at run time.
  std::vector<int> bit_fail_sensors;
  bool bit_unit_failure = false;
  LineNoiseConfig line_noise;  // the serial line's bit errors and dropped bytes
  // Identity (the answer to `?ID`, daq::IdentityReply): letters, digits and `-._` only. An
  // empty serial is a unit that does not answer `?ID` (older firmware: a command error).
  std::string serial = "SIM-0001";         // 0..12 characters
  std::string part_number = "FOG-S4-200";  // 1..12; default FOG-LV6-800 for the LV unit
  std::string hardware_revision = "A";     // 1..4
  // σ of the turn-on bias (°/h, each gyro): drawn at power-up and at every power cycle, added
  // to bias_dph; 0 = none (the run-to-run bias repeatability of the unit).
  double bias_turn_on_sigma_dph = 0.0;

  bool launch_vehicle() const { return unit == daq::UnitType::launch_vehicle; }
};

// One more unit mounted on the fixture (sim config `units[i]`, docs/sim-config.md "Several units"):
// its own identity, errors, noise and seed; the motion, temperature and field are the fixture's.
struct UnitConfig {
  std::uint64_t seed = 0;  // its random streams (default core::channel_seed(seed, 1000 + i + 1))
  ImuConfig imu;           // `imu` with the entry's keys overriding
};

struct TurntableConfig {
  int axes = 2;
  double zero_azimuth_deg = 0.0;
  // σ of the survey of ψ0 the virtual rig models (surveyed_zero_azimuth_deg), ″.
  double survey_error_arcsec = 10.0;
  double position_noise_arcsec = 1.0;
  double resolution_arcsec = 0.36;
  double rate_stability_ppm = 5.0;
  double wobble_arcsec = 1.0;
  double axis_nonorthogonality_arcsec = 2.0;
  std::array<double, 2> level_error_arcsec{1.5, -1.0};
  double max_rate_dps = 400.0;
  double max_acc_dps2 = 100.0;
  int port = 9888;  // TCP port of the emulated controller; 0 = pick a free one
};

struct ChamberConfig {
  double air_time_constant_s = 300.0;
  double imu_time_constant_s = 900.0;
  double ambient_c = 22.0;  // also the IMU's starting temperature
  double min_c = -40.0;
  double max_c = 85.0;
  int port = 1502;  // Modbus TCP port; 0 = pick a free one
};

// The Helmholtz coil around the turntable and its programmable bipolar current source (SCPI over
// TCP, docs/protocols/coil.md). The coil is fixed in the lab: its field ut_per_a·I points along
// its axis (azimuth from North toward East, elevation above the horizontal) and adds to the Earth
// field at the unit (the shield divides both). The current follows a new set point with the
// coil's time constant L/R; the source reads it back (MEAS:CURR?) to resolution_a.
struct CoilConfig {
  double ut_per_a = 200.0;        // coil constant, µT/A
  double max_current_a = 5.0;     // the source's limit, both polarities
  double azimuth_deg = 0.0;       // the coil's axis in L: azimuth …
  double elevation_deg = 35.26;   // … and elevation (35.26°: the errors of the horizontal and
                                  // vertical parts of a gyro's response balance, ground.md)
  double time_constant_s = 0.05;  // L/R
  double resolution_a = 1e-4;     // of the read-back
  int port = 5025;                // SCPI raw socket; 0 = pick a free one
};

struct ControlConfig {
  int port = 9890;  // the sim's control endpoint; 0 = pick a free one
};

struct SimConfig {
  std::uint64_t seed = 42;
  SiteConfig site;
  MagneticConfig magnetic;
  ImuConfig imu;
  TurntableConfig turntable;
  ChamberConfig chamber;
  CoilConfig coil;
  ControlConfig control;
  // The other units of a batch on the same fixture; the first unit is `imu` (with `seed`). Every
  // unit has imu.rate_hz (one clock) and a serial of its own.
  std::vector<UnitConfig> units;

  // The default config: every key at its documented default.
  static SimConfig defaults();

  core::Site site_si() const;
  // Gyro j (1..4) as the core error model (units as in the config, see core/gyro_model.hpp).
  core::GyroErrorModel gyro_error_model(int gyro) const;
  core::Misalignment misalignment_rad() const;
  // The ψ0 the rig's survey gives (what `fogrig demo` hands the daemon as
  // turntable.zero_azimuth_deg): the true turntable.zero_azimuth_deg plus an error drawn from
  // N(0, turntable.survey_error_arcsec), reproducible from `seed` (its own noise channel).
  double surveyed_zero_azimuth_deg() const;

  // Units on the fixture: 1 + units.size().
  std::size_t unit_count() const { return 1 + units.size(); }
  // Unit k of the batch (0 = imu) as a one-unit config: its imu and seed, everything else (site,
  // field, table, chamber, ports) this config's, no units. k out of range throws std::out_of_range.
  SimConfig unit_config(std::size_t k) const;
};

// Parses and validates a sim config (see the header comment). Throws SimConfigError.
SimConfig parse_sim_config(const nlohmann::json& j);
// Reads a JSON file and parses it; a missing file or bad JSON throws SimConfigError with
// path "" and a message that names the file.
SimConfig load_sim_config_file(const std::string& file);

// The fully resolved config (every key), as parse_sim_config accepts it.
nlohmann::json to_json(const SimConfig& c);

}  // namespace fogrig::sim
