#include "sim/unit_commands.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>

namespace fogrig::sim {

namespace {
std::string trim_blanks(const std::string& s) {
  const auto b = s.find_first_not_of(" \t");
  if (b == std::string::npos) return {};
  return s.substr(b, s.find_last_not_of(" \t") - b + 1);
}
std::string upper(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char c) { return static_cast<char>(std::toupper(c)); });
  return s;
}
bool parse_int(const std::string& s, int& out) {
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc{} && end == s.data() + s.size();
}
}  // namespace

UnitCommand parse_unit_command(const std::string& raw) {
  UnitCommand c;
  c.text = trim_blanks(raw);
  const std::string u = upper(c.text);
  int v = 0;
  if (u == "?BIT") {
    c.kind = UnitCommand::Kind::built_in_test;
  } else if (u == "?ID") {
    c.kind = UnitCommand::Kind::identify;
  } else if (u.rfind("=STREAM,", 0) == 0 && parse_int(u.substr(8), v) && (v == 0 || v == 1)) {
    c.kind = UnitCommand::Kind::stream;
    c.value = v;
  } else if (u.rfind("=DR,", 0) == 0 && parse_int(u.substr(4), v) && v > 0) {
    c.kind = UnitCommand::Kind::data_rate;
    c.value = v;
  }
  return c;
}

std::vector<UnitCommand> UnitCommandParser::feed(std::span<const std::uint8_t> bytes) {
  std::vector<UnitCommand> out;
  for (const std::uint8_t b : bytes) {
    if (b == '\r' || b == '\n') {
      if (overflow_) {
        out.push_back(UnitCommand{UnitCommand::Kind::invalid, 0, trim_blanks(line_) + "..."});
      } else if (!trim_blanks(line_).empty()) {
        out.push_back(parse_unit_command(line_));
      }
      line_.clear();
      overflow_ = false;
    } else if (line_.size() < kMaxLineLength) {
      line_.push_back(static_cast<char>(b));
    } else {
      overflow_ = true;
    }
  }
  return out;
}

}  // namespace fogrig::sim
