#include "app/commands/registry.hpp"

#include <spdlog/spdlog.h>

#include <iostream>
#include <map>
#include <memory>

namespace fogrig::app {

namespace {
std::vector<CommandSpec>& commands() {
  static std::vector<CommandSpec> c;
  return c;
}
std::map<std::string, std::string>& groups() {
  static std::map<std::string, std::string> g;
  return g;
}
}  // namespace

bool register_command(CommandSpec spec) {
  commands().push_back(std::move(spec));
  return true;
}

const std::vector<CommandSpec>& registered_commands() { return commands(); }

bool register_group(const std::string& path, const std::string& description) {
  groups()[path] = description;
  return true;
}

int run_cli(const std::string& program, const std::string& description, int argc, char** argv) {
  // spdlog's registry is made on first use; made here, before any thread, every thread's first log
  // call finds it made (made lazily by whichever thread logs first, it raced under TSan: the
  // registry's construction is inside the uninstrumented shared library).
  spdlog::default_logger_raw();
  CLI::App root{description, program};
  root.require_subcommand(1);
  root.set_version_flag("--version", "fogrig 0.1.0");
  std::map<std::string, CLI::App*> nodes;
  auto node_for = [&](const std::string& path) -> CLI::App* {
    CLI::App* parent = &root;
    std::string so_far;
    std::size_t start = 0;
    while (true) {
      const std::size_t slash = path.find('/', start);
      const std::string part =
          path.substr(start, slash == std::string::npos ? std::string::npos : slash - start);
      so_far = so_far.empty() ? part : so_far + "/" + part;
      auto it = nodes.find(so_far);
      if (it == nodes.end()) {
        auto g = groups().find(so_far);
        CLI::App* sub = parent->add_subcommand(part, g == groups().end() ? std::string{} : g->second);
        it = nodes.emplace(so_far, sub).first;
      }
      parent = it->second;
      if (slash == std::string::npos) return parent;
      parent->require_subcommand(1);
      start = slash + 1;
    }
  };
  std::vector<std::pair<CLI::App*, CommandAction>> actions;
  for (const auto& spec : commands()) {
    CLI::App* sub = node_for(spec.path);
    sub->description(spec.description);
    actions.emplace_back(sub, spec.setup(*sub));
  }
  try {
    root.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return root.exit(e);
  }
  for (auto& [sub, action] : actions) {
    if (sub->parsed() && sub->get_subcommands().empty()) {
      try {
        return action();
      } catch (const CommandError& e) {
        std::cerr << program << " " << sub->get_name() << ": " << e.what() << "\n";
        return 2;
      } catch (const std::exception& e) {
        std::cerr << program << " " << sub->get_name() << ": error: " << e.what() << "\n";
        return 1;
      }
    }
  }
  std::cerr << root.help();
  return 2;
}

}  // namespace fogrig::app
