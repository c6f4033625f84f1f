// The uploader's failure campaigns on a real throwaway PostgreSQL cluster (docs/lab.md, "What
// happens when"): a server that hangs (SIGSTOP, while connected and while connecting), nothing
// listening (connection refused), a read-only lab store, revoked privileges, a full one (a tablespace on a
// small tmpfs) and TLS (verify-full against a CA made here with openssl; a wrong CA refused). During each
// outage the rig database keeps taking new runs (its writer never waits on the uploader), and after it every
// row and chunk of the rig is in the lab exactly once, byte for byte.
#include <fmt/format.h>
#include <gtest/gtest.h>
#include <stdlib.h>
#include <sys/mount.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <functional>
#include <iostream>
#include <memory>
#include <string>
#include <thread>

#include "lab/pg.hpp"
#include "lab/testing/pg_server.hpp"
#include "lab/testing/rig_tables.hpp"
#include "lab/uploader.hpp"

namespace fogrig::lab::campaign {
namespace {

using namespace std::chrono_literals;
using lab_test::RigBuilder;
using SteadyClock = std::chrono::steady_clock;

template <class F>
bool eventually(F f, std::chrono::milliseconds limit = 20s) {
  const auto until = SteadyClock::now() + limit;
  while (SteadyClock::now() < until) {
    if (f()) return true;
    std::this_thread::sleep_for(20ms);
  }
  return f();
}

double seconds_of(const std::function<void()>& f) {
  const auto t0 = SteadyClock::now();
  f();
  return std::chrono::duration<double>(SteadyClock::now() - t0).count();
}

UploaderOptions uploader_options(const std::string& db, const std::string& conninfo, const std::string& rig) {
  UploaderOptions o;
  o.db_path = db;
  o.conninfo = conninfo;
  o.push.rig_id = rig;
  o.push.max_chunk_bytes = 65536;  // many batches
  o.push.timeouts.connect_timeout_s = 2;
  o.push.timeouts.io_timeout_ms = 1000;
  o.push.statement_timeout_ms = 800;
  o.interval = 100ms;
  o.backoff_min = 100ms;
  o.backoff_max = 400ms;
  return o;
}

bool have_postgres() { return lab_testing::postgres_bin_dir().has_value(); }
#define SKIP_WITHOUT_POSTGRES() \
  if (!have_postgres())         \
  GTEST_SKIP() << "no PostgreSQL binaries under /usr/lib/postgresql (scripts/install-deps installs them)"

// A new run written while the lab store is unavailable: it takes as long as it would anyway.
void rig_keeps_writing(const std::string& db, std::uint64_t seed) {
  const double s = seconds_of([&] {
    RigBuilder b(db);
    b.add_run(2000, false, seed);
  });
  EXPECT_LT(s, 5.0) << "the rig's writer waited " << s << " s";
}

TEST(LabCampaign, AServerThatHangsTimesOutNeverHoldsStopAndDrainsOnContinue) {
  SKIP_WITHOUT_POSTGRES();
  lab_testing::PgServer server;
  storage::testing::TempDir tmp;
  const auto db = tmp.file("rig.db"), db2 = tmp.file("rig2.db");
  {
    RigBuilder b(db);
    b.add_run(1500, false, 1);
    RigBuilder b2(db2);
    b2.add_run(300, false, 9);
  }
  // A: connected, then the server stops answering in the middle of its next batch: stop() is
  // prompt even with the default-length io timeout.
  {
    auto o = uploader_options(db, server.conninfo(), "rig-a");
    o.push.timeouts.io_timeout_ms = 60'000;
    LabUploader a(o);
    ASSERT_TRUE(a.flush(20s)) << a.status().last_error;
    server.freeze();
    rig_keeps_writing(db, 2);
    std::this_thread::sleep_for(600ms);  // the next round (every 100 ms) is waiting on the server
    EXPECT_EQ(a.status().consecutive_failures, 0) << a.status().last_error;
    const double stop_s = seconds_of([&] { a.stop(); });
    EXPECT_LT(stop_s, 1.0) << "stop() with a batch hung on the server";
    std::cout << "[ figures ] stop() with a batch hung on a stopped server: " << stop_s * 1000 << " ms\n";
    server.thaw();
  }
  // B: short timeouts. Hung mid-session: the io timeout; then reconnecting to a hung server:
  // the connect timeout. Both shown in the status.
  LabUploader b(uploader_options(db, server.conninfo(), "rig-a"));
  ASSERT_TRUE(b.flush(20s)) << b.status().last_error;
  server.freeze();
  rig_keeps_writing(db, 3);
  const auto t0 = SteadyClock::now();
  ASSERT_TRUE(eventually([&] { return b.status().consecutive_failures >= 1; }, 10s));
  const double noticed_s = std::chrono::duration<double>(SteadyClock::now() - t0).count();
  auto st = b.status();
  EXPECT_FALSE(st.connected);
  EXPECT_NE(st.last_error.find("no answer from the server for 1000 ms (io_timeout"), std::string::npos)
      << st.last_error;
  ASSERT_TRUE(
      eventually([&] { return b.status().last_error.find("connect_timeout") != std::string::npos; }, 15s))
      << b.status().last_error;
  st = b.status();
  EXPECT_NE(st.last_error.find("cannot connect to the lab store: no answer within 2 s"), std::string::npos)
      << st.last_error;
  ASSERT_TRUE(st.backlog);
  EXPECT_GT(st.backlog->rows, 0) << "the run written during the hang is backlog";
  // C: a new uploader whose first connection attempt meets the hung server: stop() is prompt.
  {
    LabUploader c(uploader_options(db2, server.conninfo(), "rig-c"));
    std::this_thread::sleep_for(400ms);
    EXPECT_FALSE(c.status().connected);
    const double stop_s = seconds_of([&] { c.stop(); });
    EXPECT_LT(stop_s, 1.0) << "stop() while connecting to a stopped server";
    std::cout << "[ figures ] hang noticed after " << noticed_s << " s (io_timeout 1 s); stop() while "
              << "connecting to a stopped server: " << stop_s * 1000 << " ms\n";
  }
  // SIGCONT: B drains without help.
  server.thaw();
  ASSERT_TRUE(b.flush(30s)) << b.status().last_error;
  EXPECT_EQ(b.status().backlog->rows, 0);
  PgConnection pg(server.conninfo());
  lab_test::expect_lab_equals_rig(pg, db, "rig-a");
  EXPECT_EQ(cell(pg.exec("SELECT count(*) FROM runs WHERE rig_id = 'rig-a'", "count"), 0, 0), "3");
  EXPECT_EQ(cell(pg.exec("SELECT count(*) FROM runs WHERE rig_id = 'rig-c'", "count"), 0, 0), "0");
}

TEST(LabCampaign, ConnectionRefusedIsShownThenTheBacklogDrainsOnceTheServerListens) {
  SKIP_WITHOUT_POSTGRES();
  storage::testing::TempDir tmp;
  const auto db = tmp.file("rig.db");
  {
    RigBuilder b(db);
    b.add_run(600, false, 1);
  }
  const int port = lab_testing::free_tcp_port();
  LabUploader up(uploader_options(
      db, "host=127.0.0.1 port=" + std::to_string(port) + " user=postgres dbname=postgres", "rig-r"));
  ASSERT_TRUE(eventually([&] { return up.status().consecutive_failures >= 2; }, 10s));
  const auto st = up.status();
  EXPECT_NE(st.last_error.find("Connection refused"), std::string::npos) << st.last_error;
  EXPECT_FALSE(st.connected);
  ASSERT_TRUE(st.backlog);
  EXPECT_GT(st.backlog->rows, 0);
  rig_keeps_writing(db, 2);
  lab_testing::PgServerOptions so;
  so.tcp = true;
  so.port = port;
  lab_testing::PgServer server(so);
  ASSERT_TRUE(up.flush(30s)) << up.status().last_error;
  PgConnection pg(server.tcp_conninfo());
  lab_test::expect_lab_equals_rig(pg, db, "rig-r");
}

TEST(LabCampaign, AReadOnlyLabStorePausesUploadsWithTheCauseNamedThenDrains) {
  SKIP_WITHOUT_POSTGRES();
  lab_testing::PgServer server;
  server.psql("CREATE DATABASE lab");
  storage::testing::TempDir tmp;
  const auto db = tmp.file("rig.db");
  {
    RigBuilder b(db);
    b.add_run(600, false, 1);
  }
  LabUploader up(uploader_options(db, server.conninfo("lab"), "rig-ro"));
  ASSERT_TRUE(up.flush(20s)) << up.status().last_error;
  // Read-only from now on, for new sessions: end the uploader's so that it reconnects.
  server.psql(
      "ALTER DATABASE lab SET default_transaction_read_only = on;"
      "SELECT pg_terminate_backend(pid) FROM pg_stat_activity WHERE datname = 'lab';");
  rig_keeps_writing(db, 2);
  ASSERT_TRUE(eventually([&] { return up.status().last_error.find("read-only") != std::string::npos; }, 15s))
      << up.status().last_error;
  const auto st = up.status();
  EXPECT_NE(st.last_error.find("(the lab store is read-only)"), std::string::npos) << st.last_error;
  EXPECT_GT(st.backlog->rows, 0);
  rig_keeps_writing(db, 3);
  server.psql("ALTER DATABASE lab RESET default_transaction_read_only");
  ASSERT_TRUE(up.flush(30s)) << up.status().last_error;
  PgConnection pg(server.conninfo("lab"));
  lab_test::expect_lab_equals_rig(pg, db, "rig-ro");
  EXPECT_EQ(cell(pg.exec("SELECT count(*) FROM runs", "count"), 0, 0), "3");
}

TEST(LabCampaign, RevokedPrivilegesPauseUploadsWithTheCauseNamedThenDrain) {
  SKIP_WITHOUT_POSTGRES();
  lab_testing::PgServer server;
  // The uploader as an ordinary role owning the lab database (it makes the schema), then its
  // INSERT privilege revoked by the administrator.
  server.psql("CREATE ROLE rig LOGIN; CREATE DATABASE lab OWNER rig");
  storage::testing::TempDir tmp;
  const auto db = tmp.file("rig.db");
  {
    RigBuilder b(db);
    b.add_run(600, false, 1);
  }
  const std::string as_rig = fmt::format("host={} port={} user=rig dbname=lab", server.dir(), server.port());
  LabUploader up(uploader_options(db, as_rig, "rig-p"));
  ASSERT_TRUE(up.flush(20s)) << up.status().last_error;
  server.psql("REVOKE INSERT ON ALL TABLES IN SCHEMA public FROM rig", "lab");
  rig_keeps_writing(db, 2);
  ASSERT_TRUE(
      eventually([&] { return up.status().last_error.find("permission denied") != std::string::npos; }, 15s))
      << up.status().last_error;
  const auto st = up.status();
  EXPECT_NE(st.last_error.find("(the lab store refuses this user: privileges)"), std::string::npos)
      << st.last_error;
  EXPECT_GT(st.backlog->rows, 0);
  server.psql("GRANT INSERT ON ALL TABLES IN SCHEMA public TO rig", "lab");
  ASSERT_TRUE(up.flush(30s)) << up.status().last_error;
  PgConnection pg(server.conninfo("lab"));
  lab_test::expect_lab_equals_rig(pg, db, "rig-p");
}

// A tmpfs mounted for the test, unmounted (lazily, after the server that used it) at the end.
struct Tmpfs {
  std::string dir;
  bool mounted = false;
  explicit Tmpfs(const std::string& d, const std::string& size) : dir(d) {
    std::filesystem::create_directories(dir);
    mounted = ::mount("tmpfs", dir.c_str(), "tmpfs", 0, ("size=" + size + ",mode=0755").c_str()) == 0;
  }
  bool resize(const std::string& size) {
    return ::mount("tmpfs", dir.c_str(), "tmpfs", MS_REMOUNT, ("size=" + size + ",mode=0755").c_str()) == 0;
  }
  ~Tmpfs() {
    if (mounted) ::umount2(dir.c_str(), MNT_DETACH);
  }
};

TEST(LabCampaign, AFullLabStorePausesUploadsWithTheCauseNamedThenDrains) {
  SKIP_WITHOUT_POSTGRES();
  storage::testing::TempDir tmp;
  Tmpfs fs(tmp.file("tablespace"), "1m");  // destroyed after the server below
  if (!fs.mounted)
    GTEST_SKIP() << "mounting a tmpfs is not permitted here (" << std::strerror(errno)
                 << "): the disk-full campaign needs root";
  std::filesystem::permissions(tmp.file(""), std::filesystem::perms::others_exec,
                               std::filesystem::perm_options::add);
  lab_testing::PgServer server;
  server.give_to_server(fs.dir);
  server.psql("CREATE TABLESPACE small LOCATION '" + fs.dir + "'");
  server.psql("CREATE DATABASE lab");
  server.psql(
      "ALTER DATABASE lab SET default_tablespace = small; ALTER DATABASE lab SET temp_tablespaces = small");
  const auto db = tmp.file("rig.db");
  {
    RigBuilder b(db);
    b.add_run(60'000, false, 1);  // ~1.4 MB of chunks: more than the 1 MB tablespace holds
  }
  LabUploader up(uploader_options(db, server.conninfo("lab"), "rig-full"));
  ASSERT_TRUE(
      eventually([&] { return up.status().last_error.find("disk is full") != std::string::npos; }, 20s))
      << up.status().last_error;
  auto st = up.status();
  EXPECT_NE(st.last_error.find("No space left on device"), std::string::npos) << st.last_error;
  EXPECT_GT(st.backlog->rows, 0);
  EXPECT_GE(st.batches, 1) << "some batches went in before the disk filled";
  rig_keeps_writing(db, 2);
  ASSERT_TRUE(fs.resize("64m"));
  ASSERT_TRUE(up.flush(30s)) << up.status().last_error;
  PgConnection pg(server.conninfo("lab"));
  lab_test::expect_lab_equals_rig(pg, db, "rig-full");
  up.stop();
}

// openssl at test time: a CA, and a server certificate for localhost / 127.0.0.1 signed by it.
void make_ca(const std::string& dir, const std::string& name) {
  const std::string cmd = fmt::format(
      "cd '{0}' && openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 2 "
      "-keyout {1}.key -out {1}.crt -subj '/CN=fogrig test {1}' >openssl.log 2>&1",
      dir, name);
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
}

TEST(LabCampaign, TlsVerifyFullUploadsAndAWrongRootCaIsRefused) {
  SKIP_WITHOUT_POSTGRES();
  if (std::system("command -v openssl >/dev/null") != 0) GTEST_SKIP() << "no openssl CLI";
  storage::testing::TempDir tmp;
  const std::string certs = tmp.file("tls");
  std::filesystem::create_directories(certs);
  make_ca(certs, "ca");
  make_ca(certs, "other-ca");
  const std::string server_cmd = fmt::format(
      "cd '{}' && openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -keyout server.key "
      "-out server.csr -subj /CN=localhost >>openssl.log 2>&1 && printf "
      "'subjectAltName=DNS:localhost,IP:127.0.0.1' >san.ext && openssl x509 -req -in server.csr -CA ca.crt "
      "-CAkey ca.key -CAcreateserial -days 2 -extfile san.ext -out server.crt >>openssl.log 2>&1 && chmod "
      "600 "
      "server.key && chmod 755 .",
      certs);
  ASSERT_EQ(std::system(server_cmd.c_str()), 0) << server_cmd;
  lab_testing::PgServerOptions so;
  so.tcp = true;
  so.start = false;
  so.settings =
      fmt::format("-c ssl=on -c ssl_cert_file='{0}/server.crt' -c ssl_key_file='{0}/server.key'", certs);
  lab_testing::PgServer server(so);
  server.give_to_server(certs + "/server.key");
  server.give_to_server(certs + "/server.crt");
  std::filesystem::permissions(tmp.file(""), std::filesystem::perms::others_exec,
                               std::filesystem::perm_options::add);
  server.start();
  const auto db = tmp.file("rig.db");
  {
    RigBuilder b(db);
    b.add_run(600, false, 1);
  }
  const std::string tls = server.tcp_conninfo("postgres", "localhost") + " sslmode=verify-full";
  {
    LabUploader wrong(uploader_options(db, tls + " sslrootcert=" + certs + "/other-ca.crt", "rig-tls"));
    ASSERT_TRUE(eventually([&] { return wrong.status().consecutive_failures >= 1; }, 10s));
    const auto st = wrong.status();
    EXPECT_NE(st.last_error.find("certificate verify failed"), std::string::npos) << st.last_error;
    EXPECT_FALSE(st.connected);
  }
  const std::string good = tls + " sslrootcert=" + certs + "/ca.crt";
  LabUploader up(uploader_options(db, good, "rig-tls"));
  ASSERT_TRUE(up.flush(20s)) << up.status().last_error;
  PgConnection pg(good);
  EXPECT_EQ(cell(pg.exec("SELECT ssl FROM pg_stat_ssl WHERE pid = pg_backend_pid()", "ssl"), 0, 0), "t");
  lab_test::expect_lab_equals_rig(pg, db, "rig-tls");
}

}  // namespace
}  // namespace fogrig::lab::campaign
