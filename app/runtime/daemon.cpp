#include "app/runtime/daemon.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <atomic>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <cmath>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include "app/runtime/acceptance_hooks.hpp"
#include "app/runtime/unit_identity.hpp"
#include "core/units.hpp"
#include "daq/acquisition.hpp"
#include "daq/link_counters.hpp"
#include "daq/serial_link.hpp"
#include "daq/unit_driver.hpp"
#include "procedures/catalog.hpp"
#include "procedures/plan.hpp"
#include "procedures/stream_recorder.hpp"
#include "storage/database_lock.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "web/api.hpp"
#include "web/errors.hpp"
#include "web/live_hub.hpp"
#include "web/metrics.hpp"
#include "web/server.hpp"

namespace fogrig::app {

using nlohmann::json;

namespace {
// The stored layout of a unit: its declared type's (for auto, the space unit's until the first
// frame tells), at its rate (0: the type's nominal rate), named by the unit.
storage::StreamLayout unit_layout(const UnitOptions& u) {
  const daq::UnitType type = u.type.value_or(daq::UnitType::space);
  auto l = storage::StreamLayout::from_json(daq::stream_layout_json(type, u.rate_hz));
  l.unit_name = u.name;
  return l;
}

// A unit's configured type as in the config: "space4" | "lv6" | "auto".
const char* type_name(const UnitOptions& u) {
  return u.type ? daq::unit_driver(*u.type).storage_type : "auto";
}
}  // namespace

// The live stream's samples: the unit's stream averaged over blocks of `n` samples (~10 Hz per
// channel), rates in °/s, temperatures in °C. Called on the acquisition's thread only.
class LiveSampler {
 public:
  LiveSampler(std::shared_ptr<web::LiveHub> hub, const storage::StreamLayout& layout, double points_hz)
      : hub_(std::move(hub)),
        layout_(layout),
        n_(std::max(1, static_cast<int>(layout.rate_hz / points_hz + 0.5))) {}

  void on_sample(const core::RawSample& s) {
    // The index restarts when a run's stream begins (or resumes): never mix the two in a bucket.
    if (s.index < last_index_) {
      rate_.fill(0);
      temp_.fill(0);
      count_ = 0;
    }
    last_index_ = s.index;
    for (int c = 0; c < layout_.rate_channels; ++c) rate_[c] += s.rate[c];
    for (int c = 0; c < layout_.temp_channels; ++c) temp_[c] += s.temp[c];
    if (++count_ < n_) return;
    json rates = json::object(), temps = json::object();
    for (int c = 0; c < layout_.rate_channels; ++c) {
      const double lsb = c < static_cast<int>(layout_.channel_lsb.size()) ? layout_.channel_lsb[c]
                                                                          : storage::default_rate_lsb_rads();
      rates[layout_.channel_names.at(c)] = units::rads_to_dps(rate_[c] / count_ * lsb);
    }
    for (int c = 0; c < layout_.temp_channels; ++c)
      temps["t" + std::to_string(c + 1)] = temp_[c] / count_ * layout_.temp_lsb_c;
    hub_->publish("samples", {{"index", s.index},
                              {"t_s", static_cast<double>(s.index) / layout_.rate_hz},
                              {"n", count_},
                              {"rate_dps", std::move(rates)},
                              {"temp_c", std::move(temps)}});
    rate_.fill(0);
    temp_.fill(0);
    count_ = 0;
  }

 private:
  std::shared_ptr<web::LiveHub> hub_;
  storage::StreamLayout layout_;
  int n_;
  int count_ = 0;
  std::int64_t last_index_ = -1;
  std::array<double, core::kMaxRateChannels> rate_{};
  std::array<double, core::kMaxTempChannels> temp_{};
};

// The engine behind the API's control endpoints; engine errors become HTTP errors.
web::ApiHooks api_hooks(procedures::Engine& engine, std::function<json()> rig_status) {
  web::ApiHooks h;
  h.start_run = [&engine](const std::string& procedure, const json& params, const std::string& op) {
    try {
      return engine.start(procedure, params, op);
    } catch (const procedures::PlanError& e) {
      throw web::BadRequest(e.what(), e.field());
    } catch (const procedures::StateError& e) {
      throw web::Conflict(e.what());
    }
  };
  h.control_run = [&engine](std::int64_t run, const std::string& action) {
    try {
      engine.control(run, procedures::control_from_string(action));
    } catch (const procedures::PlanError& e) {
      throw web::BadRequest(e.what(), e.field());
    } catch (const procedures::StateError& e) {
      throw web::Conflict(e.what());
    }
  };
  h.answer_prompt = [&engine](std::int64_t run, const std::string& answer) {
    try {
      engine.answer_prompt(run, answer);
    } catch (const procedures::PlanError& e) {
      throw web::BadRequest(e.what(), e.field());
    } catch (const procedures::StateError& e) {
      throw web::Conflict(e.what());
    }
  };
  h.resume_interrupted = [&engine](std::int64_t run) {
    try {
      engine.resume(run);
    } catch (const procedures::PlanError& e) {
      throw web::BadRequest(e.what(), e.field());
    } catch (const procedures::StateError& e) {
      throw web::Conflict(e.what());
    }
  };
  h.rig_status = std::move(rig_status);
  h.list_procedures = [] {
    json a = json::array();
    for (const auto* p : procedures::Catalog::builtin().all()) a.push_back(p->to_json());
    return a;
  };
  return h;
}

struct Daemon::Impl {
  DaemonOptions opt;
  // One daemon per database: taken first in start(), before anything is read or changed, and
  // released last (after the writer and the stores are gone).
  std::unique_ptr<storage::DatabaseLock> db_lock;
  std::vector<std::int64_t> interrupted;
  boost::asio::io_context io;
  std::optional<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>> work;
  std::vector<std::thread> io_threads;
  std::unique_ptr<storage::SampleWriter> writer;
  // One per configured unit, in config order (the first is the primary): its serial link (own
  // strand), acquisition and stream recorder.
  struct Unit {
    UnitOptions opt;
    std::unique_ptr<procedures::StreamRecorder> recorder;
    std::unique_ptr<daq::Acquisition> acquisition;
    std::shared_ptr<daq::SerialLink> link;
  };
  std::vector<std::unique_ptr<Unit>> units;
  std::unique_ptr<procedures::MultiStreamRecorder> recorder;  // what the engine records
  std::unique_ptr<UnitIdentities> identities;                 // ?ID replies, the units table
  std::unique_ptr<rig::AcutrolTurntable> turntable;
  std::unique_ptr<rig::WatlowChamber> chamber;
  std::unique_ptr<rig::ScpiCoilSupply> coil;
  double coil_max_current_a = 0.0;  // the config's, else the source's (asked at start)
  std::thread poller;
  std::mutex poll_mu;
  std::condition_variable poll_cv;
  bool stopping = false;
  std::atomic<std::int64_t> turntable_polled_ns{0}, chamber_polled_ns{0}, coil_polled_ns{0};  // 0 = never
  // The drivers' status as of the last poll: rig_status() reads these, never the drivers (whose
  // status calls wait for a request in flight, up to its timeout on a dead device).
  mutable std::mutex snap_mu;
  json turntable_snap, chamber_snap, coil_snap;
  std::unique_ptr<procedures::Engine> engine;
  // The engine as the io threads' callbacks (BIT replies, link events) see it: set once it is
  // made — the io threads run before — and cleared before it is destroyed (they still run then).
  mutable std::mutex engine_mu;
  procedures::Engine* engine_for_io = nullptr;
  std::optional<std::int64_t> active_run() const {
    std::lock_guard lk(engine_mu);
    return engine_for_io ? engine_for_io->active_run() : std::nullopt;
  }
  std::unique_ptr<web::Api> api;
  std::unique_ptr<web::Server> server;
  std::mutex events_mu;
  std::unique_ptr<storage::RunStore> events_store;                        // link events into the active run
  std::shared_ptr<web::LiveHub> live = std::make_shared<web::LiveHub>();  // GET /api/v1/live
  std::shared_ptr<LiveSampler> live_sampler;
  std::unique_ptr<lab::LabUploader> uploader;  // config "lab": its own thread and connections

  explicit Impl(DaemonOptions o) : opt(std::move(o)) {}

  // Opens the optional devices and polls them once; one that does not answer is a warning,
  // not a failure (its driver reconnects on the next request; a step that needs it fails).
  void open_devices() {
    if (opt.turntable) turntable = std::make_unique<rig::AcutrolTurntable>(*opt.turntable);
    if (opt.chamber) chamber = std::make_unique<rig::WatlowChamber>(*opt.chamber);
    if (opt.coil) coil = std::make_unique<rig::ScpiCoilSupply>(*opt.coil);
    poll_once();
    if (coil) {
      coil_max_current_a = opt.coil_constants.max_current_a;
      const json st = coil->status_json();
      try {
        const double source_max = coil->max_current_a();
        if (coil_max_current_a <= 0.0 || coil_max_current_a > source_max) coil_max_current_a = source_max;
        spdlog::info("coil {}: {}, limit {} A, {} µT/A", st.value("endpoint", ""), st.value("id", ""),
                     coil_max_current_a, opt.coil_constants.ut_per_a);
      } catch (const std::exception& e) {
        spdlog::warn(
            "coil {} does not answer ({}); the daemon keeps trying{}", st.value("endpoint", ""), e.what(),
            coil_max_current_a > 0 ? "" : " (no coil_current_a until coil.max_current_a is configured)");
      }
    }
    if (turntable) {
      const json st = turntable->status_json();
      if (turntable_polled_ns.load() != 0)
        spdlog::info("turntable {}: {}", st.value("endpoint", ""), st.value("id", ""));
      else
        spdlog::warn("turntable {} does not answer ({}); the daemon keeps trying", st.value("endpoint", ""),
                     st["link"].value("last_error", st.value("last_device_error", "")));
    }
    if (chamber) {
      const json st = chamber->status();
      if (chamber_polled_ns.load() != 0)
        spdlog::info("chamber {}: air {} °C", st.value("endpoint", ""),
                     st["last"].value("air_c", json()).dump());
      else
        spdlog::warn("chamber {} does not answer ({}); the daemon keeps trying", st.value("endpoint", ""),
                     st["link"].value("last_error", ""));
    }
  }

  // One refresh of the drivers' last known state; errors only show in their link statistics.
  void poll_once() {
    if (turntable) {
      try {
        if (turntable->status_json().value("id", "").empty()) turntable->identify();
        for (int axis = 1; axis <= opt.turntable_axes; ++axis) {
          turntable->position_deg(axis);
          turntable->status(axis);
        }
        turntable_polled_ns = now_ns();
      } catch (const std::exception&) {
      }
      json snap = turntable->status_json();  // may wait for a request in flight: never in rig_status()
      std::lock_guard lk(snap_mu);
      turntable_snap = std::move(snap);
    }
    if (chamber) {
      try {
        chamber->air_temperature_c();
        chamber->set_point_c();
        chamber->profile_state();
        chamber_polled_ns = now_ns();
        // The chamber answers again: a safe state that failed on it (a run that ended while its
        // link was down) is completed now (the engine records it in that run's events).
        if (engine) engine->retry_chamber_safe_state();
      } catch (const std::exception& e) {
        spdlog::debug("chamber poll: {}", e.what());
      }
      json snap = chamber->status();
      std::lock_guard lk(snap_mu);
      chamber_snap = std::move(snap);
    }
    if (coil) {
      try {
        if (coil->status_json().value("id", "").empty()) coil->identify();
        coil->measured_current_a();
        coil->output();
        coil_polled_ns = now_ns();
      } catch (const std::exception& e) {
        spdlog::debug("coil poll: {}", e.what());
      }
      json snap = coil->status_json();
      std::lock_guard lk(snap_mu);
      coil_snap = std::move(snap);
    }
  }

  // Refreshes the drivers' last known state every poll_interval, during runs too (the drivers
  // serialise requests, so a step's command waits at most one short poll request). A device
  // that does not answer only shows in its link statistics and the state's age.
  void poll_devices() {
    std::unique_lock lk(poll_mu);
    while (!poll_cv.wait_for(lk, opt.poll_interval, [this] { return stopping; })) {
      lk.unlock();
      poll_once();
      lk.lock();
    }
  }

  static std::int64_t now_ns() {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(
               std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  // Seconds since the device last answered a poll, or null when it never did.
  static json age_s(const std::atomic<std::int64_t>& polled_ns) {
    const auto t = polled_ns.load();
    if (t == 0) return nullptr;
    return static_cast<double>(now_ns() - t) * 1e-9;
  }

  void stop_poller() {
    {
      std::lock_guard lk(poll_mu);
      stopping = true;
    }
    poll_cv.notify_all();
    if (poller.joinable()) poller.join();
  }

  // Stops what was started, in reverse order; safe on a partly constructed daemon.
  void shutdown() {
    live->close();   // live clients get their closing event
    server.reset();  // graceful: requests in flight get their answer
    api.reset();
    uploader.reset();  // interrupts a batch in flight (lab/uploader.hpp)
    stop_poller();
    {
      std::lock_guard lk(engine_mu);
      engine_for_io = nullptr;
    }
    engine.reset();  // stops an active run (its cleanup may still use the devices), waits for pipelines
    turntable.reset();
    chamber.reset();
    for (auto& u : units) {
      if (u->link) u->link->stop();
      if (u->acquisition) u->acquisition->stop();
    }
    work.reset();
    io.stop();
    for (auto& t : io_threads) t.join();
    io_threads.clear();
    writer.reset();  // flushes
  }

  // The daemon's families of GET /metrics (web/metrics.hpp; docs/api.md "Metrics").
  std::string metrics() const {
    struct Snap {
      web::PromLabels labels;
      daq::LinkStats link;
      daq::AcquisitionStatus acq;
    };
    std::vector<Snap> snaps;
    for (const auto& u : units) {
      auto ls = u->link->stats();
      web::PromLabels labels{{"unit", u->opt.name}, {"device", ls.device}};
      snaps.push_back({std::move(labels), std::move(ls), u->acquisition->status()});
    }
    const auto ws = writer->stats();
    std::string out;
    // One sample per unit, labelled {unit, device}.
    auto per_unit = [&](const char* name, const char* type, const char* help, auto value) {
      std::vector<std::pair<web::PromLabels, double>> samples;
      for (const auto& sn : snaps) samples.emplace_back(sn.labels, static_cast<double>(value(sn)));
      web::prometheus_family(out, name, type, help, samples);
    };
    auto one = [&](const char* name, const char* type, const char* help, double v) {
      web::prometheus_family(out, name, type, help, {{{}, v}});
    };
    per_unit("fogrig_imu_frames_total", "counter", "Valid frames decoded from the unit",
             [](const Snap& x) { return x.link.decoder.frames; });
    per_unit("fogrig_imu_crc_errors_total", "counter", "Frames with a bad CRC",
             [](const Snap& x) { return x.link.decoder.crc_errors; });
    per_unit("fogrig_imu_lost_samples_total", "counter", "Samples lost (frame counter gaps)",
             [](const Snap& x) { return x.link.decoder.lost_samples; });
    per_unit("fogrig_imu_sync_losses_total", "counter", "Losses of frame sync",
             [](const Snap& x) { return x.link.decoder.sync_losses; });
    per_unit("fogrig_imu_garbage_bytes_total", "counter", "Bytes outside valid frames",
             [](const Snap& x) { return x.link.decoder.garbage_bytes; });
    per_unit("fogrig_imu_reconnects_total", "counter", "Serial line reconnects",
             [](const Snap& x) { return x.link.reconnects; });
    per_unit("fogrig_imu_connected", "gauge", "1 while the serial line is open",
             [](const Snap& x) { return x.link.connected ? 1 : 0; });
    per_unit("fogrig_imu_in_sync", "gauge", "1 while frames decode",
             [](const Snap& x) { return x.link.in_sync ? 1 : 0; });
    per_unit("fogrig_imu_samples_total", "counter", "Samples delivered by the acquisition",
             [](const Snap& x) { return x.acq.samples; });
    one("fogrig_storage_queue_depth", "gauge", "Samples waiting for the storage writer",
        static_cast<double>(ws.queue_depth));
    one("fogrig_storage_queue_high_water", "gauge", "Deepest storage queue so far",
        static_cast<double>(ws.queue_high_water));
    one("fogrig_storage_commits_total", "counter", "SQLite transactions committed by the sample writer",
        static_cast<double>(ws.commits));
    one("fogrig_storage_samples_committed_total", "counter", "Samples committed to the database",
        static_cast<double>(ws.samples_committed));
    one("fogrig_storage_bytes_stored_total", "counter", "Compressed sample bytes stored",
        static_cast<double>(ws.bytes_stored));
    one("fogrig_storage_lock_waits_total", "counter",
        "Sample-writer transactions that waited for another connection's lock",
        static_cast<double>(ws.lock_waits));
    one("fogrig_storage_lock_wait_max_seconds", "gauge", "Longest wait of the sample writer for the lock",
        static_cast<double>(ws.lock_wait_max_ms) / 1000.0);
    one("fogrig_storage_errors_total", "counter", "Sample-writer errors (each failed the run recording)",
        static_cast<double>(ws.errors));
    if (uploader) {
      const auto ls = uploader->status();
      one("fogrig_lab_backlog_rows", "gauge", "Rows not yet uploaded to the lab store (all tables)",
          ls.backlog ? static_cast<double>(ls.backlog->rows) : 0.0);
      one("fogrig_lab_backlog_bytes", "gauge", "Sample-chunk bytes not yet uploaded to the lab store",
          ls.backlog ? static_cast<double>(ls.backlog->chunk_bytes) : 0.0);
      one("fogrig_lab_upload_errors_total", "counter", "Failed upload attempts to the lab store",
          static_cast<double>(ls.errors_total));
      one("fogrig_lab_last_upload_timestamp_seconds", "gauge",
          "Unix time of the last batch the lab store committed (0 = none yet)",
          // whole seconds: exact in the exposition (web::prometheus_family prints 9 digits otherwise)
          ls.last_upload ? static_cast<double>(std::chrono::duration_cast<std::chrono::seconds>(
                                                   ls.last_upload->time_since_epoch())
                                                   .count())
                         : 0.0);
      one("fogrig_lab_connected", "gauge", "1 while the uploader holds a lab-store connection",
          ls.connected ? 1.0 : 0.0);
    }
    const auto active = active_run();
    one("fogrig_engine_active_run", "gauge", "Id of the active run (0 = none)",
        active ? static_cast<double>(*active) : 0.0);
    return out;
  }

  // A BIT reply (the daemon asks with ?BIT at start-up): logged, published live, and recorded
  // as an event of the active run when there is one (GET /api/v1/rig shows the last one).
  void on_bit(const Unit& u, const daq::BitReply& r) {
    json j = daq::to_json(r);
    j["name"] = u.opt.name;
    spdlog::log(r.passed() ? spdlog::level::info : spdlog::level::warn, "{}: {}", u.opt.name, r.describe());
    live->publish("bit", j);
    const auto run = active_run();
    if (!run) return;
    try {
      std::lock_guard lk(events_mu);
      events_store->add_event(*run, r.passed() ? "info" : "warning", "daq", u.opt.name + " " + r.describe(),
                              j, recorder->last_index());
    } catch (const std::exception& e) {
      spdlog::error("could not record the BIT result: {}", e.what());
    }
  }

  // An identity reply (the daemon asks ?ID at start-up and at each run's start): stored in the
  // units table (UnitIdentities), logged, published live, and an event of the active run.
  void on_identity(std::size_t index, const daq::IdentityReply& r) {
    const Unit& u = *units.at(index);
    json j = identities->on_identity(index, r);
    spdlog::info("{}: {}", u.opt.name, r.describe());
    live->publish("identity", j);
    const auto run = active_run();
    if (!run) return;
    try {
      std::lock_guard lk(events_mu);
      events_store->add_event(*run, "info", "daq", u.opt.name + " " + r.describe(), j,
                              recorder->last_index());
    } catch (const std::exception& e) {
      spdlog::error("could not record the unit identity: {}", e.what());
    }
  }

  // A run started by the API or the demo: the units' identities are asked and checked against
  // the request's unit_serial / unit_serials first (UnitIdentities::check_run), then each stream
  // of the new run is linked to its unit.
  std::int64_t start_run_checked(const json& units_request, const json& params,
                                 const std::function<std::int64_t()>& launch) {
    const auto checked = identities->check_run(units_request, params);
    const std::int64_t run = launch();
    identities->link_run(run, checked);
    for (const auto& ru : checked) {  // which unit each stream records, as an event of the run
      const std::string& name = units.at(ru.unit)->opt.name;
      json data = {{"name", name},
                   {"stream", ru.stream},
                   {"serial", ru.serial},
                   {"source", ru.source},
                   {"identity", identities->identity_json(ru.unit)}};
      try {
        std::lock_guard lk(events_mu);
        events_store->add_event(
            run, "info", "daq",
            "unit " + name + " on stream " + std::to_string(ru.stream) + ": serial " + ru.serial +
                (ru.source == "reported" ? " (its ?ID reply)" : " (given by the run request)"),
            data);
      } catch (const std::exception& e) {
        spdlog::error("run {}: could not record unit {}: {}", run, name, e.what());
      }
    }
    return run;
  }

  void on_link_event(const Unit& u, const daq::LinkEvent& ev) {
    u.acquisition->on_link_event(ev);
    spdlog::log(ev.is_error() ? spdlog::level::warn : spdlog::level::info, "{} link {}: {} {}", u.opt.name,
                ev.device, daq::to_string(ev.kind), ev.message);
    live->publish("link", {{"unit", u.opt.name},
                           {"device", ev.device},
                           {"kind", daq::to_string(ev.kind)},
                           {"error", ev.is_error()},
                           {"message", ev.message}});
    const auto run = active_run();
    if (!run) return;
    try {
      std::lock_guard lk(events_mu);
      events_store->add_event(
          *run, ev.is_error() ? "warning" : "info", "daq",
          u.opt.name + " link " + daq::to_string(ev.kind) + ": " + ev.message,
          {{"unit", u.opt.name}, {"device", ev.device}, {"kind", daq::to_string(ev.kind)}},
          recorder->last_index());
    } catch (const std::exception& e) {
      spdlog::error("could not record the link event: {}", e.what());
    }
  }

  // A unit's link state and counters (GET /api/v1/rig "units"[i]; "imu" is the primary's).
  json unit_status(const Unit& u) const {
    const auto st = u.acquisition->status();
    json j = daq::to_json(u.link->stats());
    const auto layout = u.recorder->layout();
    const auto seen = u.recorder->unit_seen();
    j["name"] = u.opt.name;
    j["configured"] = true;
    j["type"] = type_name(u.opt);
    j["unit_type"] = layout.unit_type;  // the stream layout it records (auto: the type on the line)
    j["unit_seen"] = seen ? json(daq::unit_driver(*seen).storage_type) : json(nullptr);
    j["rate_hz"] = layout.rate_hz;
    j["samples"] = st.samples;
    j["index_gaps"] = st.index_gaps;
    j["discontinuities"] = st.discontinuities;
    j["primary"] = &u == units.front().get();
    for (std::size_t i = 0; i < units.size(); ++i)
      if (units[i].get() == &u) j["identity"] = identities->identity_json(i);
    return j;
  }
};

Daemon::Daemon(DaemonOptions options) : impl_(std::make_unique<Impl>(std::move(options))) {
  try {
    start();
  } catch (...) {
    impl_->shutdown();  // e.g. the HTTP port is taken: stop the threads already started
    throw;
  }
}

void Daemon::start() {
  Impl& d = *impl_;
  // ψ0 comes from the rig's survey only (the config), real or virtual rig alike.
  if (d.opt.turntable && !std::isfinite(d.opt.zero_azimuth_deg))
    throw std::invalid_argument(std::string("daemon config: turntable.zero_azimuth_deg: ") +
                                kZeroAzimuthRequired);
  d.db_lock = std::make_unique<storage::DatabaseLock>(d.opt.db_path, d.opt.program);
  {
    storage::RunStore store(d.opt.db_path);
    d.interrupted = store.mark_interrupted("the daemon stopped while the run was active");
    for (auto id : d.interrupted)
      spdlog::warn("run {} was active when the daemon stopped: now interrupted", id);
  }
  d.events_store = std::make_unique<storage::RunStore>(d.opt.db_path);
  d.writer = std::make_unique<storage::SampleWriter>(d.opt.db_path);
  std::vector<procedures::MultiStreamRecorder::Unit> recs;
  for (const auto& uo : d.opt.unit_list()) {
    auto u = std::make_unique<Impl::Unit>();
    u->opt = uo;
    Impl::Unit* up = u.get();
    u->recorder = std::make_unique<procedures::StreamRecorder>(
        *d.writer, unit_layout(uo), [up] { return daq::LinkCounters::of(up->link->stats().decoder); });
    if (!uo.type) u->recorder->follow_unit_type(uo.rate_hz);
    // rate 0: the acquisition takes the nominal rate of the frame's type
    u->acquisition = std::make_unique<daq::Acquisition>(*u->recorder, daq::AcquisitionOptions{uo.rate_hz});
    daq::SerialLinkOptions lo;
    lo.device = uo.device;
    lo.baud = uo.baud;
    lo.reconnect_timeout =
        std::chrono::milliseconds(0);  // the daemon keeps trying; runs fail by their own timeout
    lo.decoder.unit = uo.type;         // a declared type: another type on the line is no_sync; auto: any
    u->link = daq::SerialLink::create(
        d.io, lo, [acq = up->acquisition.get()](const daq::FogFrame& f) { acq->on_frame(f); },
        [this, up](const daq::LinkEvent& ev) { impl_->on_link_event(*up, ev); });
    u->link->set_bit_callback([this, up](const daq::BitReply& r) { impl_->on_bit(*up, r); });
    u->link->set_identity_callback(
        [this, i = d.units.size()](const daq::IdentityReply& r) { impl_->on_identity(i, r); });
    recs.push_back({uo.name, u->recorder.get()});
    d.units.push_back(std::move(u));
  }
  d.recorder = std::make_unique<procedures::MultiStreamRecorder>(std::move(recs), d.opt.db_path);
  {
    std::vector<UnitIdentities::Unit> ids;
    for (const auto& u : d.units)
      ids.push_back({u->opt.name, u->opt.device, [link = u->link] { link->request_identity(); },
                     [link = u->link] { return link->stats().decoder.frames; }});
    d.identities = std::make_unique<UnitIdentities>(d.opt.db_path, std::move(ids));
  }
  Impl::Unit& primary = *d.units.front();
  d.work.emplace(d.io.get_executor());
  for (auto& u : d.units) {
    u->link->start();  // throws LinkError naming the device
    // =DR first when the rate is known (a declared type or an explicit rate); an auto unit at its
    // nominal rate gets it once its first frame tells the type.
    if (u->opt.type || u->opt.rate_hz > 0) u->link->set_data_rate(static_cast<int>(u->recorder->rate_hz()));
    u->link->set_streaming(true);
  }
  for (int i = 0; i < std::max(1, d.opt.io_threads); ++i)
    d.io_threads.emplace_back([&io = d.io] { io.run(); });
  // The type of every unit: its first frame (auto), waited for at most detect_timeout together.
  const auto detect_until = std::chrono::steady_clock::now() + std::chrono::milliseconds(3000);
  for (auto& u : d.units) {
    if (u->opt.type) continue;
    while (!u->recorder->unit_seen() && std::chrono::steady_clock::now() < detect_until)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    if (const auto seen = u->recorder->unit_seen()) {
      if (u->opt.rate_hz <= 0) u->link->set_data_rate(static_cast<int>(u->recorder->rate_hz()));
    } else {
      spdlog::warn("unit {} ({}): no frame within 3 s; taken as a {} unit until its frames tell", u->opt.name,
                   u->opt.device, u->recorder->layout().unit_type);
      if (u->opt.rate_hz <= 0) u->link->set_data_rate(static_cast<int>(u->recorder->rate_hz()));
    }
  }
  for (auto& u : d.units) {
    u->link->request_bit();  // the unit's built-in test: its reply lands in GET /api/v1/rig ("bit")
    spdlog::info("unit {}: {} on {} at {} baud, {} Hz{}", u->opt.name, u->recorder->layout().unit_type,
                 u->opt.device, u->opt.baud, u->recorder->rate_hz(),
                 &u == &d.units.front() ? " (primary)" : "");
  }
  d.identities->ask_all();  // which unit is on the table: its reply lands in the units table
  // The live view follows the primary unit (its layout is known now).
  d.live_sampler = std::make_shared<LiveSampler>(d.live, primary.recorder->layout(), 10.0);
  primary.recorder->set_live_tap([s = d.live_sampler](const core::RawSample& x) { s->on_sample(x); }, 1);

  d.open_devices();

  procedures::EngineOptions eo;
  eo.db_path = d.opt.db_path;
  // Several units: the pipelines judge each unit's stream, one stream per core at a time.
  eo.pipeline_threads = static_cast<int>(
      std::min<std::size_t>(d.units.size(), std::max(1u, std::thread::hardware_concurrency())));
  eo.rig.imu_rate_hz = primary.recorder->rate_hz();
  eo.rig_config = d.opt.rig_config;
  eo.rig_config["imu"] = {{"device", primary.opt.device},
                          {"baud", primary.opt.baud},
                          {"rate_hz", primary.recorder->rate_hz()},
                          {"name", primary.opt.name},
                          {"unit_type", primary.recorder->layout().unit_type}};
  if (d.units.size() > 1) {
    json us = json::array();
    for (const auto& u : d.units)
      us.push_back({{"name", u->opt.name},
                    {"device", u->opt.device},
                    {"baud", u->opt.baud},
                    {"type", type_name(u->opt)},
                    {"unit_type", u->recorder->layout().unit_type},
                    {"rate_hz", u->recorder->rate_hz()}});
    eo.rig_config["units"] = std::move(us);
  }
  eo.sim_config = d.opt.sim_config;
  eo.turntable = d.turntable.get();
  eo.chamber = d.chamber.get();
  eo.coil = d.coil.get();
  eo.rig.coil_max_current_a = d.coil ? d.coil_max_current_a : 0.0;
  eo.ambient_c = d.opt.ambient_c;
  eo.storage_reserve_path = d.opt.db_path + ".reserve";           // room to record a disk-full failure
  if (d.turntable) eo.zero_azimuth_deg = d.opt.zero_azimuth_deg;  // the surveyed ψ0
  if (d.turntable) {
    json& t = eo.rig_config["turntable"];
    if (!t.is_object()) t = json::object();
    t["endpoint"] = d.opt.turntable->endpoint.describe();
    t["axes"] = d.opt.turntable_axes;
    t["zero_azimuth_deg"] = d.opt.zero_azimuth_deg;
    t["wobble_arcsec"] = d.opt.turntable_wobble_arcsec;
  }
  if (d.chamber) {
    json& c = eo.rig_config["chamber"];
    if (!c.is_object()) c = json::object();
    c["endpoint"] = d.opt.chamber->host + ":" + std::to_string(d.opt.chamber->port);
  }
  if (d.coil) {  // what the magnetic pipeline reads (procedures/run_pipelines.cpp rig_coil)
    const auto& k = d.opt.coil_constants;
    eo.rig_config["coil"] = {{"endpoint", d.opt.coil->endpoint.describe()},
                             {"ut_per_a", k.ut_per_a},
                             {"azimuth_deg", k.azimuth_deg},
                             {"elevation_deg", k.elevation_deg},
                             {"ut_per_a_rel_uncertainty", k.ut_per_a_rel_uncertainty},
                             {"max_current_a", d.coil_max_current_a}};
  }
  eo.rig_config["ambient_c"] = d.opt.ambient_c;
  eo.on_event = [hub = d.live](const json& j) { hub->publish(j.value("type", std::string("event")), j); };
  d.engine = std::make_unique<procedures::Engine>(std::move(eo), *d.recorder);
  {
    std::lock_guard lk(d.engine_mu);
    d.engine_for_io = d.engine.get();
  }
  // A run left active by a daemon that stopped (killed, a power cut) left the rig as it was: a
  // table turning, a chamber at temperature. Bring it to rest before serving (the run stays
  // interrupted; a resume replays the rig state).
  if (!d.interrupted.empty() && (d.turntable || d.chamber)) {
    const auto last = *std::max_element(d.interrupted.begin(), d.interrupted.end());
    try {
      d.engine->safe_state_after_interruption(last);
    } catch (const std::exception& e) {
      spdlog::error("run {}: the safe state after the interruption failed: {}", last, e.what());
    }
  }
  // The uploader before the HTTP server: GET /api/v1/rig reads it (d.uploader) from the server's
  // threads as soon as the server accepts.
  if (d.opt.lab) {
    lab::UploaderOptions lo = *d.opt.lab;
    lo.db_path = d.opt.db_path;
    spdlog::info("lab: uploading to the lab store as rig {} every {} s", lo.push.rig_id,
                 static_cast<double>(lo.interval.count()) / 1000.0);
    d.uploader = std::make_unique<lab::LabUploader>(std::move(lo));
  }
  if (d.opt.http_port >= 0) {
    web::ApiContext ctx;
    ctx.db_path = d.opt.db_path;
    ctx.static_dir = d.opt.static_dir;
    ctx.hooks = api_hooks(*d.engine, [this] { return rig_status(); });
    ctx.auth = d.opt.auth;
    ctx.live = d.live;
    ctx.hooks.metrics = [this] { return impl_->metrics(); };
    add_acceptance_hooks(ctx.hooks, d.opt);  // POST /api/v1/acceptances, the certificates
    ctx.hooks.start_run_with_units = [this, launch = ctx.hooks.start_run](
                                         const std::string& procedure, const json& params,
                                         const std::string& op, const json& units) {
      return impl_->start_run_checked(units, params, [&] { return launch(procedure, params, op); });
    };
    if (ctx.auth.enabled)
      spdlog::info("web: bearer tokens required ({} configured{})", ctx.auth.tokens.size(),
                   ctx.auth.open_reads_on_loopback ? "; reads open on loopback" : "");
    else
      spdlog::warn("web: no \"auth\" in the config: the API is open to every local user");
    d.api = std::make_unique<web::Api>(std::move(ctx));
    web::ServerOptions so;
    so.bind_address = d.opt.http_bind;
    so.port = static_cast<std::uint16_t>(d.opt.http_port);
    so.read_timeout = d.opt.http_read_timeout;
    so.body_limit = d.opt.http_body_limit;
    so.max_connections = d.opt.http_max_connections;
    so.max_connections_per_address = d.opt.http_max_connections_per_address;
    so.tls = d.opt.http_tls;
    if (!so.tls && !web::is_loopback_address(so.bind_address))
      spdlog::warn(
          "web: plain HTTP on {} (http.allow_plain_http): tokens and data cross the network in clear "
          "text unless a proxy in front terminates TLS",
          so.bind_address);
    d.server = std::make_unique<web::Server>(d.api->handler(), so);
  }
  if (d.turntable || d.chamber)
    d.poller = std::thread([&d] { d.poll_devices(); });  // last: nothing throws after
}

Daemon::~Daemon() { impl_->shutdown(); }

procedures::Engine& Daemon::engine() { return *impl_->engine; }

std::int64_t Daemon::start_run(const std::string& procedure, const json& params, const std::string& op,
                               const json& units) {
  return impl_->start_run_checked(units, params, [&] { return impl_->engine->start(procedure, params, op); });
}

lab::LabUploader* Daemon::lab_uploader() { return impl_->uploader.get(); }
rig::Turntable* Daemon::turntable() { return impl_->turntable.get(); }
rig::Chamber* Daemon::chamber() { return impl_->chamber.get(); }

std::string Daemon::url() const { return impl_->server ? impl_->server->url() : std::string{}; }

bool Daemon::reload_tls() {
  if (!impl_->server || !impl_->server->tls()) {
    spdlog::info("web: SIGHUP: no TLS to reload");
    return false;
  }
  try {
    spdlog::info("web: TLS certificate reloaded: {}", impl_->server->reload_tls());
    return true;
  } catch (const web::TlsError& e) {
    spdlog::error("web: TLS reload failed, keeping the current certificate: {}", e.what());
    return false;
  }
}

json Daemon::rig_status() const {
  const Impl& d = *impl_;
  json units = json::array();
  for (const auto& u : d.units) units.push_back(d.unit_status(*u));
  json imu = units.front();
  const auto ws = d.writer->stats();
  json table = json{{"configured", false}};
  json chamber = json{{"configured", false}};
  json coil = json{{"configured", false}};
  {
    std::lock_guard lk(d.snap_mu);
    if (d.turntable) {
      table = d.turntable_snap;
      table["configured"] = true;
      table["connected"] = table.contains("link") && table["link"].value("connected", false);
      table["axes_polled"] = d.opt.turntable_axes;
      if (table.contains("axes") && table["axes"].is_array() &&
          table["axes"].size() > static_cast<std::size_t>(d.opt.turntable_axes))
        table["axes"].erase(table["axes"].begin() + d.opt.turntable_axes, table["axes"].end());
      table["state_age_s"] = Impl::age_s(d.turntable_polled_ns);
    }
    if (d.chamber) {
      chamber = d.chamber_snap;
      chamber["configured"] = true;
      chamber["state_age_s"] = Impl::age_s(d.chamber_polled_ns);
    }
    if (d.coil) {
      coil = d.coil_snap;
      coil["configured"] = true;
      coil["connected"] = coil.contains("link") && coil["link"].value("connected", false);
      coil["max_current_a"] = d.coil_max_current_a;
      coil["ut_per_a"] = d.opt.coil_constants.ut_per_a;
      coil["state_age_s"] = Impl::age_s(d.coil_polled_ns);
    }
  }
  return {{"imu", imu},
          {"units", units},
          {"turntable", table},
          {"chamber", chamber},
          {"coil", coil},
          {"ambient_c", d.opt.ambient_c},
          {"storage",
           {{"samples_committed", ws.samples_committed},
            {"chunks_committed", ws.chunks_committed},
            {"bytes_stored", ws.bytes_stored},
            {"commits", ws.commits},
            {"queue_depth", ws.queue_depth},
            {"queue_high_water", ws.queue_high_water},
            {"lock_waits", ws.lock_waits},
            {"lock_wait_max_ms", ws.lock_wait_max_ms},
            {"errors", ws.errors},
            {"recoveries", ws.recoveries}}},
          {"lab", d.uploader ? d.uploader->status().to_json() : json{{"enabled", false}}},
          {"simulated", !d.opt.sim_config.is_null()}};
}

const std::vector<std::int64_t>& Daemon::interrupted_at_start() const { return impl_->interrupted; }

}  // namespace fogrig::app
