// Small RAII owners of libhdf5 handles (C API) and the few calls the run export makes, each
// checked: a failing call throws Hdf5Error naming what was being done. Internal to export/.
// libhdf5 is built thread-safe on Debian (its own global lock); a handle is not shared between
// threads here. Error printing by the library is switched off (the message is ours).
#pragma once

#include <hdf5.h>

#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace fogrig::exports::h5 {

class Hdf5Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Throws Hdf5Error("hdf5: <what>") when r < 0; returns r.
template <class T>
T check(T r, const std::string& what) {
  if (r < 0) throw Hdf5Error("hdf5: " + what + " failed");
  return r;
}

// One owned hid_t, closed with its kind's close function.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle() = default;
  Handle(hid_t id, Closer closer, const std::string& what) : id_(check(id, what)), close_(closer) {}
  ~Handle() { reset(); }
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, H5I_INVALID_HID)), close_(o.close_) {}
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = std::exchange(o.id_, H5I_INVALID_HID);
      close_ = o.close_;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  hid_t get() const { return id_; }
  // Closes now and reports a failure (a file's close flushes it).
  void close(const std::string& what) {
    if (id_ < 0) return;
    const herr_t r = close_(std::exchange(id_, H5I_INVALID_HID));
    check(r, what);
  }

 private:
  void reset() {
    if (id_ >= 0) close_(std::exchange(id_, H5I_INVALID_HID));
  }
  hid_t id_ = H5I_INVALID_HID;
  Closer close_ = nullptr;
};

Handle create_file(const std::string& path);
Handle create_group(hid_t parent, const std::string& name);
// A dataset creation list that stores no object times (the same run exports to the same bytes).
Handle untimed_dataset_list();
// The variable-length UTF-8 string type.
Handle string_type();

// Attributes (scalar) on a group or dataset.
void attr_string(hid_t obj, const std::string& name, const std::string& value);
void attr_double(hid_t obj, const std::string& name, double value);
void attr_int(hid_t obj, const std::string& name, std::int64_t value);
// A scalar dataset holding one string (JSON documents too large for an attribute).
void string_dataset(hid_t parent, const std::string& name, const std::string& value);

// Compresses chunks on worker threads: each chunk is shuffled and deflated (zlib, the bytes
// HDF5's shuffle + deflate filters write) and stored with H5Dwrite_chunk, so the compression of
// a run's datasets runs on every core while the caller reads the next samples. Chunks are stored
// in the order submitted (the same run exports to the same bytes). submit() blocks
// while `threads` × 4 chunks are pending; finish() waits for all and rethrows the first error.
class ChunkPool {
 public:
  ChunkPool(int threads, int deflate);
  ~ChunkPool();
  ChunkPool(const ChunkPool&) = delete;
  ChunkPool& operator=(const ChunkPool&) = delete;
  // raw: one whole chunk (chunk_elems × elem_size bytes, padded), written at chunk_index.
  void submit(hid_t dataset, std::uint64_t chunk_index, std::uint64_t chunk_elems, std::size_t elem_size,
              std::vector<unsigned char> raw);
  void finish();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A 1-D dataset of n elements of `type` (elem_size bytes), chunked (chunk elements, ≤ n) with
// shuffle + deflate, filled in order by append(); finish() submits the last (padded) chunk.
class Column {
 public:
  Column(hid_t parent, const std::string& name, hid_t type, std::size_t elem_size, std::uint64_t n,
         std::uint64_t chunk, int deflate, ChunkPool& pool);
  void append(const void* data, std::uint64_t count);
  void finish();
  hid_t id() const { return set_.get(); }

 private:
  void submit();
  std::string name_;
  std::size_t elem_size_;
  std::uint64_t n_, chunk_, written_ = 0, next_chunk_ = 0;
  ChunkPool* pool_;
  std::vector<unsigned char> buf_;
  Handle set_;
};

}  // namespace fogrig::exports::h5
