// lab_api-internal: what the route files of `fogrig lab serve` share (serve_api.cpp, the runs;
// serve_units.cpp, the units, acceptances and fleet; serve_reports.cpp, a run's reports): the pool
// of LabReader connections, the 503 of an unreachable store, the checks of a rig id in a path or
// a query and the lookup of a rig's run.
#pragma once

#include <fmt/format.h>

#include <condition_variable>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "lab/push.hpp"
#include "lab/reader.hpp"
#include "web/errors.hpp"
#include "web/query.hpp"
#include "web/router.hpp"

namespace fogrig::lab_api::detail {

inline constexpr auto kMaxId = std::numeric_limits<std::int64_t>::max();

struct Unavailable : web::HttpError {  // 503: the lab store cannot be reached now
  explicit Unavailable(const std::string& message) : web::HttpError(503, "lab_unavailable", message) {}
};

// A few reader connections, opened on demand; a lease returns its reader unless it broke.
class ReaderPool {
 public:
  ReaderPool(std::string conninfo, std::size_t max) : conninfo_(std::move(conninfo)), max_(max ? max : 1) {}

  template <class F>
  auto with(F&& f) {
    std::unique_ptr<lab::LabReader> r = take();
    try {
      auto out = f(static_cast<const lab::LabReader&>(*r));
      give(std::move(r));
      return out;
    } catch (const lab::LabError& e) {
      if (e.kind() != lab::LabErrorKind::connection) give(std::move(r));  // else: dropped
      throw Unavailable(fmt::format("lab store: {}", e.what()));
    } catch (...) {
      give(std::move(r));
      throw;
    }
  }

  // Connections open (leased or idle) and idle now, for /metrics.
  std::pair<std::size_t, std::size_t> counts() {
    std::lock_guard lk(mu_);
    return {open_, idle_.size()};
  }

 private:
  std::unique_ptr<lab::LabReader> take() {
    {
      std::unique_lock lk(mu_);
      cv_.wait(lk, [&] { return !idle_.empty() || open_ < max_; });
      if (!idle_.empty()) {
        auto r = std::move(idle_.back());
        idle_.pop_back();
        return r;
      }
      ++open_;
    }
    try {
      return std::make_unique<lab::LabReader>(conninfo_);
    } catch (const lab::LabError& e) {
      {
        std::lock_guard lk(mu_);
        --open_;
      }
      cv_.notify_one();
      throw Unavailable(fmt::format("lab store: {}", e.what()));
    }
  }
  void give(std::unique_ptr<lab::LabReader> r) {
    {
      std::lock_guard lk(mu_);
      if (r)
        idle_.push_back(std::move(r));
      else
        --open_;
    }
    cv_.notify_one();
  }

  std::string conninfo_;
  std::size_t max_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::unique_ptr<lab::LabReader>> idle_;
  std::size_t open_ = 0;
};

inline std::string rig_param(const web::PathParams& p) {
  const auto& rig = p.str("rig");
  try {
    lab::check_rig_id(rig);
  } catch (const std::invalid_argument&) {
    throw web::BadRequest(
        fmt::format("rig '{}' is not a rig id (1..64 of A-Z a-z 0-9 . _ -)", rig.substr(0, 80)), "rig");
  }
  return rig;
}

// The optional `rig` query parameter, checked (400 naming "rig").
inline std::optional<std::string> rig_query(const web::Query& q) {
  auto rig = q.get("rig");
  if (rig) {
    try {
      lab::check_rig_id(*rig);
    } catch (const std::invalid_argument&) {
      throw web::BadRequest(
          fmt::format("rig '{}' is not a rig id (1..64 of A-Z a-z 0-9 . _ -)", rig->substr(0, 80)), "rig");
    }
  }
  return rig;
}

// NotFound naming "rig" unless the lab store knows the rig.
inline void require_rig(const lab::LabReader& r, const std::string& rig) {
  if (!r.has_rig(rig)) throw web::NotFound(fmt::format("rig '{}' is not in the lab store", rig), "rig");
}

// The run of rig, or NotFound naming "rig" (no such rig) or "id" (the rig has no such run).
inline storage::RunRecord require_run(const lab::LabReader& r, const std::string& rig, std::int64_t id) {
  auto run = r.get_run(rig, id);
  if (run) return std::move(*run);
  if (!r.has_rig(rig)) throw web::NotFound(fmt::format("rig '{}' is not in the lab store", rig), "rig");
  throw web::NotFound(fmt::format("run {} of rig '{}' does not exist", id, rig), "id");
}

// The routes of serve_units.cpp: /api/v1/units/{serial}, /api/v1/acceptances,
// /api/v1/rigs/{rig}/acceptances/{id}, /api/v1/fleet.
void add_unit_routes(web::Router& router, ReaderPool& pool);
// The route of serve_export.cpp: /api/v1/rigs/{rig}/runs/{id}/export.h5 (its worker connects
// with `conninfo`).
void add_export_routes(web::Router& router, ReaderPool& pool, const std::string& conninfo);
// The routes of serve_certificates.cpp: /api/v1/rigs/{rig}/acceptances/{id}/certificates and
// /api/v1/rigs/{rig}/certificates/{certificate_id}.json|html|pdf.
void add_certificate_routes(web::Router& router, ReaderPool& pool);
// The routes of serve_reports.cpp: /api/v1/rigs/{rig}/runs/{id}/report.json|html|csv.
void add_report_routes(web::Router& router, ReaderPool& pool);

}  // namespace fogrig::lab_api::detail
