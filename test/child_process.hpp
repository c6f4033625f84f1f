// A child process for end-to-end tests: runs a binary with arguments, gives its stdout line by
// line (stderr merged into it), and sends it signals. The destructor kills (SIGKILL) and reaps a child still
// running.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace fogrig::test {

class ChildProcess {
 public:
  ChildProcess(const std::string& binary, const std::vector<std::string>& args);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  // The next stdout line (without '\n'), or nullopt at EOF or after `timeout`.
  std::optional<std::string> read_line(std::chrono::milliseconds timeout);
  // Reads stdout to EOF (up to `timeout`) and returns what was not yet read.
  std::string read_all(std::chrono::milliseconds timeout);
  void signal(int sig);
  // Waits for the exit; returns the exit code (128+signal when killed), nullopt on timeout.
  std::optional<int> wait(std::chrono::milliseconds timeout);
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int out_fd_ = -1;
  std::string buffer_;
  bool reaped_ = false;
  int status_ = 0;
};

// Polls ok() every `poll` until it holds or `limit` passed; returns ok() at the end.
bool eventually(const std::function<bool()>& ok, std::chrono::milliseconds limit,
                std::chrono::milliseconds poll = std::chrono::milliseconds(20));

// Starts fogrigd (`binary`) with --config `config` into `daemon` and returns its API URL from
// the JSON line it prints once serving; "" when it printed none within 200 lines / 30 s a line.
std::string start_daemon(const std::string& binary, const std::string& config,
                         std::unique_ptr<ChildProcess>& daemon);

// Runs to completion; returns {exit code, stdout}. stderr goes to the test's stderr.
std::pair<int, std::string> run_command(const std::string& binary, const std::vector<std::string>& args,
                                        std::chrono::milliseconds timeout);

}  // namespace fogrig::test
