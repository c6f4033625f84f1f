// The FOG unit's configuration commands (architecture.md, "FOG unit frame"): ASCII lines from
// the host, `=DR,<hz>` (data rate), `=STREAM,1|0`, `?BIT` (built-in test), `?ID` (identity). Lines end with
// CR, LF or CRLF; blanks around the line are ignored; keywords are case-insensitive.
//
// UnitCommandParser is pure: feed() takes whatever bytes arrived, in any split, and returns the
// commands of the lines it completed. A line that is not a command (or longer than
// kMaxLineLength) comes back as UnitCommand::Kind::invalid with the text, so the unit can flag
// a command-link error. Not thread-safe.
#pragma once

#include <span>
#include <string>
#include <vector>

namespace fogrig::sim {

struct UnitCommand {
  enum class Kind { data_rate, stream, built_in_test, identify, invalid };
  Kind kind = Kind::invalid;
  int value = 0;     // data_rate: Hz (> 0); stream: 1 or 0
  std::string text;  // the line as received (trimmed)
};

class UnitCommandParser {
 public:
  static constexpr std::size_t kMaxLineLength = 64;

  std::vector<UnitCommand> feed(std::span<const std::uint8_t> bytes);

 private:
  std::string line_;
  bool overflow_ = false;
};

// Parses one line (without its terminator).
UnitCommand parse_unit_command(const std::string& line);

}  // namespace fogrig::sim
