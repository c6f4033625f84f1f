// How fast the virtual rig's clock runs against the wall clock: `--speed max|<factor>`.
#pragma once

#include <string>
#include <string_view>

namespace fogrig::sim {

struct Speed {
  bool max = false;     // no pacing: as fast as the reader consumes (back-pressure, no loss)
  double factor = 1.0;  // otherwise: simulated seconds per wall-clock second (> 0)

  static Speed real_time() { return Speed{}; }
  static Speed maximum() { return Speed{true, 0.0}; }
  std::string to_string() const;  // "max" or the factor
};

// "max" or a positive number ("1", "10", "0.5"). Throws std::invalid_argument naming the text.
Speed parse_speed(std::string_view text);

}  // namespace fogrig::sim
