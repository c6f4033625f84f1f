// lab-internal: what the files of lab::LabReader share (reader.cpp: runs, segments, events,
// results, streams, samples; reader_units.cpp: units and acceptances): its connection and mutex,
// and the parsing of the rig's stored JSON text.
#pragma once

#include <cstdint>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "lab/pg.hpp"
#include "lab/reader.hpp"

namespace fogrig::lab {
namespace reader_detail {

// The rig's JSON text of `column`; storage::StorageError (corrupt) naming the column when it does not parse.
nlohmann::json parse_json(const std::string& text, std::string_view column);
// An integer cell (0 when empty: NULL).
std::int64_t to_int(const std::string& s);

}  // namespace reader_detail

struct LabReader::Impl {
  // Connects, migrates an older store and checks it is a lab store (reader.cpp).
  Impl(const std::string& conninfo, PgTimeouts t);
  PgResult q(const std::string& sql, const std::vector<std::string>& params, std::string_view what) {
    return pg.exec_params(sql, params, what);
  }
  std::optional<storage::StreamInfo> stream(const std::string& rig, std::int64_t run, int stream);

  std::mutex mu;
  PgConnection pg;
};

}  // namespace fogrig::lab
