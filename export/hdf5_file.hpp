// Small RAII owners of libhdf5 handles (C API) and the few calls the run export makes, each
// checked: a failing call throws Hdf5Error naming what was being done. Internal to export/.
// libhdf5 is built thread-safe on Debian (its own global lock); a handle is not shared between
// threads here. Error printing by the library is switched off (the message is ours).
#pragma once

#include <hdf5.h>

#include <cstdint>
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

// A 1-D dataset of n elements of `type`, chunked (chunk elements, ≤ n) with shuffle + deflate;
// filled by write() at increasing offsets.
class Column {
 public:
  Column(hid_t parent, const std::string& name, hid_t type, std::uint64_t n, std::uint64_t chunk, int deflate);
  void write(std::uint64_t offset, std::uint64_t count, const void* data);
  hid_t id() const { return set_.get(); }

 private:
  hid_t type_;
  std::string name_;
  Handle set_, space_;
};

}  // namespace fogrig::exports::h5
