// libFuzzer target for the numeric CSV readers of `fogrig analyze … --input FILE.csv`
// (daq/csv_table.hpp). Differential, on every input:
//  * the stream reader (read_csv_table: 4 MiB blocks, the row fast paths) and the file reader
//    (read_csv_file: memory-mapped, lines counted, rows written in place, gaps closed) give the
//    same table — or both throw CsvError with the same message, line and column;
//  * the file reader with a column skipped gives the same table minus that column;
//  * every stored value is finite, and every column has rows() values.
// Run: fuzz_csv_reader fuzz/corpus/fuzz_csv_reader -max_total_time=60
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <sstream>
#include <string>

#include "daq/csv_table.hpp"

using namespace fogrig::daq;

namespace {
void check(bool ok) {
  if (!ok) std::abort();
}

struct Outcome {
  std::optional<CsvTable> table;
  std::string error;
  std::size_t line = 0;
  std::string column;
};

template <class F>
Outcome outcome(F&& read) {
  Outcome o;
  try {
    o.table = read();
  } catch (const CsvError& e) {
    o.error = e.what();
    o.line = e.line();
    o.column = e.column();
  }
  return o;
}

const std::string& scratch_file() {
  static const std::string path = [] {
    char tmpl[] = "/tmp/fuzz_csv_XXXXXX";
    const int fd = ::mkstemp(tmpl);
    if (fd >= 0) ::close(fd);
    return std::string(tmpl);
  }();
  return path;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const Outcome stream = outcome([&] {
    std::istringstream in(text);
    return read_csv_table(in);
  });
  const std::string& path = scratch_file();
  {
    std::FILE* f = std::fopen(path.c_str(), "wb");
    check(f != nullptr);
    check(std::fwrite(text.data(), 1, text.size(), f) == text.size());
    std::fclose(f);
  }
  const Outcome file = outcome([&] { return read_csv_file(path, 2); });
  check(stream.table.has_value() == file.table.has_value());
  if (!stream.table) {
    check(stream.error == file.error && stream.line == file.line && stream.column == file.column);
    return 0;
  }
  const CsvTable& t = *stream.table;
  check(t.names == file.table->names);
  check(t.columns == file.table->columns);
  for (const auto& c : t.columns) {
    check(c.size() == t.rows());
    for (const double v : c) check(std::isfinite(v));
  }
  if (!t.names.empty()) {
    const Outcome skipped = outcome([&] {
      return read_csv_file(path, CsvReadOptions{1, {t.names.front()}});
    });
    check(skipped.table.has_value());
    check(skipped.table->names.size() + 1 == t.names.size());
    for (std::size_t k = 1; k < t.names.size(); ++k) {
      check(skipped.table->names[k - 1] == t.names[k]);
      check(skipped.table->columns[k - 1] == t.columns[k]);
    }
  }
  return 0;
}
