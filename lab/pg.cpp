#include "lab/pg.hpp"

#include <fmt/format.h>
#include <libpq-fe.h>
#include <poll.h>
#include <sys/socket.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>

namespace fogrig::lab {

std::string_view to_string(LabErrorKind k) {
  switch (k) {
    case LabErrorKind::connection:
      return "connection";
    case LabErrorKind::schema:
      return "schema";
    case LabErrorKind::server:
      return "server";
  }
  return "server";
}

void PgResultFree::operator()(pg_result* r) const { PQclear(r); }

std::string cell(const PgResult& r, int row, int col) {
  if (PQgetisnull(r.get(), row, col)) return {};
  return {PQgetvalue(r.get(), row, col), static_cast<std::size_t>(PQgetlength(r.get(), row, col))};
}

int rows(const PgResult& r) { return PQntuples(r.get()); }

std::int64_t affected_rows(const PgResult& r) { return std::atoll(PQcmdTuples(r.get())); }

namespace {

// libpq's message on one line: its lines joined with "; ", the indents dropped.
std::string trimmed(const char* s) {
  std::string in = s ? s : "", m;
  bool line_break = false;
  for (const char ch : in) {
    if (ch == '\n') {
      line_break = true;
    } else if (line_break && (ch == '\t' || ch == ' ')) {
      continue;
    } else {
      if (line_break && !m.empty()) m += "; ";
      line_break = false;
      m += ch;
    }
  }
  return m;
}

using SteadyClock = std::chrono::steady_clock;
constexpr int kCancelPollMs = 100;

// The connect_timeout the connection uses (the conninfo's, else ours); ≤ 0: none.
int effective_connect_timeout_s(pg_conn* conn, int fallback) {
  int t = fallback;
  if (PQconninfoOption* opts = PQconninfo(conn)) {
    for (PQconninfoOption* o = opts; o->keyword; ++o)
      if (std::strcmp(o->keyword, "connect_timeout") == 0 && o->val && *o->val) t = std::atoi(o->val);
    PQconninfoFree(opts);
  }
  return t;
}

}  // namespace

PgConnection::PgConnection(const std::string& conninfo, PgTimeouts timeouts) : timeouts_(timeouts) {
  // Defaults the string can override: connect_timeout (a lab store that does not answer fails
  // the push, not hangs it), TCP keepalives (a dead peer is noticed after ~25 s idle) and
  // tcp_user_timeout (data unacknowledged for 30 s drops the connection). Unix sockets ignore
  // the TCP ones. The connection is made with PQconnectPoll, so the wait can be cancelled.
  const std::string connect_s = std::to_string(std::max(1, timeouts_.connect_timeout_s));
  const char* keys[] = {"connect_timeout",  "keepalives",       "keepalives_idle", "keepalives_interval",
                        "keepalives_count", "tcp_user_timeout", "dbname",          nullptr};
  const char* values[] = {connect_s.c_str(), "1", "10", "5", "3", "30000", conninfo.c_str(), nullptr};
  conn_ = PQconnectStartParams(keys, values, /*expand_dbname=*/1);
  if (!conn_) throw LabError("lab store: out of memory creating a connection", LabErrorKind::connection);
  auto give_up = [this](const std::string& why) {
    PQfinish(conn_);
    conn_ = nullptr;
    throw LabError(fmt::format("cannot connect to the lab store: {}", why), LabErrorKind::connection);
  };
  if (PQstatus(conn_) == CONNECTION_BAD) give_up(trimmed(PQerrorMessage(conn_)));
  // libpq leaves connect_timeout to the caller of PQconnectPoll; as libpq, at least 2 s.
  int limit_s = effective_connect_timeout_s(conn_, timeouts_.connect_timeout_s);
  if (limit_s > 0) limit_s = std::max(2, limit_s);
  const auto deadline = SteadyClock::now() + std::chrono::seconds(limit_s);
  PostgresPollingStatusType st = PGRES_POLLING_WRITING;
  while (st != PGRES_POLLING_OK) {
    if (st == PGRES_POLLING_FAILED) give_up(trimmed(PQerrorMessage(conn_)));
    if (timeouts_.cancel && timeouts_.cancel->load()) give_up("interrupted");
    int slice = -1;
    if (limit_s > 0) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - SteadyClock::now()).count();
      if (left <= 0)
        give_up(fmt::format("no answer within {} s (connect_timeout; the server is down or hangs)", limit_s));
      slice = static_cast<int>(left);
    }
    if (timeouts_.cancel) slice = slice < 0 ? kCancelPollMs : std::min(slice, kCancelPollMs);
    pollfd p{PQsocket(conn_), static_cast<short>(st == PGRES_POLLING_READING ? POLLIN : POLLOUT), 0};
    if (p.fd < 0) {  // no socket (between hosts of a list): let libpq go on
      st = PQconnectPoll(conn_);
      continue;
    }
    const int n = ::poll(&p, 1, slice);
    if (n < 0 && errno != EINTR) give_up(fmt::format("poll: {}", std::strerror(errno)));
    if (n > 0) st = PQconnectPoll(conn_);
  }
  if (PQsetnonblocking(conn_, 1) != 0) give_up(trimmed(PQerrorMessage(conn_)));
  PQsetNoticeProcessor(
      conn_, [](void*, const char*) {},
      nullptr);  // NOTICEs (e.g. "relation exists, skipping") are not errors
}

void PgConnection::interrupt() {
  if (!conn_) return;
  const int fd = PQsocket(conn_);
  if (fd >= 0) ::shutdown(fd, SHUT_RDWR);
}

PgConnection::~PgConnection() {
  if (conn_) PQfinish(conn_);
}

void PgConnection::fail(std::string_view what, pg_result* r) const {
  std::string msg = trimmed(r ? PQresultErrorMessage(r) : PQerrorMessage(conn_));
  if (msg.empty()) msg = trimmed(PQerrorMessage(conn_));
  // Connection trouble: the connection is gone, the error is libpq's own (no SQLSTATE: e.g.
  // "server closed the connection unexpectedly"), or the server says so (class 08, or 57P01-3:
  // shut down by an administrator, crash recovery, starting up).
  const char* state = r ? PQresultErrorField(r, PG_DIAG_SQLSTATE) : nullptr;
  const std::string code = state ? state : "";
  const bool lost = PQstatus(conn_) != CONNECTION_OK || code.empty() || code.rfind("08", 0) == 0 ||
                    code == "57P01" || code == "57P02" || code == "57P03";
  // The causes an operator acts on, named whatever the server's language.
  std::string cause;
  if (code == "25006") cause = " (the lab store is read-only)";
  if (code == "53100") cause = " (the lab store's disk is full)";
  if (code == "42501") cause = " (the lab store refuses this user: privileges)";
  if (r) PQclear(r);
  throw LabError(fmt::format("lab store: {}: {}{}", what, msg, cause),
                 lost ? LabErrorKind::connection : LabErrorKind::server);
}

void PgConnection::fail_wait(std::string_view what, bool cancelled) const {
  const int fd = PQsocket(conn_);
  if (fd >= 0) ::shutdown(fd, SHUT_RDWR);  // the connection is unusable mid-protocol: end it
  if (cancelled) throw LabError(fmt::format("lab store: {}: interrupted", what), LabErrorKind::connection);
  throw LabError(fmt::format("lab store: {}: no answer from the server for {} ms (io_timeout: the server "
                             "hangs or the network is down)",
                             what, timeouts_.io_timeout_ms),
                 LabErrorKind::connection);
}

void PgConnection::wait_socket(bool write, std::string_view what) const {
  const bool bounded = timeouts_.io_timeout_ms > 0;
  const auto deadline = SteadyClock::now() + std::chrono::milliseconds(timeouts_.io_timeout_ms);
  for (;;) {
    if (timeouts_.cancel && timeouts_.cancel->load()) fail_wait(what, true);
    int slice = -1;
    if (bounded) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(deadline - SteadyClock::now()).count();
      if (left <= 0) fail_wait(what, false);
      slice = static_cast<int>(left);
    }
    if (timeouts_.cancel) slice = slice < 0 ? kCancelPollMs : std::min(slice, kCancelPollMs);
    pollfd p{PQsocket(conn_), static_cast<short>(POLLIN | (write ? POLLOUT : 0)), 0};
    if (p.fd < 0) fail(what);
    const int n = ::poll(&p, 1, slice);
    if (n > 0) return;
    if (n < 0 && errno != EINTR) fail(what);
  }
}

std::vector<std::string> PgConnection::notifications(int wait_ms, std::string_view what) {
  if (wait_ms > 0) {
    pollfd p{PQsocket(conn_), POLLIN, 0};
    if (p.fd < 0) fail(what);
    if (::poll(&p, 1, wait_ms) < 0 && errno != EINTR) fail(what);
  }
  if (!PQconsumeInput(conn_)) fail(what);
  std::vector<std::string> out;
  while (PGnotify* n = PQnotifies(conn_)) {
    out.emplace_back(n->relname);
    PQfreemem(n);
  }
  return out;
}

void PgConnection::flush(std::string_view what) {
  for (;;) {
    const int r = PQflush(conn_);
    if (r == 0) return;
    if (r < 0) fail(what);
    wait_socket(true, what);
    if (!PQconsumeInput(conn_)) fail(what);
  }
}

pg_result* PgConnection::next_result(std::string_view what) {
  while (PQisBusy(conn_)) {
    wait_socket(false, what);
    if (!PQconsumeInput(conn_)) fail(what);
  }
  return PQgetResult(conn_);
}

pg_result* PgConnection::collect(std::string_view what) {
  PgResult keep;
  while (pg_result* r = next_result(what)) {
    const auto st = PQresultStatus(r);
    if (st == PGRES_COPY_IN || st == PGRES_COPY_OUT || st == PGRES_COPY_BOTH) return r;  // the COPY goes on
    const bool kept_error = keep && PQresultStatus(keep.get()) == PGRES_FATAL_ERROR;
    if (kept_error)
      PQclear(r);
    else
      keep.reset(r);
  }
  return keep.release();
}

PgResult PgConnection::exec(std::string_view sql, std::string_view what) {
  const std::string s(sql);
  if (!PQsendQuery(conn_, s.c_str())) fail(what);
  flush(what);
  PGresult* r = collect(what);
  const auto st = r ? PQresultStatus(r) : PGRES_FATAL_ERROR;
  if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) fail(what, r);
  return PgResult(r);
}

PgResult PgConnection::exec_params(std::string_view sql, const std::vector<std::string>& params,
                                   std::string_view what) {
  const std::string s(sql);
  std::vector<const char*> values;
  values.reserve(params.size());
  for (const auto& p : params) values.push_back(p.c_str());
  if (!PQsendQueryParams(conn_, s.c_str(), static_cast<int>(values.size()), nullptr, values.data(), nullptr,
                         nullptr, 0))
    fail(what);
  flush(what);
  PGresult* r = collect(what);
  const auto st = r ? PQresultStatus(r) : PGRES_FATAL_ERROR;
  if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) fail(what, r);
  return PgResult(r);
}

void PgConnection::begin_copy(std::string_view copy_sql, std::string_view what) {
  const std::string s(copy_sql);
  if (!PQsendQuery(conn_, s.c_str())) fail(what);
  flush(what);
  PGresult* r = collect(what);
  if (!r || PQresultStatus(r) != PGRES_COPY_IN) fail(what, r);
  PQclear(r);
}

void PgConnection::put_copy(std::string_view data, std::string_view what) {
  if (data.empty()) return;
  for (;;) {
    const int r = PQputCopyData(conn_, data.data(), static_cast<int>(data.size()));
    if (r == 1) {
      // Send it now, waiting for room as the blocking mode would: libpq's output buffer left to
      // grow moves its unsent rest after every partial send (a 10 h back-fill took 2.7× longer).
      flush(what);
      return;
    }
    if (r < 0) fail(what);
    wait_socket(true, what);  // the send buffer is full: wait for the server to take it
    if (!PQconsumeInput(conn_) || PQflush(conn_) < 0) fail(what);
  }
}

void PgConnection::end_copy(std::string_view what) {
  for (;;) {
    const int r = PQputCopyEnd(conn_, nullptr);
    if (r == 1) break;
    if (r < 0) fail(what);
    wait_socket(true, what);
    if (!PQconsumeInput(conn_) || PQflush(conn_) < 0) fail(what);
  }
  flush(what);
  PGresult* r = collect(what);
  if (!r || PQresultStatus(r) != PGRES_COMMAND_OK) fail(what, r);
  PQclear(r);
}

}  // namespace fogrig::lab
