#include "storage/database_lock.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

extern char** environ;

namespace fogrig::storage {
namespace {

class DatabaseLockTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("fogrig_dblock_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = (dir_ / "rig.db").string();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
  std::string db_;
};

TEST_F(DatabaseLockTest, ASecondHolderIsRefusedWithTheDatabaseAndTheHolderNamed) {
  DatabaseLock first(db_, "fogrigd");
  try {
    DatabaseLock second(db_, "fogrig demo");
    FAIL() << "the second lock was granted";
  } catch (const DatabaseBusyError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(db_), std::string::npos) << m;
    EXPECT_NE(m.find("fogrigd (pid " + std::to_string(::getpid())), std::string::npos) << m;
    EXPECT_NE(m.find("fogrig demo refuses"), std::string::npos) << m;
  }
}

TEST_F(DatabaseLockTest, TheLockIsFreeOnceItsHolderIsGone) {
  { DatabaseLock first(db_, "fogrigd"); }
  EXPECT_NO_THROW(DatabaseLock again(db_, "fogrigd"));
  // The lock file stays behind and means nothing by itself.
  EXPECT_TRUE(std::filesystem::exists(DatabaseLock::lock_path_of(db_)));
  EXPECT_NO_THROW(DatabaseLock third(db_, "fogrig analyze"));
}

TEST_F(DatabaseLockTest, AHolderKilledWithSigkillLeavesNoStaleLock) {
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(ready[0]);
    DatabaseLock held(db_, "fogrigd");
    const char ok = 1;
    (void)!::write(ready[1], &ok, 1);
    for (;;) ::pause();
  }
  ::close(ready[1]);
  char ok = 0;
  ASSERT_EQ(::read(ready[0], &ok, 1), 1);
  ::close(ready[0]);
  EXPECT_THROW(DatabaseLock refused(db_, "fogrig demo"), DatabaseBusyError);
  ::kill(child, SIGKILL);
  int status = 0;
  ::waitpid(child, &status, 0);
  EXPECT_NO_THROW(DatabaseLock after(db_, "fogrig demo"));
}

TEST_F(DatabaseLockTest, AProgramTheHolderStartsDoesNotInheritTheLock) {
  pid_t sleeper = -1;
  {
    DatabaseLock held(db_, "fogrig demo");
    const char* argv[] = {"/bin/sleep", "30", nullptr};
    ASSERT_EQ(::posix_spawn(&sleeper, "/bin/sleep", nullptr, nullptr, const_cast<char**>(argv), environ), 0);
  }
  // The holder released its lock while its child still runs: the database is free.
  EXPECT_NO_THROW(DatabaseLock next(db_, "fogrigd"));
  ::kill(sleeper, SIGKILL);
  int status = 0;
  ::waitpid(sleeper, &status, 0);
}

TEST_F(DatabaseLockTest, AFolderWhereNoLockFileCanBeMadeIsAClearError) {
  const std::string db = (dir_ / "missing-folder" / "rig.db").string();
  try {
    DatabaseLock lock(db, "fogrigd");
    FAIL() << "locked a database in a folder that does not exist";
  } catch (const DatabaseBusyError&) {
    FAIL() << "reported as busy";
  } catch (const StorageError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot create its lock file"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace fogrig::storage
