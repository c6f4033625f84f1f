// Test support (tests and benches only, target fogrig::daq_testing): synthetic FOG byte streams
// with known defects, for decoder tests, replay captures, the fuzz corpus and the bench.
// Deterministic for a given seed on every platform (mt19937_64 with no std distributions).
//
// The expected DecoderStats are derived from the finished byte stream by definition, not by
// simulating the decoder: with A the set of intended good frames (all others are damaged) and
// L the unit's frame length (44 space, 42 launch vehicle),
//   frames       = |A|,   garbage_bytes = bytes − L·|A|   (the stream ends on a good frame),
//   sync_losses  = frames of A not directly followed by another frame of A (except the last),
//                  BIT replies in between being transparent (a BIT reply is not a sync loss),
//   bit_replies  = BIT replies inserted;  identity_replies = identity replies inserted;
//   frame_bytes  = L·|A| + 28·bit_replies + 44·identity_replies (replies are transparent too),
//   crc_errors   = occurrences of a full sync (FE 81 FF 5A, 5B, the BIT reply's 5C or the
//                  identity reply's 5D: an
//                  auto-detecting decoder checks each) that do not start or lie inside a frame
//                  of A (a hunting decoder checks each one and its CRC fails),
//   lost_samples = Σ (counter − previous − 1) mod 2¹⁶ over A,  status_faults = faulty frames of A.
#pragma once

#include <cstdint>
#include <vector>

#include "daq/fog_frame.hpp"
#include "daq/frame_decoder.hpp"

namespace fogrig::daq::testing {

struct SyntheticStreamOptions {
  UnitType unit = UnitType::space;
  std::uint64_t seed = 1;
  int frames = 1000;  // frames the unit emits (the counter advances for each)
  std::uint16_t first_counter = 0;
  std::uint32_t first_time_us = 0;
  std::uint32_t period_us = 5000;  // 200 Hz
  // Per emitted frame, independent probabilities of each defect:
  double garbage_prob = 0.0;  // 1..max_garbage random bytes before the frame
  int max_garbage = 64;
  double drop_prob = 0.0;             // frame never sent (a gap)
  double corrupt_payload_prob = 0.0;  // one byte of 4..43 altered: CRC fails
  double corrupt_sync_prob = 0.0;     // one byte of the sync altered
  double truncate_prob = 0.0;         // only the first 1..43 bytes are sent
  double fake_sync_prob = 0.0;        // a rate field holds the unit's sync
  double fault_prob = 0.0;            // a gyro or unit status fault bit set
  double bit_prob = 0.0;              // an intact BIT reply frame follows the frame (not the last)
  double id_prob = 0.0;               // an intact identity reply follows (after a BIT reply, if any)
  // Rates drawn uniformly in ±rate_span_counts around rate_mean_counts.
  std::int32_t rate_mean_counts = 0;
  std::int32_t rate_span_counts = 1 << 20;
};

struct SyntheticStream {
  std::vector<std::uint8_t> bytes;
  std::vector<FogFrame> frames;    // the frames a correct decoder returns, in order
  DecoderStats expected;           // the counts a correct decoder reports after all bytes
  std::vector<BitReply> bits;      // the BIT replies, in order
  std::vector<IdentityReply> ids;  // the identity replies, in order
};

SyntheticStream make_synthetic_stream(const SyntheticStreamOptions& options);

// A healthy frame with the given counter, as the emulator would send it.
FogFrame make_healthy_frame(std::uint16_t counter, std::uint32_t time_us, std::int32_t rate_counts = 0);
// The same for the launch-vehicle unit (3 gyros at rate_counts + g, accelerometers at 1 g on a3).
FogFrame make_healthy_lv_frame(std::uint16_t counter, std::uint32_t time_us, std::int32_t rate_counts = 0);

}  // namespace fogrig::daq::testing
