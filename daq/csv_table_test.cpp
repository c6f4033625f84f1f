#include "daq/csv_table.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>

namespace fogrig::daq {
namespace {

CsvTable parse(const std::string& text) {
  std::istringstream in(text);
  return read_csv_table(in);
}

std::string error_of(const std::string& text) {
  try {
    parse(text);
  } catch (const CsvError& e) {
    return e.what();
  }
  return "no error";
}

TEST(CsvTable, ReadsHeaderAndNumbers) {
  const CsvTable t = parse("# comment\nt_s, g1 ,g2\r\n0,1.5,-2e-3\r\n\n0.005, +3 , 4\n0.01,5,6");
  ASSERT_EQ(t.names, (std::vector<std::string>{"t_s", "g1", "g2"}));
  ASSERT_EQ(t.rows(), 3u);
  EXPECT_DOUBLE_EQ(t.columns[1][0], 1.5);
  EXPECT_DOUBLE_EQ(t.columns[2][0], -2e-3);
  EXPECT_DOUBLE_EQ(t.columns[1][1], 3.0);
  EXPECT_DOUBLE_EQ(t.columns[2][2], 6.0);  // last line without a newline
  EXPECT_EQ(t.find("g2"), 2u);
  EXPECT_EQ(t.find("g9"), CsvTable::npos);
  const CsvTable semi = parse("a;b\n1;2\n");
  EXPECT_DOUBLE_EQ(semi.columns[1][0], 2.0);
}

TEST(CsvTable, ErrorsNameLineAndColumn) {
  EXPECT_EQ(error_of("t_s,g1\n0,1\n1,abc\n"), "csv: line 3, column 'g1': 'abc' is not a finite number");
  EXPECT_EQ(error_of("t_s,g1\n0,\n"), "csv: line 2, column 'g1': empty cell");
  EXPECT_EQ(error_of("t_s,g1\n0,nan\n"), "csv: line 2, column 'g1': 'nan' is not a finite number");
  EXPECT_EQ(error_of("t_s,g1\n0\n"), "csv: line 2: 1 cells, the header has 2");
  EXPECT_EQ(error_of("t_s,g1\n0,1,2\n"), "csv: line 2: more cells than the 2 header columns");
  EXPECT_EQ(error_of("a,a\n"), "csv: line 1: duplicate column name 'a'");
  EXPECT_EQ(error_of(""), "csv: no header row (expected column names, e.g. t_s,g1,g2)");
  EXPECT_EQ(error_of("t_s,g1\n0,1.5x\n"), "csv: line 2, column 'g1': '1.5x' is not a finite number");
  try {
    parse("t_s,g1\n0,1\n1,abc\n");
  } catch (const CsvError& e) {
    EXPECT_EQ(e.line(), 3u);
    EXPECT_EQ(e.column(), "g1");
  }
}

TEST(CsvTable, FastPathGivesTheSameDoublesAsFromChars) {
  std::string text = "a\n";
  std::vector<std::string> cells = {"0",
                                    "-0",
                                    "1.5",
                                    "-2.25",
                                    "0.1",
                                    "0.30000000000000004",
                                    "123456789012345",
                                    "1234567890123456",
                                    "0.000001234",
                                    "1e-3",
                                    "-7.5E2",
                                    "3.",
                                    ".5",
                                    "000123.4500",
                                    "9007199254740993",
                                    "0.0000000000000000000000123"};
  for (const auto& c : cells) text += c + "\n";
  const CsvTable t = parse(text);
  ASSERT_EQ(t.rows(), cells.size());
  for (std::size_t i = 0; i < cells.size(); ++i) EXPECT_EQ(t.columns[0][i], std::stod(cells[i])) << cells[i];
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1e4, 1e4);
  std::string many = "a\n";
  std::vector<double> want;
  for (int i = 0; i < 20000; ++i) {
    char buf[40];
    const int len = std::snprintf(buf, sizeof buf, "%.*f", i % 12, u(rng));
    many.append(buf, static_cast<std::size_t>(len)).push_back('\n');
    want.push_back(std::strtod(buf, nullptr));
  }
  const CsvTable m = parse(many);
  for (std::size_t i = 0; i < want.size(); ++i) ASSERT_EQ(m.columns[0][i], want[i]) << i;
}

TEST(CsvTable, LinesSpanningReadBlocks) {
  // More than one 4 MiB block, so lines cross block boundaries.
  std::string text = "t_s,g1\n";
  const int rows = 400000;
  for (int i = 0; i < rows; ++i) text += std::to_string(i) + "," + std::to_string(i * 0.25) + "\n";
  ASSERT_GT(text.size(), 4u << 20);
  const CsvTable t = parse(text);
  ASSERT_EQ(t.rows(), static_cast<std::size_t>(rows));
  for (int i = 0; i < rows; i += 997) {
    EXPECT_EQ(t.columns[0][i], i);
    EXPECT_EQ(t.columns[1][i], i * 0.25);
  }
}

// A temporary file removed at scope end.
struct TempFile {
  explicit TempFile(const std::string& text) {
    path = ::testing::TempDir() + "fogrig_csv_" + std::to_string(::getpid()) + "_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".csv";
    std::ofstream(path, std::ios::binary) << text;
  }
  ~TempFile() { std::remove(path.c_str()); }
  std::string path;
};

std::string file_error_of(const std::string& text, int threads) {
  const TempFile f(text);
  try {
    read_csv_file(f.path, threads);
  } catch (const CsvError& e) {
    return e.what();
  }
  return "no error";
}

TEST(CsvFile, ParallelChunksGiveTheSameTableAsTheStreamReader) {
  // ~12 MiB: three 4 MiB chunks on three threads, with comments, blank lines and CRLF inside.
  std::string text = "# exported\n\nt_s,g1,g2\r\n";
  const int rows = 500000;
  for (int i = 0; i < rows; ++i) {
    text += std::to_string(i * 0.005) + "," + std::to_string(i * 0.25) + "," + std::to_string(-i) +
            (i % 3 ? "\n" : "\r\n");
    if (i % 100000 == 7) text += "# marker\n\n";
  }
  ASSERT_GT(text.size(), 12u << 20);
  const CsvTable want = parse(text);
  const TempFile f(text);
  for (int threads : {1, 2, 3, 8}) {
    const CsvTable got = read_csv_file(f.path, threads);
    ASSERT_EQ(got.names, want.names) << threads;
    ASSERT_EQ(got.rows(), static_cast<std::size_t>(rows)) << threads;
    EXPECT_EQ(got.columns, want.columns) << threads;
  }
}

TEST(CsvFile, SkippedColumnsAreCheckedButNotKept) {
  // > 8 MiB on 1…4 threads, the last line without a newline: the kept columns equal the stream
  // reader's, the skipped one is gone, and a bad cell in a skipped column is still an error.
  std::string text = "t_s,g1,g2\n";
  const int rows = 300000;
  for (int i = 0; i < rows; ++i)
    text += std::to_string(i * 0.005) + "," + std::to_string(i * 0.25) + "," + std::to_string(-i) +
            (i + 1 < rows ? "\n" : "");
  ASSERT_GT(text.size(), 8u << 20);
  const CsvTable want = parse(text);
  const TempFile f(text);
  for (int threads : {1, 2, 4}) {
    const CsvTable got = read_csv_file(f.path, CsvReadOptions{threads, {"t_s", "time"}});
    ASSERT_EQ(got.names, (std::vector<std::string>{"g1", "g2"})) << threads;
    ASSERT_EQ(got.rows(), static_cast<std::size_t>(rows)) << threads;
    EXPECT_EQ(got.columns[0], want.columns[1]) << threads;
    EXPECT_EQ(got.columns[1], want.columns[2]) << threads;
  }
  const TempFile bad("t_s,g1\n0,1\nx,2\n");
  try {
    read_csv_file(bad.path, CsvReadOptions{1, {"t_s"}});
    ADD_FAILURE() << "no error";
  } catch (const CsvError& e) {
    EXPECT_STREQ(e.what(), "csv: line 3, column 't_s': 'x' is not a finite number");
  }
}

TEST(CsvFile, ErrorsNameTheLineAcrossChunks) {
  std::string text = "t_s,g1\n";
  const int rows = 600000;  // > 8 MiB: the bad row is in the second half
  for (int i = 0; i < rows; ++i)
    text += std::to_string(i) + "," + (i == 450000 ? "x1" : std::to_string(i * 0.5)) + "\n";
  ASSERT_GT(text.size(), 8u << 20);
  const std::string want = "csv: line 450002, column 'g1': 'x1' is not a finite number";
  EXPECT_EQ(error_of(text), want);
  EXPECT_EQ(file_error_of(text, 1), want);
  EXPECT_EQ(file_error_of(text, 2), want);
  EXPECT_EQ(file_error_of(text, 4), want);
  // Small files and the other errors behave as the stream reader's.
  EXPECT_EQ(file_error_of("t_s,g1\n0,1\n1,abc\n", 2),
            "csv: line 3, column 'g1': 'abc' is not a finite number");
  EXPECT_EQ(file_error_of("", 2), "csv: no header row (expected column names, e.g. t_s,g1,g2)");
  EXPECT_EQ(file_error_of("\n# only a comment\n", 2),
            "csv: no header row (expected column names, e.g. t_s,g1,g2)");
  const TempFile header_only("a,b\n");
  const CsvTable t = read_csv_file(header_only.path);
  EXPECT_EQ(t.names.size(), 2u);
  EXPECT_EQ(t.rows(), 0u);
  EXPECT_NE(file_error_of("", 1).find("no header"), std::string::npos);
  try {
    read_csv_file("/nonexistent/dir/x.csv");
    ADD_FAILURE() << "no error";
  } catch (const CsvError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot open '/nonexistent/dir/x.csv'"), std::string::npos)
        << e.what();
  }
}

TEST(CsvTable, RowFastPathAndGeneralParserAgreeCellByCell) {
  // Rows of 4 cells mixing what the row fast path takes ([-]d…d[.d…d], ≤ 7+7 digits) with what
  // it hands to the general parser (spaces, '+', exponents, long digit runs, "3.", ".5", CRLF):
  // every value must be the one strtod gives, from the stream and the file reader alike.
  const std::vector<std::string> odd = {" 1.5", "+2", "1e3", "-7.5E-2", "12345678.5",       "0.123456789",
                                        "3.",   ".5", "-0",  "-0.000",  "9007199254740993", "00012.50"};
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(-100.0, 100.0);
  std::uniform_int_distribution<int> pick(0, 9);
  std::string text = "a,b,c,d\n";
  std::vector<std::vector<double>> want(4);
  for (int r = 0; r < 30000; ++r) {
    for (int k = 0; k < 4; ++k) {
      std::string cell;
      if (pick(rng) == 0) {
        cell = odd[static_cast<std::size_t>(r + k) % odd.size()];
      } else {
        char buf[40];
        const int len = std::snprintf(buf, sizeof buf, "%.*f", (r + k) % 8, u(rng));
        cell.assign(buf, static_cast<std::size_t>(len));
      }
      want[static_cast<std::size_t>(k)].push_back(std::strtod(cell.c_str(), nullptr));
      text += cell;
      text += k < 3 ? "," : (r % 5 == 0 ? "\r\n" : "\n");
    }
  }
  text += "1.25,-2,3.5,4";  // the last line without a newline, near the end of the buffer
  for (int k = 0; k < 4; ++k)
    want[static_cast<std::size_t>(k)].push_back(k == 0 ? 1.25 : k == 1 ? -2 : k == 2 ? 3.5 : 4);
  const CsvTable t = parse(text);
  ASSERT_EQ(t.rows(), want[0].size());
  for (std::size_t k = 0; k < 4; ++k)
    for (std::size_t i = 0; i < want[k].size(); ++i) {
      ASSERT_EQ(t.columns[k][i], want[k][i]) << "row " << i << " column " << k;
      ASSERT_EQ(std::signbit(t.columns[k][i]), std::signbit(want[k][i])) << "row " << i << " column " << k;
    }
  std::string path = ::testing::TempDir() + "fogrig_csv_rows_" + std::to_string(::getpid()) + ".csv";
  std::ofstream(path, std::ios::binary) << text;
  for (int threads : {1, 2}) EXPECT_EQ(read_csv_file(path, threads).columns, t.columns) << threads;
  std::remove(path.c_str());
  // A row that starts on the fast path and fails in a later cell is reported by the general
  // parser with its line and column, and nothing of it is stored.
  EXPECT_EQ(error_of("a,b,c\n1.5,2.5,3.5\n1.5,2.5,x\n"),
            "csv: line 3, column 'c': 'x' is not a finite number");
  EXPECT_EQ(error_of("a,b,c\n1.5,2.5\n"), "csv: line 2: 2 cells, the header has 3");
  EXPECT_EQ(error_of("a,b\n1.5,2.5,3.5\n"), "csv: line 2: more cells than the 2 header columns");
  EXPECT_EQ(error_of("a,b\n1.5,-\n"), "csv: line 2, column 'b': '-' is not a finite number");
  EXPECT_EQ(error_of("a,b\n1.5,1.2.3\n"), "csv: line 2, column 'b': '1.2.3' is not a finite number");
}

TEST(CsvFile, ErrorKindsTellOpenFailuresFromBadContent) {
  try {
    read_csv_file("/nonexistent/dir/x.csv");
    ADD_FAILURE() << "no error";
  } catch (const CsvError& e) {
    EXPECT_EQ(e.kind(), CsvError::Kind::cannot_open);
  }
  try {
    read_csv_file(::testing::TempDir());
    ADD_FAILURE() << "no error";
  } catch (const CsvError& e) {
    EXPECT_EQ(e.kind(), CsvError::Kind::not_a_file) << e.what();
  }
  try {
    parse("a\nx\n");
    ADD_FAILURE() << "no error";
  } catch (const CsvError& e) {
    EXPECT_EQ(e.kind(), CsvError::Kind::bad_content);
    EXPECT_EQ(e.line(), 2u);
  }
}

}  // namespace
}  // namespace fogrig::daq
