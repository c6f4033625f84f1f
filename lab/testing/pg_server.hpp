// A throwaway PostgreSQL cluster for the lab tests and bench (header-only; not part of the
// library API).
//
// PgServer runs `initdb` into a fresh temp dir and `pg_ctl start` with the server listening
// only on a unix socket in that dir (no TCP), fsync off (a killed server keeps what it
// committed: the OS holds it; synchronous_commit stays on); the destructor stops it (immediate)
// and removes the dir. Binaries: the newest /usr/lib/postgresql/<N>/bin. initdb refuses root:
// as root, the commands run as the `postgres` user (Debian's package creates it) via runuser,
// and the dir is chown-ed to it. stop() / start() / kill_immediately() let the campaigns take
// the server away mid-upload. Throws std::runtime_error naming the command and its log.
#pragma once

#include <fmt/format.h>
#include <stdlib.h>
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

namespace fogrig::lab_testing {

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
  PgServer() {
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
    start();
  }
  ~PgServer() {
    if (running_) std::system(ctl("stop -m immediate").c_str());
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  PgServer(const PgServer&) = delete;
  PgServer& operator=(const PgServer&) = delete;

  // A libpq connection string to the `postgres` database as the superuser `postgres`.
  std::string conninfo(const std::string& dbname = "postgres") const {
    return fmt::format("host={} port=5432 user=postgres dbname={}", dir_, dbname);
  }
  std::string url(const std::string& dbname = "postgres") const {
    std::string host;
    for (const char ch : dir_) host += ch == '/' ? std::string("%2F") : std::string(1, ch);
    return fmt::format("postgresql://postgres@{}:5432/{}", host, dbname);
  }
  const std::string& dir() const { return dir_; }
  const std::string& bin_dir() const { return bin_; }

  void start() {
    run(ctl(fmt::format(
            "start -w -t 60 -l '{}/server.log' -o \"-c listen_addresses='' -c unix_socket_directories='{}' "
            "-c fsync=off\"",
            dir_, dir_)),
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
  std::string bin_, dir_, as_;
  bool running_ = false;
};

}  // namespace fogrig::lab_testing
