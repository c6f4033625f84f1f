// What the columns of a rate CSV hold, by their header names: fogrig's own CSVs (`fogrig
// acquire`, `fogrig replay`, `fogrig export --format csv`; daq/sample_csv.hpp) name each
// column with its unit (`g1_dps`, `a1_mps2`, `t1_c`), so `fogrig analyze allan --input` takes the
// rates by name and unit and leaves the index, counter, time, temperature and status columns.
//
// classify_csv_column (pure, no state, thread-safe):
//   gyro    `<name>_dps` (°/s), `<name>_dph` (°/h), `<name>_rads` or `<name>_rad_s` (rad/s)
//   accel   `<name>_mps2` (m/s²)
//   ignored `index`, `counter`, `time`, `time_us`, `t_s`, `status`, `unit_status`, `<name>_status`,
//           `<name>_c` (temperature), `<name>_us` / `<name>_s` (time)
//   bare    anything else: a rate in the unit the caller is told (`--unit`)
// to_si is the factor from the column's unit to SI (rad/s or m/s²); 0 for bare and ignored.
// split_csv_header splits a header line as the CSV reader does (',' — or ';' or tab when the
// line has no ',' —, cells trimmed of spaces, one pair of double quotes removed).
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace fogrig::daq {

enum class CsvColumnRole { gyro, accel, bare, ignored };

struct CsvColumnKind {
  CsvColumnRole role = CsvColumnRole::bare;
  double to_si = 0.0;  // SI per unit of the column (gyro: rad/s, accel: m/s²); 0 for bare/ignored
  std::string
      unit;  // the column's unit as named ("deg/s", "deg/h", "rad/s", "m/s^2"), or what it is when ignored
};

CsvColumnKind classify_csv_column(std::string_view name);
std::vector<std::string> split_csv_header(std::string_view line);

}  // namespace fogrig::daq
