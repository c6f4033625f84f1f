// The daemon's knowledge of which unit is on the table (docs/daemon.md "Unit identity").
//
// Every configured unit is asked `?ID` (daq::IdentityReply, docs/protocols/imu.md) at start-up
// and at each run's start. A reply with a serial number is stored (storage::UnitStore: the
// `units` row is upserted) and kept as the unit's identity. At a run's start check_run() asks
// again, waits for fresh replies and checks the request's serials against them:
//   * `unit_serial` (string): the serial of the run's unit (stream 0: the plan's params.unit,
//     else the primary); `unit_serials` ({unit name: serial}): the serials of named units;
//   * a serial that disagrees with the unit's reply → web::BadRequest naming both serials and
//     the field (the wrong unit is on the table);
//   * a unit with no fresh identity (no reply, or an empty serial) and no serial in the request
//     → web::BadRequest naming the unit and the field to give;
//   * an unknown unit name in unit_serials, or a non-string serial → web::BadRequest.
// link_run() then records which unit each stream of the new run recorded (run_units; source
// "reported" or "request").
//
// Threads: on_identity() on each unit's link strand; the rest from any thread (a mutex guards
// the identities; check_run() blocks the caller up to the ask timeout).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "daq/fog_frame.hpp"
#include "storage/unit_store.hpp"

namespace fogrig::app {

class UnitIdentities {
 public:
  struct Unit {
    std::string name;                        // config units[].name
    std::string device;                      // for messages
    std::function<void()> request_identity;  // sends ?ID on the unit's link
    // Valid frames received from the unit so far (its link's decoder); unset = unknown.
    std::function<std::uint64_t()> frames_received;
  };
  struct RunUnit {
    std::size_t unit = 0;  // index in the config order
    int stream = 0;
    std::string serial;
    std::string source;  // "reported" | "request"
  };

  // Opens the unit store on `db_path`. Units in config order, the first the primary.
  UnitIdentities(const std::string& db_path, std::vector<Unit> units);

  // A reply from unit `index` (its link strand): kept, and stored when it carries a serial.
  // Returns the reply as JSON for the log and the live stream (identity_json).
  nlohmann::json on_identity(std::size_t index, const daq::IdentityReply& reply);
  // The last identity of unit `index` (null before a reply), for GET /api/v1/rig.
  nlohmann::json identity_json(std::size_t index) const;

  // Sends ?ID to every unit (no wait).
  void ask_all();
  // Sends ?ID to every unit and waits until each replied or its timeout passed (resending to
  // the silent ones every timeout/3, for a reply lost on a noisy line): `timeout` for a unit
  // that streams frames but never answered ?ID, `known_timeout` (at least `timeout`) for one
  // that has answered — it will answer, and a slow reply (a loaded host, a busy line) must not
  // read as "no identity" — and for one that has sent no frame yet (its link is still opening:
  // its silence says nothing about its identity).
  void ask_all_and_wait(std::chrono::milliseconds timeout,
                        std::chrono::milliseconds known_timeout = std::chrono::milliseconds(0));

  // The checks above for a run request {"unit_serial"?, "unit_serials"?} with `params` (its
  // params.unit selects stream 0). Throws web::BadRequest.
  std::vector<RunUnit> check_run(const nlohmann::json& request, const nlohmann::json& params,
                                 std::chrono::milliseconds timeout = std::chrono::milliseconds(1500),
                                 std::chrono::milliseconds known_timeout = std::chrono::milliseconds(8000));
  // Records the units of the new run (storage errors are logged, not thrown: the run is started).
  void link_run(std::int64_t run, const std::vector<RunUnit>& units);

  storage::UnitStore& store() { return store_; }

 private:
  struct State {
    std::uint64_t replies = 0;  // identity replies received
    std::optional<daq::IdentityReply> last;
  };
  std::vector<Unit> units_;
  storage::UnitStore store_;
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<State> state_;
};

// {"serial", "part_number", "hardware_revision", "firmware", "unit_type", "message"}.
nlohmann::json identity_reply_json(const daq::IdentityReply& r);

}  // namespace fogrig::app
