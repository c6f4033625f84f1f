#include "sim/speed.hpp"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <stdexcept>

namespace fogrig::sim {

std::string Speed::to_string() const { return max ? "max" : fmt::format("{}", factor); }

Speed parse_speed(std::string_view text) {
  if (text == "max") return Speed::maximum();
  double v = 0.0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc{} || end != text.data() + text.size() || !std::isfinite(v) || !(v > 0.0) || v > 1e6) {
    throw std::invalid_argument(
        fmt::format("speed '{}' is not valid: use max or a factor in (0, 1e6]", text));
  }
  return Speed{false, v};
}

}  // namespace fogrig::sim
