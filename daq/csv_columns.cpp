#include "daq/csv_columns.hpp"

#include <array>
#include <numbers>
#include <utility>

namespace fogrig::daq {
namespace {

bool ends_with(std::string_view s, std::string_view suffix) {
  return s.size() > suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

}  // namespace

CsvColumnKind classify_csv_column(std::string_view name) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  static const std::array<std::pair<std::string_view, CsvColumnKind>, 5> kRates{{
      {"_dps", {CsvColumnRole::gyro, kDeg, "deg/s"}},
      {"_dph", {CsvColumnRole::gyro, kDeg / 3600.0, "deg/h"}},
      {"_rad_s", {CsvColumnRole::gyro, 1.0, "rad/s"}},
      {"_rads", {CsvColumnRole::gyro, 1.0, "rad/s"}},
      {"_mps2", {CsvColumnRole::accel, 1.0, "m/s^2"}},
  }};
  for (const auto& [suffix, kind] : kRates)
    if (ends_with(name, suffix)) return kind;
  if (name == "index") return {CsvColumnRole::ignored, 0.0, "a sample index"};
  if (name == "counter") return {CsvColumnRole::ignored, 0.0, "a sample counter"};
  if (name == "time" || name == "t_s" || ends_with(name, "_us") || ends_with(name, "_s"))
    return {CsvColumnRole::ignored, 0.0, "a time"};
  if (name == "status" || name == "unit_status" || ends_with(name, "_status"))
    return {CsvColumnRole::ignored, 0.0, "a status word"};
  if (ends_with(name, "_c")) return {CsvColumnRole::ignored, 0.0, "a temperature"};
  return {CsvColumnRole::bare, 0.0, ""};
}

std::vector<std::string> split_csv_header(std::string_view line) {
  if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
  char sep = ',';
  if (line.find(',') == std::string_view::npos) {
    if (line.find(';') != std::string_view::npos)
      sep = ';';
    else if (line.find('\t') != std::string_view::npos)
      sep = '\t';
  }
  auto blank = [sep](char c) { return c == ' ' || c == '\r' || (c == '\t' && sep != '\t'); };
  std::vector<std::string> names;
  std::size_t start = 0;
  while (true) {
    std::size_t end = line.find(sep, start);
    if (end == std::string_view::npos) end = line.size();
    std::string_view cell = line.substr(start, end - start);
    while (!cell.empty() && blank(cell.front())) cell.remove_prefix(1);
    while (!cell.empty() && blank(cell.back())) cell.remove_suffix(1);
    if (cell.size() >= 2 && cell.front() == '"' && cell.back() == '"') cell = cell.substr(1, cell.size() - 2);
    names.emplace_back(cell);
    if (end == line.size()) break;
    start = end + 1;
  }
  return names;
}

}  // namespace fogrig::daq
