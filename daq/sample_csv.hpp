// CSV form of a FOG sample stream (`fogrig acquire --out`, `fogrig replay --out`).
//
// Space unit, columns exactly: counter,time_us,g1_dps,g2_dps,g3_dps,g4_dps,t1_c,t2_c,t3_c,t4_c,status
//   counter  sample counter u16 as on the wire;  time_us  unit time tag u32, µs
//   gN_dps   rate in °/s = counts × 2⁻²¹, printed in the shortest decimal that parses back to
//            the same double; counts × 2⁻²¹ is exact in a double, so counts = value × 2²¹ exactly
//   tN_c     temperature in °C = counts / 256 (exact, same printing)
//   status   the unit status word as a decimal u16 (b15 all valid, b14 boot, b13 config mode,
//            b0 command-link error); per-gyro status bytes are not in the CSV
// Launch-vehicle unit, columns exactly:
//   counter,time_us,g1_dps,g2_dps,g3_dps,a1_mps2,a2_mps2,a3_mps2,t1_c,status
//   aN_mps2  acceleration in m/s² = counts × 2⁻²⁰ (exact in a double, same printing)
//   status   unit status byte << 8 | sensor status byte, as a decimal u16 (both wire bytes)
// Lines end with "\n". Not thread-safe; the Acquisition calls it from one strand.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <ostream>
#include <string>

#include "core/raw_sample.hpp"
#include "daq/acquisition.hpp"

namespace fogrig::daq {

inline constexpr const char* kSampleCsvHeader =
    "counter,time_us,g1_dps,g2_dps,g3_dps,g4_dps,t1_c,t2_c,t3_c,t4_c,status";

// One data row (no newline) of a space-unit sample, or of a sample of the given unit type.
std::string sample_csv_row(const core::RawSample& s);
std::string sample_csv_row(const core::RawSample& s, UnitType unit);

// The same rows, appended to a caller's buffer with no allocation per row (`fogrig export
// --format csv` of a 10 h segment: 7.2 M rows). The decimal of a count is the same every time, so
// each channel class (rates of one LSB, temperatures) memoises the text of the counts it met in
// a direct-mapped table (2.6 MB each); a miss formats with std::to_chars as above.
// One formatter per thread.
class SampleCsvFormatter {
 public:
  explicit SampleCsvFormatter(UnitType unit);
  ~SampleCsvFormatter();
  SampleCsvFormatter(const SampleCsvFormatter&) = delete;
  SampleCsvFormatter& operator=(const SampleCsvFormatter&) = delete;
  // Appends sample_csv_row(s, unit) and '\n'.
  void append_row(std::string& out, const core::RawSample& s);
  // The same row with the sample's index in front ("index,…\n", fogrig export's rows), written
  // at `at`, which must have kMaxIndexedRowBytes of room; returns the end of the row.
  char* write_indexed_row(char* at, const core::RawSample& s);
  // The most bytes write_indexed_row() writes (it copies each value's text as a whole slot).
  static constexpr std::size_t kMaxIndexedRowBytes = 512;

 private:
  struct Memo;
  UnitType unit_;
  std::unique_ptr<Memo> memo_;
};

// Writes the header and one row per sample. With a unit type the header is written on
// construction and a frame of another type throws; with std::nullopt (auto) the header of the
// first frame's type is written before its row, and finish() writes the space header when no
// frame came. Throws std::runtime_error when the stream fails or the unit type changes (the
// Acquisition then stops and rethrows it to its waiters).
class CsvSampleSink : public SampleSink {
 public:
  explicit CsvSampleSink(std::ostream& out, std::optional<UnitType> unit = UnitType::space);
  void on_unit(UnitType unit) override;
  void on_sample(const core::RawSample& s) override;
  // Writes the header if none was written yet (an empty stream).
  void finish();
  std::uint64_t rows() const { return rows_; }
  std::optional<UnitType> unit() const { return unit_; }

 private:
  void write_header();
  std::ostream& out_;
  std::optional<UnitType> unit_;
  bool header_ = false;
  std::uint64_t rows_ = 0;
};

}  // namespace fogrig::daq
