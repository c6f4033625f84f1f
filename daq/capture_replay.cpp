#include "daq/capture_replay.hpp"

#include <fmt/format.h>

#include <stdexcept>
#include <vector>

namespace fogrig::daq {

ReplayResult replay_capture(std::istream& in, SampleSink& sink, std::size_t chunk_bytes,
                            DecoderOptions decoder_options) {
  if (chunk_bytes == 0) throw std::invalid_argument("replay: chunk_bytes must be > 0");
  FrameDecoder decoder(decoder_options);
  Acquisition acq(sink, AcquisitionOptions{.rate_hz = 0.0});
  std::vector<std::uint8_t> buf(chunk_bytes);
  while (in) {
    in.read(reinterpret_cast<char*>(buf.data()), static_cast<std::streamsize>(buf.size()));
    const auto n = static_cast<std::size_t>(in.gcount());
    if (n == 0) break;
    decoder.feed(std::span<const std::uint8_t>(buf.data(), n),
                 [&acq](const FogFrame& f) { acq.on_frame(f); });
    acq.wait_for_samples(0, std::chrono::milliseconds(0));  // rethrows a sink error at once
  }
  if (in.bad()) throw std::runtime_error("replay: read error on the capture");
  return {decoder.stats(), acq.status()};
}

std::string summary_json(const DecoderStats& s) {
  return fmt::format(
      R"({{"frames":{},"crc_errors":{},"sync_losses":{},"lost_samples":{},"status_faults":{},"bytes":{},"garbage_bytes":{},"bit_replies":{},"identity_replies":{}}})",
      s.frames, s.crc_errors, s.sync_losses, s.lost_samples, s.status_faults, s.bytes, s.garbage_bytes,
      s.bit_replies, s.identity_replies);
}

}  // namespace fogrig::daq
