// Linked into every test executable that opens pseudo-terminals or starts the virtual rig
// (FOGRIG_PTY_TEST_EXECUTABLES in cmake/testing.cmake), so that such tests can run in parallel.
//
// The hazard: the kernel hands a closed /dev/pts number to the next pty at once. A daemon that
// reopens its IMU's device after the emulator closed it (a pulled cable, a test's teardown) could
// open the pty another test just created and read that test's frames away.
//
// The cure: before the first test runs, the process moves into a mount namespace of its own with
// a private devpts instance (what containers do), which every child it starts (fogrigd, fogrig sim,
// fogrig demo) inherits: its ptys are numbered apart from every other process's. This needs
// CAP_SYS_ADMIN (CI runs as root). Without it the process instead takes an exclusive flock on
// /tmp/fogrig-test-ptys.lock for its lifetime, so the pty tests of every checkout on the machine
// run one at a time, as they did before. FOGRIG_SHARED_PTYS=1 skips both.
//
// Done in a gtest environment's SetUp, so listing the tests (gtest_discover_tests at build time)
// neither mounts nor waits for the lock.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sched.h>
#include <sys/file.h>
#include <sys/mount.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

namespace {

// The namespace and the devpts instance; false (with the reason in `why`) when not permitted.
bool private_devpts(std::string& why) {
  if (::unshare(CLONE_NEWNS) != 0) {
    why = std::string("unshare(CLONE_NEWNS): ") + std::strerror(errno);
    return false;
  }
  // Keep our mounts out of the parent namespace (and the parent's new ones out of ours).
  if (::mount(nullptr, "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) {
    why = std::string("making / private: ") + std::strerror(errno);
    return false;
  }
  if (::mount("devpts", "/dev/pts", "devpts", MS_NOSUID | MS_NOEXEC, "newinstance,ptmxmode=0666,mode=0620") !=
      0) {
    why = std::string("mounting a devpts instance: ") + std::strerror(errno);
    return false;
  }
  if (::mount("/dev/pts/ptmx", "/dev/ptmx", nullptr, MS_BIND, nullptr) != 0) {
    why = std::string("binding /dev/ptmx: ") + std::strerror(errno);
    return false;
  }
  return true;
}

class PrivatePtys : public ::testing::Environment {
 public:
  void SetUp() override {
    const char* shared = std::getenv("FOGRIG_SHARED_PTYS");
    if (shared != nullptr && std::string(shared) == "1") return;
    std::string why;
    if (private_devpts(why)) return;
    // Held until the process exits (O_CLOEXEC: the children it starts do not keep it).
    const int fd = ::open("/tmp/fogrig-test-ptys.lock", O_RDWR | O_CREAT | O_CLOEXEC, 0666);
    if (fd < 0) {
      std::fprintf(stderr, "private_ptys: no private devpts (%s) and no lock file: %s\n", why.c_str(),
                   std::strerror(errno));
      return;
    }
    while (::flock(fd, LOCK_EX) != 0 && errno == EINTR) {
    }
  }
};

// NOLINTNEXTLINE(cert-err58-cpp): registration before main is how gtest environments are added.
[[maybe_unused]] ::testing::Environment* const kPrivatePtys =
    ::testing::AddGlobalTestEnvironment(new PrivatePtys);

}  // namespace
