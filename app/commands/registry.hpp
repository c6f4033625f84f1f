// The `fogrig` command registry. Each command lives in its own file under app/commands/ and
// registers itself with a static FOGRIG_COMMAND(...) entry, so adding a command touches no
// shared file. Paths name the place in the tree: "demo", "analyze/allan".
//
// A command's setup function adds its options to the CLI11 sub-app and returns the action to
// run when that sub-app was chosen. The action returns the process exit code; it may throw
// CommandError (printed as "fogrig <path>: <message>", exit code 2) for bad input.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace fogrig::app {

class CommandError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

using CommandAction = std::function<int()>;
using CommandSetup = std::function<CommandAction(CLI::App& sub)>;

struct CommandSpec {
  std::string path;         // "analyze/allan"
  std::string description;  // one line for --help
  CommandSetup setup;
};

// Registers a command; called from static initialisers (see FOGRIG_COMMAND).
bool register_command(CommandSpec spec);
const std::vector<CommandSpec>& registered_commands();

// Group descriptions for intermediate nodes ("analyze" -> "Run a calibration pipeline").
bool register_group(const std::string& path, const std::string& description);

// Builds the tree, parses argv, runs the chosen action; returns the exit code.
int run_cli(const std::string& program, const std::string& description, int argc, char** argv);

}  // namespace fogrig::app

#define FOGRIG_CONCAT_INNER(a, b) a##b
#define FOGRIG_CONCAT(a, b) FOGRIG_CONCAT_INNER(a, b)
#define FOGRIG_COMMAND(path, description, setup)                             \
  static const bool FOGRIG_CONCAT(fogrig_command_registered_, __COUNTER__) = \
      ::fogrig::app::register_command({path, description, setup})
