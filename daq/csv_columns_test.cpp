#include "daq/csv_columns.hpp"

#include <gtest/gtest.h>

#include <numbers>

#include "daq/sample_csv.hpp"

namespace fogrig::daq {
namespace {

TEST(CsvColumns, FogrigsOwnSpaceHeaderHasFourGyrosAndNothingElse) {
  const auto names = split_csv_header(std::string("index,") + kSampleCsvHeader);
  ASSERT_EQ(names.size(), 12u);
  int gyros = 0;
  for (const auto& n : names) {
    const auto k = classify_csv_column(n);
    if (k.role == CsvColumnRole::gyro) {
      ++gyros;
      EXPECT_EQ(k.unit, "deg/s") << n;
      EXPECT_DOUBLE_EQ(k.to_si, std::numbers::pi / 180.0) << n;
    } else {
      EXPECT_EQ(k.role, CsvColumnRole::ignored) << n;
    }
  }
  EXPECT_EQ(gyros, 4);
}

TEST(CsvColumns, UnitsBySuffix) {
  EXPECT_EQ(classify_csv_column("a2_mps2").role, CsvColumnRole::accel);
  EXPECT_DOUBLE_EQ(classify_csv_column("a2_mps2").to_si, 1.0);
  EXPECT_DOUBLE_EQ(classify_csv_column("x_dph").to_si, std::numbers::pi / 180.0 / 3600.0);
  EXPECT_EQ(classify_csv_column("x_rad_s").unit, "rad/s");
  EXPECT_EQ(classify_csv_column("x_rads").role, CsvColumnRole::gyro);
  EXPECT_EQ(classify_csv_column("t_s").role, CsvColumnRole::ignored);
  EXPECT_EQ(classify_csv_column("time").role, CsvColumnRole::ignored);
  EXPECT_EQ(classify_csv_column("t3_c").unit, "a temperature");
  EXPECT_EQ(classify_csv_column("g1").role, CsvColumnRole::bare);
  EXPECT_EQ(classify_csv_column("gyro_x").role, CsvColumnRole::bare);
  EXPECT_EQ(classify_csv_column("_dps").role, CsvColumnRole::bare) << "a suffix alone is not a name";
}

TEST(CsvColumns, HeaderSplitLikeTheReader) {
  EXPECT_EQ(split_csv_header("t_s; g1 ;\"g2\"\r"), (std::vector<std::string>{"t_s", "g1", "g2"}));
  EXPECT_EQ(split_csv_header("a\tb"), (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(split_csv_header("a,,b"), (std::vector<std::string>{"a", "", "b"}));
}

}  // namespace
}  // namespace fogrig::daq
