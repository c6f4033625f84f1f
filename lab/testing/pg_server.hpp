// A throwaway PostgreSQL cluster for the lab tests and bench (header-only; not part of the
// library API).
//
// PgServer runs `initdb` into a fresh temp dir and `pg_ctl start` with the server listening
// only on a unix socket in that dir (no TCP), fsync off (a killed server keeps what it
// committed: the OS holds it; synchronous_commit stays on); the destructor stops it (immediate)
// and removes the dir. Binaries: the newest /usr/lib/postgresql/<N>/bin. initdb refuses root:
// as root, the commands run as the `postgres` user (Debian's package creates it) via runuser,
// and the dir is chown-ed to it. stop() / start() / kill_immediately() let the campaigns take
// the server away mid-upload; freeze() / thaw() stop and continue its processes (SIGSTOP /
// SIGCONT: a server that hangs). PgServerOptions: TCP on 127.0.0.1 too (a free port), extra
// server settings (e.g. ssl=on), or no start (to prepare files in dir() first). Throws
// std::runtime_error naming the command and its log.
#pragma once

#include <fmt/format.h>
#include <netinet/in.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace fogrig::lab_testing {

// A TCP port free on 127.0.0.1 now (bound to port 0 and released).
inline int free_tcp_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  socklen_t len = sizeof a;
  int port = 0;
  if (fd >= 0 && ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0)
    port = ntohs(a.sin_port);
  if (fd >= 0) ::close(fd);
  if (port == 0) throw std::runtime_error("no free TCP port");
  return port;
}

struct PgServerOptions {
  bool tcp = false;      // also listen on 127.0.0.1:port() (otherwise the unix socket only)
  std::string settings;  // extra postgres options, e.g. "-c ssl=on"
  bool start = true;     // false: initdb only; call start() later
  int port = 0;          // with tcp: this port (0: a free one)
};

// The newest PostgreSQL binary dir, or nullopt when PostgreSQL is not installed.
inline std::optional<std::string> postgres_bin_dir() {
  namespace fs = std::filesystem;
  std::error_code ec;
  int best = -1;
  std::string dir;
  for (const auto& e : fs::directory_iterator("/usr/lib/postgresql", ec)) {
    const auto bin = e.path() / "bin";
    if (!fs::exists(bin / "initdb") || !fs::exists(bin / "pg_ctl")) continue;
    const int v = std::atoi(e.path().filename().string().c_str());
    if (v > best) best = v, dir = bin.string();
  }
  if (best < 0) return std::nullopt;
  return dir;
}

class PgServer {
 public:
  explicit PgServer(PgServerOptions options = {}) : opt_(std::move(options)) {
    if (opt_.tcp) port_ = opt_.port > 0 ? opt_.port : free_tcp_port();
    const auto bin = postgres_bin_dir();
    if (!bin) throw std::runtime_error("no PostgreSQL under /usr/lib/postgresql (scripts/install-deps)");
    bin_ = *bin;
    std::string tmpl = (std::filesystem::temp_directory_path() / "fogrig-pg-XXXXXX").string();
    if (!mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    dir_ = tmpl;
    as_ = geteuid() == 0 ? "runuser -u postgres -- " : "";
    if (!as_.empty()) run(fmt::format("chown postgres: '{}'", dir_), "chown");
    run(fmt::format("{}'{}/initdb' -D '{}/data' -U postgres -A trust -E UTF8 --no-sync >'{}/initdb.log' 2>&1",
                    as_, bin_, dir_, dir_),
        "initdb");
    if (opt_.start) start();
  }
  ~PgServer() {
    if (frozen_) thaw();
    if (running_) std::system(ctl("stop -m immediate").c_str());
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  PgServer(const PgServer&) = delete;
  PgServer& operator=(const PgServer&) = delete;

  // A libpq connection string to the `postgres` database as the superuser `postgres`.
  std::string conninfo(const std::string& dbname = "postgres") const {
    return fmt::format("host={} port={} user=postgres dbname={}", dir_, port_, dbname);
  }
  // Over TCP (PgServerOptions::tcp), to `host` (127.0.0.1 or localhost).
  std::string tcp_conninfo(const std::string& dbname = "postgres",
                           const std::string& host = "127.0.0.1") const {
    return fmt::format("host={} port={} user=postgres dbname={}", host, port_, dbname);
  }
  int port() const { return port_; }
  // As root, hands a file of the test (a key, a certificate) to the server's user.
  void give_to_server(const std::string& path) const {
    if (!as_.empty()) run(fmt::format("chown postgres: '{}'", path), "chown");
  }
  std::string url(const std::string& dbname = "postgres") const {
    std::string host;
    for (const char ch : dir_) host += ch == '/' ? std::string("%2F") : std::string(1, ch);
    return fmt::format("postgresql://postgres@{}:{}/{}", host, port_, dbname);
  }
  const std::string& dir() const { return dir_; }
  const std::string& bin_dir() const { return bin_; }

  void start() {
    run(ctl(fmt::format("start -w -t 60 -l '{}/server.log' -o \"-c listen_addresses='{}' -c port={} "
                        "-c unix_socket_directories='{}' -c fsync=off {}\"",
                        dir_, opt_.tcp ? "127.0.0.1" : "", port_, dir_, opt_.settings)),
        "pg_ctl start");
    running_ = true;
  }
  // A clean shutdown (fast: open sessions are disconnected).
  void stop() {
    run(ctl("stop -w -m fast"), "pg_ctl stop");
    running_ = false;
  }
  // As a crash: pg_ctl stop -m immediate (the server does crash recovery on the next start).
  void kill_immediately() {
    run(ctl("stop -w -m immediate"), "pg_ctl stop -m immediate");
    running_ = false;
  }
  // The postmaster and its children (backends, background workers), from postmaster.pid and /proc.
  std::vector<pid_t> pids() const {
    std::vector<pid_t> out;
    std::ifstream f(dir_ + "/data/postmaster.pid");
    pid_t pm = 0;
    if (!(f >> pm) || pm <= 0) return out;
    out.push_back(pm);
    std::error_code ec;
    for (const auto& e : std::filesystem::directory_iterator("/proc", ec)) {
      const std::string name = e.path().filename().string();
      if (name.empty() || !std::all_of(name.begin(), name.end(), ::isdigit)) continue;
      std::ifstream st(e.path() / "stat");
      std::string line;
      std::getline(st, line);
      const auto close = line.rfind(')');
      if (close == std::string::npos) continue;
      std::istringstream rest(line.substr(close + 2));
      char state = 0;
      pid_t ppid = 0;
      if (rest >> state >> ppid && ppid == pm) out.push_back(static_cast<pid_t>(std::stol(name)));
    }
    return out;
  }
  // SIGSTOP to the postmaster and every backend: the server accepts connections (the kernel
  // does) and answers nothing. thaw(): SIGCONT.
  void freeze() {
    for (int pass = 0; pass < 2; ++pass)  // the second: a backend forked while the first ran
      for (const pid_t p : pids()) ::kill(p, SIGSTOP);
    frozen_ = true;
  }
  void thaw() {
    for (const pid_t p : pids()) ::kill(p, SIGCONT);
    frozen_ = false;
  }
  // Runs SQL through psql; returns its unaligned, tuples-only output.
  std::string psql(const std::string& sql, const std::string& dbname = "postgres") const {
    const std::string out = dir_ + "/psql.out";
    const std::string sqlf = dir_ + "/psql.sql";
    {
      std::ofstream f(sqlf);
      f << sql;
    }
    chmod(sqlf.c_str(), 0644);
    run(fmt::format("'{}/psql' -X -q -A -t -v ON_ERROR_STOP=1 -h '{}' -U postgres -d '{}' -f '{}' >'{}' 2>&1",
                    bin_, dir_, dbname, sqlf, out),
        "psql");
    std::ifstream f(out);
    std::stringstream ss;
    ss << f.rdbuf();
    return ss.str();
  }

 private:
  std::string ctl(const std::string& args) const {
    return fmt::format("{}'{}/pg_ctl' -D '{}/data' {} >>'{}/pg_ctl.log' 2>&1", as_, bin_, dir_, args, dir_);
  }
  void run(const std::string& cmd, const char* what) const {
    if (std::system(cmd.c_str()) != 0) {
      std::string log;
      for (const char* f : {"initdb.log", "pg_ctl.log", "server.log", "psql.out"}) {
        std::ifstream in(dir_ + "/" + f);
        std::stringstream ss;
        ss << in.rdbuf();
        if (!ss.str().empty())
          log += fmt::format("\n--- {}:\n{}", f,
                             ss.str().substr(ss.str().size() > 2000 ? ss.str().size() - 2000 : 0));
      }
      throw std::runtime_error(fmt::format("{} failed: {}{}", what, cmd, log));
    }
  }
  PgServerOptions opt_;
  int port_ = 5432;
  std::string bin_, dir_, as_;
  bool running_ = false;
  bool frozen_ = false;
};

}  // namespace fogrig::lab_testing
