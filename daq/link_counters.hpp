// The counters of one IMU link, typed: what the decoder has counted on the line, by value.
// The engine's link-error suspender reads them (frames, crc_errors, lost_samples); GET
// /api/v1/rig shows them with the line's state.
//
// to_json() writes them under their API names ("frames", "crc_errors", …, docs/api.md); the
// same names as the fields. to_json(LinkStats) is a unit's link object of GET /api/v1/rig
// (the counters, the line's state and its last BIT reply); to_json(BitReply) the BIT reply the
// daemon publishes. Pure values; no threads.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>

namespace fogrig::daq {

// Light to include (the engine's recorder interface does): the types it serialises are declared
// in daq/frame_decoder.hpp, daq/serial_link.hpp and daq/fog_frame.hpp.
struct DecoderStats;
struct LinkStats;
struct BitReply;

struct LinkCounters {
  std::uint64_t frames = 0;         // sample frames decoded
  std::uint64_t bytes = 0;          // bytes received
  std::uint64_t garbage_bytes = 0;  // bytes outside any valid frame
  std::uint64_t sync_losses = 0;
  std::uint64_t crc_errors = 0;
  std::uint64_t lost_samples = 0;  // counter gaps: samples the unit sent and the line lost
  std::uint64_t status_faults = 0;
  std::uint64_t bit_replies = 0;

  static LinkCounters of(const DecoderStats& d);
  nlohmann::json to_json() const;
  bool operator==(const LinkCounters&) const = default;
};

nlohmann::json to_json(const BitReply& r);
nlohmann::json to_json(const LinkStats& s);

}  // namespace fogrig::daq
