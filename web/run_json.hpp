// JSON views of the storage records as the API serves them (docs/api/openapi.json schemas
// Run, RunSummary, Segment, Event, Result). Field names mirror the storage records; an unset
// time ("") and an unset sample index (-1) are null.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

#include "storage/acceptance_store.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "storage/unit_store.hpp"
#include "web/query.hpp"

namespace fogrig::web {

nlohmann::json run_json(const storage::RunRecord& r);          // everything
nlohmann::json run_summary_json(const storage::RunRecord& r);  // without params/plan/configs
nlohmann::json segment_json(const storage::SegmentRecord& s);
nlohmann::json event_json(const storage::EventRecord& e);
nlohmann::json result_json(const storage::ResultRecord& r);
nlohmann::json stream_json(const storage::StreamInfo& s);
// A unit as GET /api/v1/units lists it, and one of its runs as GET /api/v1/units/{serial} lists
// them (web/api_units.cpp).
nlohmann::json unit_json(const storage::UnitRecord& u);
nlohmann::json unit_run_json(const storage::RunUnitRecord& l);
// An acceptance as GET /api/v1/acceptances lists it (web/api_acceptances.cpp).
nlohmann::json acceptance_summary_json(const storage::AcceptanceRecord& a);
// A unit's acceptances, given newest first, as GET /api/v1/units/{serial} shows them:
// {"acceptances": [{id, created_at, spec {name, version}, outcome}], "requirements": [each
// (requirement, parameter) with its history, oldest first]} (web/api_acceptances.cpp).
nlohmann::json unit_acceptances_json(const std::vector<storage::AcceptanceRecord>& newest_first);
// The calibration file a ground-calibration result carries (its diagnostics.calibration), or
// nullptr for any other result.
const nlohmann::json* calibration_file_of(const storage::ResultRecord& r);

// The `status` query parameter of a run list (absent: nullopt); an unknown status is a
// BadRequest naming "status" and the statuses there are.
std::optional<storage::RunStatus> run_status_param(const Query& q);

}  // namespace fogrig::web
