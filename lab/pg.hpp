// A small RAII wrapper over one libpq connection (lab-internal), and the lab's typed error.
//
// PgConnection owns a PGconn (closed by its destructor); PgResult owns a PGresult (PQclear).
// Every failure throws LabError with a kind the caller branches on — connection (cannot
// connect, or the connection dropped: retry later), schema (the lab's schema is newer than this
// build, or damaged), server (the server refused a statement) — and a message naming what was
// being done (the table, the row) and libpq's message. One connection per thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

struct pg_conn;
struct pg_result;

namespace fogrig::lab {

enum class LabErrorKind { connection, schema, server };

std::string_view to_string(LabErrorKind k);

class LabError : public std::runtime_error {
 public:
  LabError(const std::string& what, LabErrorKind kind) : std::runtime_error(what), kind_(kind) {}
  LabErrorKind kind() const { return kind_; }

 private:
  LabErrorKind kind_;
};

struct PgResultFree {
  void operator()(pg_result* r) const;
};
using PgResult = std::unique_ptr<pg_result, PgResultFree>;

// Text of a result cell (row, col), "" for NULL.
std::string cell(const PgResult& r, int row, int col);
int rows(const PgResult& r);
// Rows an INSERT/UPDATE/DELETE affected (PQcmdTuples).
std::int64_t affected_rows(const PgResult& r);

// Client-side limits of one connection. TCP keepalives and tcp_user_timeout cannot see a server
// that is alive but does not answer (a stopped process: its kernel still acknowledges), and
// statement_timeout runs in the server: io_timeout_ms is the client's own bound on every wait.
struct PgTimeouts {
  int connect_timeout_s = 10;   // the connection attempt, unless the conninfo sets connect_timeout
  int io_timeout_ms = 150'000;  // no progress from the server for this long: LabError(connection)
  // Non-null: polled at least every 100 ms while waiting (connecting included); once true the
  // wait ends with LabError(connection) "interrupted". Must outlive the connection.
  const std::atomic<bool>* cancel = nullptr;
};

class PgConnection {
 public:
  // Connects with a libpq connection string or URL (postgresql://...). Throws LabError(connection)
  // naming the server's message. Unless the string sets them: connect_timeout (timeouts), TCP
  // keepalives (idle 10 s, interval 5 s, count 3) and tcp_user_timeout 30 s. Every call waits on
  // the server through poll() bounded by timeouts.io_timeout_ms and timeouts.cancel.
  explicit PgConnection(const std::string& conninfo, PgTimeouts timeouts = {});
  ~PgConnection();
  PgConnection(const PgConnection&) = delete;
  PgConnection& operator=(const PgConnection&) = delete;

  // Runs SQL (one or more statements); `what` names the operation for the error message.
  PgResult exec(std::string_view sql, std::string_view what);
  // One statement with text parameters $1..$n.
  PgResult exec_params(std::string_view sql, const std::vector<std::string>& params, std::string_view what);

  // COPY ... FROM STDIN: begin_copy, put_copy (any number of times), end_copy.
  void begin_copy(std::string_view copy_sql, std::string_view what);
  void put_copy(std::string_view data, std::string_view what);
  void end_copy(std::string_view what);

  // LISTEN's side: waits up to wait_ms (0: not at all) for the server to send something, reads
  // what came, and returns the channels of the notifications received since the last call (exec
  // collects them too, in order). Throws LabError(connection) when the connection failed.
  std::vector<std::string> notifications(int wait_ms, std::string_view what);

  // The connection is non-blocking: use the calls above, not PQexec on the handle.
  pg_conn* handle() const { return conn_; }

  // Thread-safe while the connection exists: shuts its socket down, so a call blocked on the
  // server in another thread fails at once (LabError connection) and the connection is dead.
  void interrupt();

 private:
  [[noreturn]] void fail(std::string_view what, pg_result* r = nullptr) const;
  [[noreturn]] void fail_wait(std::string_view what, bool cancelled) const;
  // Waits until the socket is readable (or writable too when `write`); throws at the timeout.
  void wait_socket(bool write, std::string_view what) const;
  void flush(std::string_view what);
  // Every result of the query sent: the first error, else the last one.
  pg_result* collect(std::string_view what);
  pg_result* next_result(std::string_view what);
  PgTimeouts timeouts_;
  pg_conn* conn_ = nullptr;
};

}  // namespace fogrig::lab
