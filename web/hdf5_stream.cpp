#include "web/hdf5_stream.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <stdlib.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <mutex>
#include <thread>

#include "export/hdf5_export.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"

namespace fogrig::web {
namespace {

class Hdf5Stream : public StreamSource {
 public:
  Hdf5Stream(std::function<void(const std::string&)> write, std::string what)
      : write_(std::move(write)), what_(std::move(what)) {}
  ~Hdf5Stream() override {
    if (worker_.joinable()) worker_.join();
    if (fd_ >= 0) ::close(fd_);
  }
  Hdf5Stream(const Hdf5Stream&) = delete;
  Hdf5Stream& operator=(const Hdf5Stream&) = delete;

  void start(std::function<void()> wake) override {
    worker_ = std::thread([this, wake = std::move(wake)] {
      std::string tmpl = (std::filesystem::temp_directory_path() / "fogrig-export-XXXXXX").string();
      const int fd = ::mkstemp(tmpl.data());
      try {
        if (fd < 0) throw std::runtime_error("cannot create a temporary file in " + tmpl);
        write_(tmpl);
        // libhdf5 wrote the file by its name; the descriptor opened before sees the same inode.
        fd_ = fd;
      } catch (const std::exception& e) {
        spdlog::error("web: {}: {}", what_, e.what());
        if (fd >= 0) ::close(fd);
      }
      if (fd >= 0) ::unlink(tmpl.c_str());
      ready_.store(true);
      wake();
    });
  }

  std::string take() override {
    if (!ready_.load() || done_) return {};
    if (fd_ < 0) {
      done_ = true;
      return {};
    }
    std::string piece(1 << 20, '\0');
    const ssize_t n = ::pread(fd_, piece.data(), piece.size(), offset_);
    if (n <= 0) {
      done_ = true;
      return {};
    }
    offset_ += n;
    piece.resize(static_cast<std::size_t>(n));
    return piece;
  }
  std::string heartbeat() override { return {}; }
  std::string closing() override { return {}; }
  bool finished() const override { return done_; }
  std::chrono::milliseconds heartbeat_interval() const override { return std::chrono::milliseconds(1000); }

 private:
  std::function<void(const std::string&)> write_;
  std::string what_;
  std::thread worker_;
  std::atomic<bool> ready_{false};
  int fd_ = -1;  // written by the worker before ready_, read on the strand after
  off_t offset_ = 0;
  bool done_ = false;
};

}  // namespace

std::shared_ptr<StreamSource> file_export_stream(std::function<void(const std::string& path)> write,
                                                 std::string what) {
  return std::make_shared<Hdf5Stream>(std::move(write), std::move(what));
}

namespace detail {

std::shared_ptr<StreamSource> hdf5_export_stream(std::string db_path, std::int64_t run) {
  return file_export_stream(
      [db_path = std::move(db_path), run](const std::string& path) {
        storage::RunStore store(db_path);
        storage::SampleReader reader(db_path);
        exports::write_run_hdf5(store, reader, run, path);
      },
      fmt::format("export.h5 of run {}", run));
}

}  // namespace detail
}  // namespace fogrig::web
