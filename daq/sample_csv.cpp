#include "daq/sample_csv.hpp"

#include <fmt/format.h>

#include <charconv>
#include <stdexcept>

#include "daq/fog_frame.hpp"
#include "daq/unit_driver.hpp"

namespace fogrig::daq {

namespace {
void append_shortest(std::string& out, double v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}
}  // namespace

std::string sample_csv_row(const core::RawSample& s) { return sample_csv_row(s, UnitType::space); }

std::string sample_csv_row(const core::RawSample& s, UnitType unit) {
  const UnitDriver& d = unit_driver(unit);
  std::string row;
  row.reserve(128);
  row += std::to_string(s.counter);
  row += ',';
  row += std::to_string(s.time_us);
  for (std::size_t c = 0; c < d.channels.size(); ++c) {
    row += ',';
    append_shortest(row, s.rate[c] * d.channels[c].lsb);
  }
  for (int t = 0; t < d.temps; ++t) {
    row += ',';
    append_shortest(row, s.temp[static_cast<std::size_t>(t)] * kTempLsbC);
  }
  row += ',';
  row += std::to_string(s.unit_status);
  return row;
}

CsvSampleSink::CsvSampleSink(std::ostream& out, std::optional<UnitType> unit) : out_(out), unit_(unit) {
  if (unit_) write_header();
}

void CsvSampleSink::write_header() {
  out_ << csv_header(unit_.value_or(UnitType::space)) << '\n';
  if (!out_) throw std::runtime_error("cannot write the CSV header");
  header_ = true;
}

void CsvSampleSink::on_unit(UnitType unit) {
  if (header_ && unit_ && *unit_ == unit) return;
  if (header_) {
    throw std::runtime_error(
        fmt::format("CSV: the line carries {} frames after {} rows of {} frames; one CSV "
                    "holds one unit type",
                    to_string(unit), rows_, to_string(unit_.value_or(UnitType::space))));
  }
  unit_ = unit;
  write_header();
}

void CsvSampleSink::on_sample(const core::RawSample& s) {
  if (!header_) write_header();
  out_ << sample_csv_row(s, unit_.value_or(UnitType::space)) << '\n';
  if (!out_) throw std::runtime_error("CSV write failed after " + std::to_string(rows_) + " rows");
  ++rows_;
}

void CsvSampleSink::finish() {
  if (!header_) write_header();
  out_.flush();
}

}  // namespace fogrig::daq
