#include "daq/sample_csv.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>
#include <sstream>
#include <vector>

#include "daq/fog_frame.hpp"

namespace fogrig::daq {
namespace {

std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(cell);
  return out;
}

TEST(SampleCsv, HeaderIsTheContract) {
  std::ostringstream os;
  CsvSampleSink sink(os);
  EXPECT_EQ(os.str(), "counter,time_us,g1_dps,g2_dps,g3_dps,g4_dps,t1_c,t2_c,t3_c,t4_c,status\n");
}

TEST(SampleCsv, ValuesRoundTripExactlyToCounts) {
  const std::vector<std::int32_t> rates{0,         1,       -1,      2147483647, -2147483647 - 1,
                                        123456789, -987654, 2097152, 3};
  const std::vector<std::int16_t> temps{0, 1, -1, 32767, -32768, 6400, -2561};
  std::ostringstream os;
  CsvSampleSink sink(os);
  for (std::size_t i = 0; i < rates.size(); ++i) {
    core::RawSample s;
    s.counter = static_cast<std::uint16_t>(65530 + i);
    s.time_us = 4294967295u - static_cast<std::uint32_t>(i);
    for (int g = 0; g < 4; ++g) {
      s.rate[g] = rates[(i + static_cast<std::size_t>(g)) % rates.size()];
      s.temp[g] = temps[(i + static_cast<std::size_t>(g)) % temps.size()];
    }
    s.unit_status = static_cast<std::uint16_t>(0x8000 | i);
    sink.on_sample(s);
  }
  EXPECT_EQ(sink.rows(), rates.size());
  std::istringstream is(os.str());
  std::string line;
  std::getline(is, line);
  for (std::size_t i = 0; i < rates.size(); ++i) {
    ASSERT_TRUE(std::getline(is, line));
    const auto c = split_fields(line);
    ASSERT_EQ(c.size(), 11u) << line;
    EXPECT_EQ(std::stoul(c[0]), (65530 + i) % 65536);
    EXPECT_EQ(std::stoul(c[1]), 4294967295u - i);
    for (int g = 0; g < 4; ++g) {
      const double dps = std::strtod(c[2 + g].c_str(), nullptr);
      EXPECT_EQ(std::ldexp(dps, 21), static_cast<double>(rates[(i + g) % rates.size()])) << c[2 + g];
      const double t = std::strtod(c[6 + g].c_str(), nullptr);
      EXPECT_EQ(t * 256.0, static_cast<double>(temps[(i + g) % temps.size()])) << c[6 + g];
    }
    EXPECT_EQ(std::stoul(c[10]), 0x8000 | i);
  }
}

TEST(SampleCsv, ShortestPrinting) {
  core::RawSample s;
  s.rate = {1048576, -2097152, 0, 1};
  s.temp = {6400, -128, 0, 1};
  s.unit_status = 32768;
  EXPECT_EQ(sample_csv_row(s), "0,0,0.5,-1,0,4.76837158203125e-07,25,-0.5,0,0.00390625,32768");
}

}  // namespace
}  // namespace fogrig::daq

namespace fogrig::daq {
namespace {

// The fast formatter writes exactly sample_csv_row's text, memo collisions included (counts
// 65536 apart share a slot).
TEST(SampleCsvFormatter, SameTextAsTheRowFunction) {
  std::mt19937_64 rng(3);
  for (const UnitType unit : {UnitType::space, UnitType::launch_vehicle}) {
    SampleCsvFormatter f(unit);
    std::string fast, slow;
    for (int i = 0; i < 20000; ++i) {
      core::RawSample s;
      s.counter = static_cast<std::uint16_t>(rng());
      s.time_us = static_cast<std::uint32_t>(rng());
      for (auto& r : s.rate)
        r = static_cast<std::int32_t>(rng() % 4 == 0 ? static_cast<std::int64_t>(rng() % 400000) - 200000
                                                     : static_cast<std::int64_t>(rng() % 8) * 65536 - 100);
      for (auto& t : s.temp) t = static_cast<std::int16_t>(rng());
      s.unit_status = static_cast<std::uint16_t>(rng());
      f.append_row(fast, s);
      slow += sample_csv_row(s, unit) + '\n';
    }
    EXPECT_EQ(fast, slow);
  }
}

}  // namespace
}  // namespace fogrig::daq
