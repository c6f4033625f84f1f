#include "export/hdf5_file.hpp"

#include <zlib.h>

#include <algorithm>
#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>

namespace fogrig::exports::h5 {
namespace {

struct Quiet {
  Quiet() { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); }
};

}  // namespace

Handle create_file(const std::string& path) {
  static const Quiet quiet;
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "file access list");
  // Objects in the 1.8 format (dense attribute storage, compact groups), which h5py and MATLAB read.
  check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_LATEST), "libver bounds");
  Handle fcpl(H5Pcreate(H5P_FILE_CREATE), H5Pclose, "file creation list");
  check(H5Pset_obj_track_times(fcpl.get(), false), "track times /");
  return {H5Fcreate(path.c_str(), H5F_ACC_TRUNC, fcpl.get(), fapl.get()), H5Fclose, "create " + path};
}

Handle create_group(hid_t parent, const std::string& name) {
  Handle gcpl(H5Pcreate(H5P_GROUP_CREATE), H5Pclose, "group creation list");
  check(H5Pset_obj_track_times(gcpl.get(), false), "track times " + name);
  return {H5Gcreate2(parent, name.c_str(), H5P_DEFAULT, gcpl.get(), H5P_DEFAULT), H5Gclose, "group " + name};
}

Handle untimed_dataset_list() {
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "dataset creation list");
  check(H5Pset_obj_track_times(dcpl.get(), false), "track times");
  return dcpl;
}

Handle string_type() {
  Handle t(H5Tcopy(H5T_C_S1), H5Tclose, "string type");
  check(H5Tset_size(t.get(), H5T_VARIABLE), "string type size");
  check(H5Tset_cset(t.get(), H5T_CSET_UTF8), "string type cset");
  return t;
}

namespace {

void write_attr(hid_t obj, const std::string& name, hid_t type, const void* value) {
  Handle space(H5Screate(H5S_SCALAR), H5Sclose, "attribute space");
  Handle a(H5Acreate2(obj, name.c_str(), type, space.get(), H5P_DEFAULT, H5P_DEFAULT), H5Aclose,
           "attribute " + name);
  check(H5Awrite(a.get(), type, value), "write attribute " + name);
}

}  // namespace

void attr_string(hid_t obj, const std::string& name, const std::string& value) {
  const Handle t = string_type();
  const char* p = value.c_str();
  write_attr(obj, name, t.get(), &p);
}
void attr_double(hid_t obj, const std::string& name, double value) {
  write_attr(obj, name, H5T_NATIVE_DOUBLE, &value);
}
void attr_int(hid_t obj, const std::string& name, std::int64_t value) {
  write_attr(obj, name, H5T_NATIVE_INT64, &value);
}

void string_dataset(hid_t parent, const std::string& name, const std::string& value) {
  const Handle t = string_type();
  Handle space(H5Screate(H5S_SCALAR), H5Sclose, "dataset space");
  const Handle dcpl = untimed_dataset_list();
  Handle d(H5Dcreate2(parent, name.c_str(), t.get(), space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
           H5Dclose, "dataset " + name);
  const char* p = value.c_str();
  check(H5Dwrite(d.get(), t.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &p), "write " + name);
}

struct ChunkPool::Impl {
  struct Job {
    hid_t dataset;
    std::uint64_t index, elems;
    std::size_t elem_size;
    std::vector<unsigned char> raw;
    std::uint64_t seq = 0;  // submission order: chunks are stored in it (the same run, the same bytes)
  };
  int deflate;
  std::size_t max_pending;
  std::mutex mu;
  std::condition_variable cv;
  std::deque<Job> jobs;
  std::size_t busy = 0;
  std::uint64_t submitted = 0, stored = 0;  // chunks submitted; chunks stored (in submission order)
  bool stop = false;
  std::exception_ptr error;
  std::vector<std::thread> workers;

  void work(Job& j) {
    std::vector<unsigned char> shuffled(j.raw.size());
    if (j.elem_size > 1) {
      for (std::size_t b = 0; b < j.elem_size; ++b) {
        unsigned char* out = shuffled.data() + b * j.elems;
        const unsigned char* in = j.raw.data() + b;
        for (std::uint64_t i = 0; i < j.elems; ++i) out[i] = in[i * j.elem_size];
      }
    } else {
      shuffled = j.raw;
    }
    uLongf size = compressBound(static_cast<uLong>(shuffled.size()));
    std::vector<unsigned char> packed(size);
    if (compress2(packed.data(), &size, shuffled.data(), static_cast<uLong>(shuffled.size()), deflate) !=
        Z_OK)
      throw Hdf5Error("hdf5: deflate of a chunk failed");
    const hsize_t offset[1] = {j.index * j.elems};
    std::unique_lock lock(mu);
    cv.wait(lock, [&] { return stored == j.seq || error || stop; });
    if (error || stop) return;
    check(H5Dwrite_chunk(j.dataset, H5P_DEFAULT, 0, offset, size, packed.data()), "write a chunk");
    ++stored;
    cv.notify_all();
  }
  void loop() {
    std::unique_lock lock(mu);
    while (true) {
      cv.wait(lock, [&] { return stop || !jobs.empty(); });
      if (jobs.empty()) return;
      Job j = std::move(jobs.front());
      jobs.pop_front();
      ++busy;
      cv.notify_all();
      lock.unlock();
      try {
        work(j);
      } catch (...) {
        lock.lock();
        if (!error) error = std::current_exception();
        cv.notify_all();
        lock.unlock();
      }
      lock.lock();
      --busy;
      cv.notify_all();
    }
  }
};

ChunkPool::ChunkPool(int threads, int deflate) : impl_(std::make_unique<Impl>()) {
  impl_->deflate = std::clamp(deflate, 0, 9);
  threads = std::max(1, threads);
  impl_->max_pending = static_cast<std::size_t>(threads) * 4;
  for (int t = 0; t < threads; ++t) impl_->workers.emplace_back([this] { impl_->loop(); });
}

ChunkPool::~ChunkPool() {
  {
    std::lock_guard lock(impl_->mu);
    impl_->stop = true;
    impl_->jobs.clear();
  }
  impl_->cv.notify_all();
  for (auto& w : impl_->workers) w.join();
}

void ChunkPool::submit(hid_t dataset, std::uint64_t chunk_index, std::uint64_t chunk_elems,
                       std::size_t elem_size, std::vector<unsigned char> raw) {
  std::unique_lock lock(impl_->mu);
  impl_->cv.wait(lock, [&] { return impl_->jobs.size() < impl_->max_pending || impl_->error; });
  if (impl_->error) std::rethrow_exception(impl_->error);
  impl_->jobs.push_back({dataset, chunk_index, chunk_elems, elem_size, std::move(raw), impl_->submitted++});
  impl_->cv.notify_all();
}

void ChunkPool::finish() {
  std::unique_lock lock(impl_->mu);
  impl_->cv.wait(lock, [&] { return (impl_->jobs.empty() && impl_->busy == 0) || impl_->error; });
  if (impl_->error) std::rethrow_exception(impl_->error);
}

Column::Column(hid_t parent, const std::string& name, hid_t type, std::size_t elem_size, std::uint64_t n,
               std::uint64_t chunk, int deflate, ChunkPool& pool)
    : name_(name),
      elem_size_(elem_size),
      n_(n),
      chunk_(std::min<std::uint64_t>(std::max<std::uint64_t>(chunk, 1), n)),
      pool_(&pool) {
  const hsize_t dims[1] = {n};
  Handle space(H5Screate_simple(1, dims, nullptr), H5Sclose, "space of " + name);
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "creation list of " + name);
  check(H5Pset_obj_track_times(dcpl.get(), false), "track times " + name);  // the same run, the same bytes
  if (n > 0) {
    const hsize_t c[1] = {chunk_};
    check(H5Pset_chunk(dcpl.get(), 1, c), "chunk " + name);
    check(H5Pset_shuffle(dcpl.get()), "shuffle " + name);
    check(H5Pset_deflate(dcpl.get(), static_cast<unsigned>(std::clamp(deflate, 0, 9))), "deflate " + name);
    // Chunks are written whole by the pool: no fill values written first.
    check(H5Pset_fill_time(dcpl.get(), H5D_FILL_TIME_NEVER), "fill time " + name);
  }
  set_ = Handle(H5Dcreate2(parent, name.c_str(), type, space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
                H5Dclose, "dataset " + name);
  buf_.reserve(chunk_ * elem_size_);
}

void Column::append(const void* data, std::uint64_t count) {
  if (written_ + count > n_) throw Hdf5Error("hdf5: more elements than " + name_ + " holds");
  const auto* p = static_cast<const unsigned char*>(data);
  while (count > 0) {
    const std::uint64_t room = chunk_ - buf_.size() / elem_size_;
    const std::uint64_t take = std::min(room, count);
    buf_.insert(buf_.end(), p, p + take * elem_size_);
    p += take * elem_size_;
    count -= take;
    written_ += take;
    if (buf_.size() == chunk_ * elem_size_) submit();
  }
}

void Column::submit() {
  std::vector<unsigned char> raw(chunk_ * elem_size_, 0);
  raw.swap(buf_);
  buf_.clear();
  buf_.reserve(chunk_ * elem_size_);
  raw.resize(chunk_ * elem_size_, 0);  // the last chunk padded to a whole one, as HDF5 stores it
  pool_->submit(set_.get(), next_chunk_++, chunk_, elem_size_, std::move(raw));
}

void Column::finish() {
  if (written_ != n_)
    throw Hdf5Error("hdf5: " + name_ + " got " + std::to_string(written_) + " of " + std::to_string(n_));
  if (!buf_.empty()) submit();
}

}  // namespace fogrig::exports::h5
