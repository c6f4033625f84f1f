#include "lab/pg.hpp"

#include <fmt/format.h>
#include <libpq-fe.h>
#include <sys/socket.h>

#include <cstdlib>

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

}  // namespace

PgConnection::PgConnection(const std::string& conninfo) {
  // Defaults the string can override: connect_timeout (a lab store that does not answer fails
  // the push, not hangs it), TCP keepalives (a dead peer is noticed after ~25 s idle) and
  // tcp_user_timeout (data unacknowledged for 30 s drops the connection). Unix sockets ignore
  // the TCP ones.
  const char* keys[] = {"connect_timeout",  "keepalives",       "keepalives_idle", "keepalives_interval",
                        "keepalives_count", "tcp_user_timeout", "dbname",          nullptr};
  const char* values[] = {"10", "1", "10", "5", "3", "30000", conninfo.c_str(), nullptr};
  conn_ = PQconnectdbParams(keys, values, /*expand_dbname=*/1);
  if (!conn_) throw LabError("lab store: out of memory creating a connection", LabErrorKind::connection);
  if (PQstatus(conn_) != CONNECTION_OK) {
    const std::string msg = trimmed(PQerrorMessage(conn_));
    PQfinish(conn_);
    conn_ = nullptr;
    throw LabError(fmt::format("cannot connect to the lab store: {}", msg), LabErrorKind::connection);
  }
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
  if (r) PQclear(r);
  throw LabError(fmt::format("lab store: {}: {}", what, msg),
                 lost ? LabErrorKind::connection : LabErrorKind::server);
}

PgResult PgConnection::exec(std::string_view sql, std::string_view what) {
  const std::string s(sql);
  PGresult* r = PQexec(conn_, s.c_str());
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
  PGresult* r = PQexecParams(conn_, s.c_str(), static_cast<int>(values.size()), nullptr, values.data(),
                             nullptr, nullptr, 0);
  const auto st = r ? PQresultStatus(r) : PGRES_FATAL_ERROR;
  if (st != PGRES_COMMAND_OK && st != PGRES_TUPLES_OK) fail(what, r);
  return PgResult(r);
}

void PgConnection::begin_copy(std::string_view copy_sql, std::string_view what) {
  const std::string s(copy_sql);
  PGresult* r = PQexec(conn_, s.c_str());
  if (!r || PQresultStatus(r) != PGRES_COPY_IN) fail(what, r);
  PQclear(r);
}

void PgConnection::put_copy(std::string_view data, std::string_view what) {
  if (data.empty()) return;
  if (PQputCopyData(conn_, data.data(), static_cast<int>(data.size())) != 1) fail(what);
}

void PgConnection::end_copy(std::string_view what) {
  if (PQputCopyEnd(conn_, nullptr) != 1) fail(what);
  PGresult* r = PQgetResult(conn_);
  if (!r || PQresultStatus(r) != PGRES_COMMAND_OK) fail(what, r);
  PQclear(r);
  while ((r = PQgetResult(conn_)) != nullptr) PQclear(r);
}

}  // namespace fogrig::lab
