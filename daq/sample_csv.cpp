#include "daq/sample_csv.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <vector>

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

// Direct-mapped memo of the decimal text of count × lsb, one table per LSB class.
struct SampleCsvFormatter::Memo {
  struct Entry {
    std::int64_t key = std::numeric_limits<std::int64_t>::min();  // the count; min = empty
    std::uint8_t len = 0;
    char text[31]{};
  };
  static constexpr std::size_t kTextBytes = sizeof(Entry::text);
  static constexpr std::size_t kRateSlots = 1 << 16;
  struct Table {
    double lsb = 0.0;
    std::vector<Entry> slots;
  };
  std::vector<Table> rates;                                // one per distinct rate LSB of the unit's channels
  std::vector<int> table_of;                               // rate channel → its table
  std::vector<Entry> temps = std::vector<Entry>(1 << 16);  // every int16 count has its own slot

  static void put(std::string& out, Entry& e, std::int64_t count, double value) {
    if (e.key != count) {
      const auto r = std::to_chars(e.text, e.text + sizeof e.text, value);
      e.len = static_cast<std::uint8_t>(r.ptr - e.text);
      e.key = count;
    }
    out.append(e.text, e.len);
  }
  // The same into a raw buffer with kTextBytes of room: the whole slot is copied (a fixed-size
  // copy, no branch on the length), the pointer moves by the text's length.
  static char* put(char* at, Entry& e, std::int64_t count, double value) {
    if (e.key != count) {
      const auto r = std::to_chars(e.text, e.text + sizeof e.text, value);
      e.len = static_cast<std::uint8_t>(r.ptr - e.text);
      e.key = count;
    }
    std::memcpy(at, e.text, kTextBytes);
    return at + e.len;
  }
};

SampleCsvFormatter::SampleCsvFormatter(UnitType unit) : unit_(unit), memo_(std::make_unique<Memo>()) {
  for (const auto& ch : unit_driver(unit).channels) {
    int t = -1;
    for (std::size_t k = 0; k < memo_->rates.size(); ++k)
      if (memo_->rates[k].lsb == ch.lsb) t = static_cast<int>(k);
    if (t < 0) {
      t = static_cast<int>(memo_->rates.size());
      memo_->rates.push_back({ch.lsb, std::vector<Memo::Entry>(Memo::kRateSlots)});
    }
    memo_->table_of.push_back(t);
  }
}
SampleCsvFormatter::~SampleCsvFormatter() = default;

void SampleCsvFormatter::append_row(std::string& out, const core::RawSample& s) {
  const UnitDriver& d = unit_driver(unit_);
  char buf[24];
  auto put_int = [&](auto v) {
    const auto r = std::to_chars(buf, buf + sizeof buf, v);
    out.append(buf, r.ptr);
  };
  put_int(s.counter);
  out += ',';
  put_int(s.time_us);
  for (std::size_t c = 0; c < d.channels.size(); ++c) {
    out += ',';
    Memo::Table& t = memo_->rates[static_cast<std::size_t>(memo_->table_of[c])];
    const std::int32_t k = s.rate[c];
    Memo::put(out, t.slots[static_cast<std::uint32_t>(k) & (Memo::kRateSlots - 1)], k, k * t.lsb);
  }
  for (int i = 0; i < d.temps; ++i) {
    out += ',';
    const std::int16_t k = s.temp[static_cast<std::size_t>(i)];
    Memo::put(out, memo_->temps[static_cast<std::uint16_t>(k)], k, k * kTempLsbC);
  }
  out += ',';
  put_int(s.unit_status);
  out += '\n';
}

char* SampleCsvFormatter::write_indexed_row(char* at, const core::RawSample& s) {
  const UnitDriver& d = unit_driver(unit_);
  auto put_int = [&](auto v) { at = std::to_chars(at, at + 24, v).ptr; };
  put_int(s.index);
  *at++ = ',';
  put_int(s.counter);
  *at++ = ',';
  put_int(s.time_us);
  for (std::size_t c = 0; c < d.channels.size(); ++c) {
    *at++ = ',';
    Memo::Table& t = memo_->rates[static_cast<std::size_t>(memo_->table_of[c])];
    const std::int32_t k = s.rate[c];
    at = Memo::put(at, t.slots[static_cast<std::uint32_t>(k) & (Memo::kRateSlots - 1)], k, k * t.lsb);
  }
  for (int i = 0; i < d.temps; ++i) {
    *at++ = ',';
    const std::int16_t k = s.temp[static_cast<std::size_t>(i)];
    at = Memo::put(at, memo_->temps[static_cast<std::uint16_t>(k)], k, k * kTempLsbC);
  }
  *at++ = ',';
  put_int(s.unit_status);
  *at++ = '\n';
  return at;
}

static_assert(SampleCsvFormatter::kMaxIndexedRowBytes >=
                  4 * 24 + (core::kMaxRateChannels + core::kMaxTempChannels) * 32 + 16,
              "a row: 4 integers (24 bytes of room each), its values (a 32-byte slot each), 13 separators");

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
