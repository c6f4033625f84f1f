// Replay of a recorded byte capture (what `fogrig sim --record FILE` or a logger wrote from
// the serial line: the raw bytes, nothing else) through the same decoder and acquisition as a
// live link. Deterministic: the result depends only on the bytes.
#pragma once

#include <istream>
#include <string>

#include "daq/acquisition.hpp"
#include "daq/frame_decoder.hpp"

namespace fogrig::daq {

struct ReplayResult {
  DecoderStats decoder;
  AcquisitionStatus acquisition;
};

// Feeds the whole stream in chunks of `chunk_bytes` to a FrameDecoder and an Acquisition that
// delivers to `sink`. Throws std::runtime_error on a read error, or what the sink threw.
// The decoder auto-detects the unit type by its sync unless `decoder.unit` names one.
ReplayResult replay_capture(std::istream& in, SampleSink& sink, std::size_t chunk_bytes = 65536,
                            DecoderOptions decoder = {});

// The one-line JSON summary the CLI prints last:
// {"frames":…,"crc_errors":…,"sync_losses":…,"lost_samples":…,"status_faults":…,"bytes":…,"garbage_bytes":…,
//  "bit_replies":…}
std::string summary_json(const DecoderStats& s);

}  // namespace fogrig::daq
