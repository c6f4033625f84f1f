// The daemon's seam to the Helmholtz coil's current source (the magnetic test's applied field).
// Implementations: ScpiCoilSupply (SCPI over TCP, docs/protocols/coil.md, rig/coil_scpi.hpp);
// tests may fake it.
//
// Units: amperes (signed: the source is bipolar). The coil's constant (µT/A) and the direction of
// its axis in the lab are the rig's configuration, not the source's (daemon config `coil`).
// Errors: every call that talks to the device may throw the typed errors of rig/rig_error.hpp:
//   DeviceError   — the source refused the command (an SCPI error: a current beyond its limit);
//                   nothing changed on the device.
//   DeviceTimeout — no reply within the request timeout.
//   DeviceLost    — no connection; the next call tries to reconnect.
// status_json() never talks to the device (GET /api/v1/rig must not block on it): it reports the
// last values read and the link's health. Implementations are thread-safe.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace fogrig::rig {

class CoilSupply {
 public:
  virtual ~CoilSupply() = default;

  virtual std::string identify() = 0;        // *IDN?
  virtual void set_current_a(double a) = 0;  // the set point (executed when this returns)
  virtual double set_point_a() = 0;          // CURR?
  virtual double max_current_a() = 0;        // the source's limit (CURR? MAX)
  virtual void set_output(bool on) = 0;      // the output relay
  virtual bool output() = 0;                 // OUTP?
  virtual double measured_current_a() = 0;   // MEAS:CURR?: the current in the coil

  // {"device":"coil", "endpoint", "id", "link": {connected, requests, timeouts, losses, opens,
  //  last_error}, "last_device_error", "set_point_a", "measured_a", "output"} — no I/O.
  virtual nlohmann::json status_json() const = 0;
};

}  // namespace fogrig::rig
