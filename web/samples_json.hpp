// The body of GET …/samples (docs/api.md "Samples") from any sample source: the rig's
// SampleReader or the lab store's reader, so both answer the same query with the same JSON.
//
// parse_samples_query() checks the query (keys stream, channel, from, to, max_points, unit) and
// throws BadRequest naming the field; samples_json() resolves the channel in the stream's
// layout (BadRequest "channel"), picks the unit (BadRequest "unit"), calls `decimate` (the
// source's decimated read of that channel over [from, to], clamped by the source) and builds the
// JSON. Pure: no I/O of its own.
#pragma once

#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "storage/sample_store.hpp"
#include "web/query.hpp"

namespace fogrig::web {

struct SamplesQuery {
  int stream = 0;
  int max_points = 1000;
  std::optional<std::int64_t> from, to;
};

SamplesQuery parse_samples_query(const Query& q);

using DecimateFn = std::function<std::vector<storage::DecimatedPoint>(
    const std::string& channel, std::int64_t from, std::int64_t to, int max_points)>;

nlohmann::json samples_json(std::int64_t run, const Query& q, const SamplesQuery& sq,
                            const storage::StreamInfo& info, const DecimateFn& decimate);

}  // namespace fogrig::web
