#include "daq/csv_table.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>
#include <string_view>
#include <thread>

#if defined(__SSE2__) && defined(__x86_64__)
#include <emmintrin.h>
#endif

namespace fogrig::daq {

std::size_t CsvTable::find(const std::string& name) const {
  for (std::size_t k = 0; k < names.size(); ++k)
    if (names[k] == name) return k;
  return npos;
}

namespace {

constexpr std::size_t kBlock = 4u << 20;

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r'; }

std::string_view trim(std::string_view s, char sep) {
  while (!s.empty() && is_space(s.front()) && s.front() != sep) s.remove_prefix(1);
  while (!s.empty() && is_space(s.back()) && s.back() != sep) s.remove_suffix(1);
  return s;
}

bool skippable(std::string_view line) {
  std::size_t i = 0;
  while (i < line.size() && is_space(line[i])) ++i;
  return i == line.size() || line[i] == '#';
}

std::string quote(std::string_view s) {
  if (s.size() > 40) return "'" + std::string(s.substr(0, 40)) + "…'";
  return "'" + std::string(s) + "'";
}

// Eight ASCII bytes (first character in the lowest byte) → the number of leading decimal digits
// (0…8) and their value. Bytes after the first non-digit may be anything.
__attribute__((always_inline)) inline int leading_digits8(std::uint64_t v, std::uint64_t& value) {
  const std::uint64_t y = v ^ 0x3030303030303030ULL;  // digits become bytes 0…9
  // A byte is a digit iff its high nibble is 0 and adding 6 leaves it 0. A carry out of a
  // non-digit byte can only disturb the bytes after it, which are not counted.
  const std::uint64_t bad = (y | (y + 0x0606060606060606ULL)) & 0xF0F0F0F0F0F0F0F0ULL;
  const int n = bad == 0 ? 8 : __builtin_ctzll(bad) / 8;
  if (n == 0) return 0;
  // Keep the n digits, shifted to the top: the freed low bytes read as leading zero digits.
  std::uint64_t d = y << (8 * (8 - n));
  d = d * 10 + (d >> 8);  // pairs
  d = (((d & 0x000000FF000000FFULL) * (100 + (1000000ULL << 32))) +
       (((d >> 16) & 0x000000FF000000FFULL) * (1 + (10000ULL << 32)))) >>
      32;
  value = d;
  return n;
}

// Appends the decimal digits at p (< e) to mantissa; returns the end of the run. Bytes up to
// `limit` (≥ e) may be read. Returns nullptr when the mantissa would pass 2^53.
__attribute__((always_inline)) inline const char* digit_run(const char* p, const char* e, const char* limit,
                                                            std::uint64_t& mantissa, int& count) {
  static constexpr std::uint64_t kPow10[] = {1, 10, 100, 1000, 10000, 100000, 1000000, 10000000, 100000000};
  constexpr std::uint64_t kMaxExact = 1ULL << 53;
  while (limit - p >= 8 && mantissa < 10000000000ULL) {  // < 10^10: no overflow below
    std::uint64_t v = 0;
    std::memcpy(&v, p, 8);
    std::uint64_t value = 0;
    int n = leading_digits8(v, value);
    if (n > e - p) {  // digits past the end of the line do not count
      n = static_cast<int>(e - p);
      if (n == 0) return p;
      std::memcpy(&v, p, 8);
      v = (v & ((1ULL << (8 * n)) - 1)) | (0x2C2C2C2C2C2C2C2CULL << (8 * n));  // ',' after the run
      leading_digits8(v, value);
    }
    mantissa = mantissa * kPow10[n] + value;
    count += n;
    p += n;
    if (n < 8 || p == e) return mantissa > kMaxExact ? nullptr : p;
  }
  while (p < e && *p >= '0' && *p <= '9') {
    if (mantissa > kMaxExact) return nullptr;
    mantissa = mantissa * 10 + static_cast<std::uint64_t>(*p - '0');
    ++count;
    ++p;
  }
  return mantissa > kMaxExact ? nullptr : p;
}

// Clinger's fast path: a decimal whose digits form an integer ≤ 2^53 with a power of ten ≤ 22
// is one exact integer over one exact power of ten, so a single IEEE division is correctly
// rounded — the same double as std::from_chars, several times faster (the digits are read
// eight at a time). Anything else returns nullptr and the caller falls back to from_chars.
const char* parse_fast(const char* p, const char* e, const char* limit, double& out) {
  static constexpr double kPow10[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                      1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};
  bool negative = false;
  if (p < e && *p == '-') {
    negative = true;
    ++p;
  }
  std::uint64_t mantissa = 0;
  int int_digits = 0, frac_digits = 0;
  p = digit_run(p, e, limit, mantissa, int_digits);
  if (p == nullptr) return nullptr;
  if (p < e && *p == '.') {
    p = digit_run(p + 1, e, limit, mantissa, frac_digits);
    if (p == nullptr) return nullptr;
  }
  if (int_digits == 0 && frac_digits == 0) return nullptr;
  if (p < e && (*p == 'e' || *p == 'E')) return nullptr;  // exponents: leave to from_chars
  if (frac_digits > 22) return nullptr;
  const double v = static_cast<double>(mantissa);  // exact: ≤ 2^53
  out = negative ? -(v / kPow10[frac_digits]) : v / kPow10[frac_digits];
  return p;
}

// Large column vectors (7.2 M rows = 58 MB each) are fresh mappings; with 4 KiB pages their
// first touch costs ~50 ms of page faults each on the development VM. Transparent huge pages
// (madvise mode, the Debian default) cut that ~4×; a hint only, errors ignored.
void advise_huge_pages(const void* data, std::size_t bytes) {
  constexpr std::uintptr_t kHuge = 2u << 20;
  if (bytes < 4 * kHuge) return;
  const auto b = (reinterpret_cast<std::uintptr_t>(data) + kHuge - 1) & ~(kHuge - 1);
  const auto e = (reinterpret_cast<std::uintptr_t>(data) + bytes) & ~(kHuge - 1);
  if (e > b) ::madvise(reinterpret_cast<void*>(b), e - b, MADV_HUGEPAGE);
}

// The common row, fast: ncol cells of [-]d…d[.d…d] (1…7 integer and 0…7 fraction digits),
// separated by sep, ending in "\n" or "\r\n" before `e`. Digits are read eight at a time
// (SWAR), the value is one exact integer over an exact power of ten (Clinger: correctly
// rounded, the same double as from_chars), with no data-dependent branch on the digit counts.
// Bytes up to `limit` (≥ e) may be read. Returns the start of the next line with vals[0…ncol)
// filled, or nullptr for anything else (blank, comment, spaces, '+', exponents, long numbers,
// errors) — the general parser then handles the line and words its errors.
const char* fast_row(const char* p, const char* e, const char* limit, char sep, std::size_t ncol,
                     double* vals) {
  static constexpr double kPow10[] = {1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7};
  static constexpr std::uint64_t kPow10i[] = {1, 10, 100, 1000, 10000, 100000, 1000000, 10000000};
  for (std::size_t k = 0; k < ncol; ++k) {
    if (limit - p < 24) return nullptr;
    const bool negative = *p == '-';
    p += negative;
    std::uint64_t w = 0, whole = 0, frac = 0;
    std::memcpy(&w, p, 8);
    const int n1 = leading_digits8(w, whole);
    if (n1 == 0 || n1 == 8) return nullptr;
    const char* q = p + n1;
    double v = static_cast<double>(whole);
    if (*q == '.') {
      std::memcpy(&w, q + 1, 8);
      const int n2 = leading_digits8(w, frac);
      if (n2 == 0 || n2 == 8) return nullptr;
      v = static_cast<double>(whole * kPow10i[n2] + frac) / kPow10[n2];  // < 10^14: exact
      q += 1 + n2;
    }
    vals[k] = negative ? -v : v;
    if (q >= e) return nullptr;
    if (k + 1 < ncol) {
      if (*q != sep) return nullptr;
      p = q + 1;
    } else {
      if (*q == '\r') ++q;
      if (q >= e || *q != '\n') return nullptr;
      p = q + 1;
    }
  }
  return p;
}

class Parser {
 public:
  explicit Parser(CsvTable& t) : t_(t) {}
  // A parser for data rows only, under a header already read (t.names set) with separator sep.
  Parser(CsvTable& t, char sep) : t_(t), sep_(sep) { t_.columns.resize(t_.names.size()); }
  char separator() const { return sep_; }
  // Bytes up to `end` (past the line being parsed) may be read: lets the digits be read eight
  // at a time near the end of a line. Null: only the line itself.
  void set_readable_end(const char* end) { readable_end_ = end; }

  void line(std::string_view text, std::size_t line_no) {
    if (!text.empty() && text.back() == '\r') text.remove_suffix(1);
    if (skippable(text)) return;
    if (t_.names.empty()) {
      header(text, line_no);
      return;
    }
    row(text, line_no);
  }

  // Reserves every column for about `rows` values (a hint; growth still works past it).
  void reserve(std::size_t rows) {
    for (auto& c : t_.columns) {
      c.reserve(rows);
      advise_huge_pages(c.data(), c.capacity() * sizeof(double));
    }
  }

  // Parses the line at p (ending before e) on the fast path; returns the start of the next
  // line, or nullptr (nothing stored) when the line needs the general parser.
  const char* try_fast(const char* p, const char* e, const char* limit) {
    const std::size_t ncol = t_.columns.size();
    if (ncol == 0 || ncol > kFastMaxColumns) return nullptr;
    double vals[kFastMaxColumns];
    const char* next = fast_row(p, e, limit, sep_, ncol, vals);
    if (next == nullptr) return nullptr;
    store(vals);
    return next;
  }

  // Rows go straight to out[k][0…capacity) (k over the header's columns; nullptr: the column
  // is checked but not kept) instead of being appended to the table's columns.
  void set_output(std::vector<double*> out, std::size_t capacity) {
    out_ = std::move(out);
    capacity_ = capacity;
    direct_ = true;
  }
  std::size_t rows_written() const { return written_; }

  void finish() const {
    if (t_.names.empty()) throw CsvError("csv: no header row (expected column names, e.g. t_s,g1,g2)", 0, "");
  }

 private:
  void header(std::string_view text, std::size_t line_no) {
    sep_ = ',';
    if (text.find(',') == std::string_view::npos) {
      if (text.find(';') != std::string_view::npos)
        sep_ = ';';
      else if (text.find('\t') != std::string_view::npos)
        sep_ = '\t';
    }
    std::size_t start = 0;
    while (true) {
      std::size_t end = text.find(sep_, start);
      if (end == std::string_view::npos) end = text.size();
      std::string name(trim(text.substr(start, end - start), sep_));
      if (name.size() >= 2 && name.front() == '"' && name.back() == '"')
        name = name.substr(1, name.size() - 2);
      if (name.empty())
        throw CsvError("csv: line " + std::to_string(line_no) + ": header column " +
                           std::to_string(t_.names.size() + 1) + " has no name",
                       line_no, "");
      if (t_.find(name) != CsvTable::npos)
        throw CsvError("csv: line " + std::to_string(line_no) + ": duplicate column name '" + name + "'",
                       line_no, name);
      t_.names.push_back(std::move(name));
      if (end == text.size()) break;
      start = end + 1;
    }
    t_.columns.resize(t_.names.size());
  }

  __attribute__((always_inline)) void store(const double* vals) {
    const std::size_t ncol = t_.names.size();
    if (direct_) {
      if (written_ >= capacity_) throw std::logic_error("csv: more rows than the lines counted");
      for (std::size_t k = 0; k < ncol; ++k)
        if (out_[k] != nullptr) out_[k][written_] = vals[k];
    } else {
      for (std::size_t k = 0; k < ncol; ++k) t_.columns[k].push_back(vals[k]);
    }
    ++written_;
  }

  void row(std::string_view text, std::size_t line_no) {
    const char* p = text.data();
    const char* const e = p + text.size();
    const std::size_t ncol = t_.names.size();
    row_.resize(ncol);
    for (std::size_t k = 0; k < ncol; ++k) {
      while (p < e && (*p == ' ' || (*p == '\t' && sep_ != '\t'))) ++p;
      const char* cell = p;
      if (p < e && *p == '+') ++p;
      double v = 0.0;
      std::errc ec{};
      if (const char* fast =
              parse_fast(p, e, readable_end_ != nullptr && readable_end_ > e ? readable_end_ : e, v);
          fast != nullptr) {
        p = fast;
      } else {
        const auto r = std::from_chars(p, e, v);
        p = r.ptr;
        ec = r.ec;
      }
      while (p < e && (*p == ' ' || (*p == '\t' && sep_ != '\t'))) ++p;
      const bool at_end = (p == e);
      const bool at_sep = (!at_end && *p == sep_);
      if (ec != std::errc{} || !std::isfinite(v) || !(at_end || at_sep)) {
        const char* cell_end = cell;
        while (cell_end < e && *cell_end != sep_) ++cell_end;
        const std::string_view bad =
            trim(std::string_view(cell, static_cast<std::size_t>(cell_end - cell)), sep_);
        throw CsvError("csv: line " + std::to_string(line_no) + ", column '" + t_.names[k] + "': " +
                           (bad.empty() ? std::string("empty cell") : quote(bad) + " is not a finite number"),
                       line_no, t_.names[k]);
      }
      if (k + 1 < ncol) {
        if (!at_sep)
          throw CsvError("csv: line " + std::to_string(line_no) + ": " + std::to_string(k + 1) +
                             " cells, the header has " + std::to_string(ncol),
                         line_no, t_.names[k]);
        ++p;
      } else if (!at_end) {
        throw CsvError("csv: line " + std::to_string(line_no) + ": more cells than the " +
                           std::to_string(ncol) + " header columns",
                       line_no, "");
      }
      row_[k] = v;
    }
    store(row_.data());
  }

  static constexpr std::size_t kFastMaxColumns = 64;
  CsvTable& t_;
  char sep_ = ',';
  const char* readable_end_ = nullptr;
  std::vector<double> row_;  // the general parser's cells of one row
  bool direct_ = false;
  std::vector<double*> out_;
  std::size_t capacity_ = 0;
  std::size_t written_ = 0;
};

}  // namespace

namespace {

// The '\n' bytes in [p, e): 16 bytes a step (SSE2), at memory speed — the per-line memchr loop
// cost a tenth of the whole read.
std::size_t count_lines(const char* p, const char* e) {
  std::size_t n = 0;
#if defined(__SSE2__) && defined(__x86_64__)
  const __m128i newline = _mm_set1_epi8('\n');
  while (e - p >= 16) {
    // Up to 255 steps per round: each byte lane counts its matches (cmpeq is −1 per match).
    const std::size_t steps = std::min<std::size_t>(static_cast<std::size_t>(e - p) / 16, 255);
    __m128i lanes = _mm_setzero_si128();
    for (std::size_t i = 0; i < steps; ++i, p += 16)
      lanes =
          _mm_sub_epi8(lanes, _mm_cmpeq_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(p)), newline));
    const __m128i sums = _mm_sad_epu8(lanes, _mm_setzero_si128());
    n += static_cast<std::size_t>(_mm_cvtsi128_si64(sums)) +
         static_cast<std::size_t>(_mm_cvtsi128_si64(_mm_unpackhi_epi64(sums, sums)));
  }
#endif
  for (; p < e; ++p) n += *p == '\n';
  return n;
}

// Parses the data rows in [p, e) (whole lines) under `names` straight into out[k][0…capacity)
// (nullptr: not kept); line numbers start after `first_line`. Returns the rows written.
std::size_t parse_rows_into(const std::vector<std::string>& names, char sep, const char* p, const char* e,
                            const char* readable_end, std::size_t first_line, std::vector<double*> out,
                            std::size_t capacity) {
  CsvTable t;
  t.names = names;
  Parser parser(t, sep);
  parser.set_readable_end(readable_end);
  parser.set_output(std::move(out), capacity);
  std::size_t line_no = first_line;
  while (p < e) {
    ++line_no;
    if (const char* next = parser.try_fast(p, e, readable_end); next != nullptr) {
      p = next;
      continue;
    }
    const void* nl = std::memchr(p, '\n', static_cast<std::size_t>(e - p));
    const char* end = nl != nullptr ? static_cast<const char*>(nl) : e;
    parser.line(std::string_view(p, static_cast<std::size_t>(end - p)), line_no);
    p = end + 1;
  }
  return parser.rows_written();
}

class MappedFile {
 public:
  explicit MappedFile(const std::string& path) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0)
      throw CsvError("csv: cannot open '" + path + "': " + std::strerror(errno), 0, "",
                     CsvError::Kind::cannot_open);
    struct stat st {};
    if (::fstat(fd_, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd_);
      throw CsvError("csv: '" + path + "' is not a regular file", 0, "", CsvError::Kind::not_a_file);
    }
    size_ = static_cast<std::size_t>(st.st_size);
    if (size_ > 0) {
      void* m = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd_, 0);
      if (m == MAP_FAILED) {
        ::close(fd_);
        throw CsvError("csv: cannot map '" + path + "': " + std::strerror(errno), 0, "",
                       CsvError::Kind::read_failed);
      }
      ::madvise(m, size_, MADV_SEQUENTIAL | MADV_WILLNEED);
      data_ = static_cast<const char*>(m);
    }
  }
  ~MappedFile() {
    if (data_ != nullptr) ::munmap(const_cast<char*>(data_), size_);
    ::close(fd_);
  }
  MappedFile(const MappedFile&) = delete;
  MappedFile& operator=(const MappedFile&) = delete;
  const char* data() const { return data_; }
  std::size_t size() const { return size_; }

 private:
  int fd_ = -1;
  const char* data_ = nullptr;
  std::size_t size_ = 0;
};

}  // namespace

CsvTable read_csv_file(const std::string& path, const CsvReadOptions& options) {
  const MappedFile file(path);
  const char* const begin = file.data();
  const char* const end = begin + file.size();
  // The header: the first line that is not blank or a comment.
  CsvTable head;
  Parser header_parser(head);
  const char* p = begin;
  std::size_t line_no = 0;
  while (p < end && head.names.empty()) {
    const void* nl = std::memchr(p, '\n', static_cast<std::size_t>(end - p));
    const char* e = nl != nullptr ? static_cast<const char*>(nl) : end;
    header_parser.line(std::string_view(p, static_cast<std::size_t>(e - p)), ++line_no);
    p = e + 1;
  }
  header_parser.finish();
  const std::size_t ncol = head.names.size();
  std::vector<bool> keep(ncol);
  CsvTable t;
  for (std::size_t k = 0; k < ncol; ++k) {
    keep[k] = std::find(options.skip.begin(), options.skip.end(), head.names[k]) == options.skip.end();
    if (keep[k]) t.names.push_back(head.names[k]);
  }
  t.columns.resize(t.names.size());
  if (p >= end) return t;
  const char sep = header_parser.separator();
  // Cut the rows into one chunk per thread at line ends.
  int threads = options.threads;
  if (threads <= 0) threads = static_cast<int>(std::clamp(std::thread::hardware_concurrency(), 1u, 8u));
  constexpr std::size_t kMinChunk = 4u << 20;  // small files: one thread
  const auto bytes = static_cast<std::size_t>(end - p);
  const std::size_t nt = std::clamp<std::size_t>(bytes / kMinChunk, 1, static_cast<std::size_t>(threads));
  std::vector<const char*> cuts{p};
  for (std::size_t k = 1; k < nt; ++k) {
    const char* c = std::max(cuts.back(), p + bytes * k / nt);
    const void* nl = std::memchr(c, '\n', static_cast<std::size_t>(end - c));
    cuts.push_back(nl != nullptr ? static_cast<const char*>(nl) + 1 : end);
  }
  cuts.push_back(end);
  auto in_parallel = [nt](auto&& job) {
    std::vector<std::thread> pool;
    for (std::size_t k = 1; k < nt; ++k) pool.emplace_back([&job, k] { job(k); });
    job(std::size_t{0});
    for (auto& th : pool) th.join();
  };
  // 1. The lines of each chunk (an upper bound on its rows: blank and comment lines store
  //    nothing) give each chunk its place in the columns, so no chunk is copied afterwards.
  std::vector<std::size_t> lines(nt);
  in_parallel([&](std::size_t k) {
    lines[k] = count_lines(cuts[k], cuts[k + 1]) + (k + 1 == nt && end[-1] != '\n' ? 1 : 0);
  });
  std::vector<std::size_t> first(nt + 1, 0);  // first row (= line after the header) of each chunk
  for (std::size_t k = 0; k < nt; ++k) first[k + 1] = first[k] + lines[k];
  for (auto& c : t.columns) {
    c.resize(first[nt]);  // not cleared: every row is written below
    advise_huge_pages(c.data(), c.size() * sizeof(double));
  }
  // 2. Each chunk parses into its own rows, first touching its own pages.
  std::vector<std::size_t> rows(nt);
  std::vector<std::exception_ptr> errors(nt);
  in_parallel([&](std::size_t k) {
    std::vector<double*> out(ncol, nullptr);
    for (std::size_t c = 0, kept = 0; c < ncol; ++c)
      if (keep[c]) out[c] = t.columns[kept++].data() + first[k];
    try {
      rows[k] = parse_rows_into(head.names, sep, cuts[k], cuts[k + 1], end, line_no + first[k],
                                std::move(out), lines[k]);
    } catch (...) {
      errors[k] = std::current_exception();
    }
  });
  for (const auto& e : errors)
    if (e) std::rethrow_exception(e);  // the first bad chunk in file order names its line
  // 3. Close the gaps left by blank and comment lines (none in a plain file).
  for (auto& c : t.columns) {
    std::size_t at = rows[0];
    for (std::size_t k = 1; k < nt; ++k) {
      if (at != first[k]) std::memmove(c.data() + at, c.data() + first[k], rows[k] * sizeof(double));
      at += rows[k];
    }
    c.resize(at);
  }
  return t;
}

CsvTable read_csv_table(std::istream& in) {
  CsvTable t;
  Parser parser(t);
  std::string buf;
  std::size_t carry = 0;  // bytes of an unfinished line kept at the front of buf
  std::size_t line_no = 0;
  // A seekable stream tells its size: after the first block, columns are reserved for the
  // estimated row count, saving the reallocation copies of 7 M-row files.
  std::size_t total_bytes = 0;
  if (const auto pos = in.tellg(); pos >= 0) {
    in.seekg(0, std::ios::end);
    const auto end = in.tellg();
    in.seekg(pos);
    if (end >= pos) total_bytes = static_cast<std::size_t>(end - pos);
  }
  in.clear();
  bool reserved = false;
  while (true) {
    buf.resize(carry + kBlock);
    in.read(buf.data() + carry, static_cast<std::streamsize>(kBlock));
    const auto got = static_cast<std::size_t>(in.gcount());
    const std::size_t size = carry + got;
    const bool eof = got == 0 || !in;
    std::string_view view(buf.data(), size);
    parser.set_readable_end(buf.data() + size);
    std::size_t start = 0;
    const char* const data_end = buf.data() + size;
    while (true) {
      if (const char* next = parser.try_fast(buf.data() + start, data_end, data_end); next != nullptr) {
        ++line_no;
        start = static_cast<std::size_t>(next - buf.data());
        continue;
      }
      const std::size_t nl = view.find('\n', start);
      if (nl == std::string_view::npos) break;
      parser.line(view.substr(start, nl - start), ++line_no);
      start = nl + 1;
    }
    if (!reserved && total_bytes > size && line_no > 1 && !t.columns.empty() && t.rows() > 0) {
      const double bytes_per_row = static_cast<double>(start) / static_cast<double>(line_no);
      parser.reserve(static_cast<std::size_t>(1.02 * static_cast<double>(total_bytes) / bytes_per_row) + 16);
      reserved = true;
    }
    if (eof) {
      if (start < size) parser.line(view.substr(start), ++line_no);
      break;
    }
    carry = size - start;
    if (start > 0) std::memmove(buf.data(), buf.data() + start, carry);
  }
  if (in.bad()) throw CsvError("csv: read error", line_no, "", CsvError::Kind::read_failed);
  parser.finish();
  return t;
}

}  // namespace fogrig::daq
