// A small, fast reader for numeric CSV tables: a header row of column names, then one number
// per cell. Used by `fogrig analyze … --input FILE.csv` (7.2 M rows × 5 columns in well under a
// second): the stream is read in 4 MiB blocks (a file: memory-mapped, in parallel chunks); plain
// rows of plain decimals take a branch-light exact path (digits read eight at a time), anything
// else a general per-cell parser with std::from_chars — the same doubles either way.
//
// Format: fields separated by ',' (or ';' / tab, detected from the header line); lines end in
// "\n" or "\r\n"; blank lines and lines starting with '#' are skipped; leading/trailing spaces
// around a cell are allowed. Every data row must have exactly as many cells as the header.
// Errors throw CsvError, whose message names the line (1-based, as an editor shows it) and the
// column (its header name) of the offending cell. Not thread-safe per stream; no other state.
#pragma once

#include <cstddef>
#include <istream>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace fogrig::daq {

class CsvError : public std::runtime_error {
 public:
  // What went wrong: the file could not be opened (missing, no permission), it is not a
  // regular file, reading or mapping it failed, or its content is not a valid table.
  enum class Kind { cannot_open, not_a_file, read_failed, bad_content };

  CsvError(const std::string& message, std::size_t line, std::string column, Kind kind = Kind::bad_content)
      : std::runtime_error(message), line_(line), column_(std::move(column)), kind_(kind) {}
  std::size_t line() const { return line_; }             // 0 when not about a particular line
  const std::string& column() const { return column_; }  // empty when not about a column
  Kind kind() const { return kind_; }

 private:
  std::size_t line_;
  std::string column_;
  Kind kind_;
};

// std::allocator, except that a value-less construct (resize, the size constructor) leaves a
// double uninitialised: the reader writes every element, so a 58 MB column is neither cleared
// twice nor first touched by one thread for all.
template <class T>
struct UninitializedAllocator : std::allocator<T> {
  template <class U>
  struct rebind {
    using other = UninitializedAllocator<U>;
  };
  UninitializedAllocator() = default;
  template <class U>
  UninitializedAllocator(const UninitializedAllocator<U>& /*other*/) noexcept {
  }  // NOLINT(google-explicit-constructor)
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};
using CsvColumn = std::vector<double, UninitializedAllocator<double>>;

struct CsvTable {
  std::vector<std::string> names;  // header cells, trimmed (the kept columns only)
  std::vector<CsvColumn> columns;  // columns[k][row], same order as names

  std::size_t rows() const { return columns.empty() ? 0 : columns.front().size(); }
  // Index of the column with this name, or npos.
  std::size_t find(const std::string& name) const;
  static constexpr std::size_t npos = static_cast<std::size_t>(-1);
};

// Reads the whole stream. Throws CsvError (no header, duplicate or empty column name, wrong
// cell count, a cell that is not a finite number).
CsvTable read_csv_table(std::istream& in);
struct CsvReadOptions {
  int threads = 0;                // 0 = one per core, at most 8; files under 4 MiB use one
  std::vector<std::string> skip;  // columns checked like the others but not kept (e.g. "t_s")
};
// The same for a file, memory-mapped and parsed in parallel chunks, each written straight into
// its rows of the result (the lines of each chunk are counted first). Same table and the same
// errors (first bad line in file order) as read_csv_table, minus the skipped columns; also throws
// CsvError when the file cannot be opened.
CsvTable read_csv_file(const std::string& path, const CsvReadOptions& options);
inline CsvTable read_csv_file(const std::string& path, int threads = 0) {
  return read_csv_file(path, CsvReadOptions{threads, {}});
}

}  // namespace fogrig::daq
