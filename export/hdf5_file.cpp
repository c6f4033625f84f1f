#include "export/hdf5_file.hpp"

#include <algorithm>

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
  Handle d(H5Dcreate2(parent, name.c_str(), t.get(), space.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT), H5Dclose,
           "dataset " + name);
  const char* p = value.c_str();
  check(H5Dwrite(d.get(), t.get(), H5S_ALL, H5S_ALL, H5P_DEFAULT, &p), "write " + name);
}

Column::Column(hid_t parent, const std::string& name, hid_t type, std::uint64_t n, std::uint64_t chunk,
               int deflate)
    : type_(type), name_(name) {
  const hsize_t dims[1] = {n};
  space_ = Handle(H5Screate_simple(1, dims, nullptr), H5Sclose, "space of " + name);
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "creation list of " + name);
  check(H5Pset_obj_track_times(dcpl.get(), false), "track times " + name);  // the same run, the same bytes
  if (n > 0) {
    const hsize_t c[1] = {std::min<std::uint64_t>(chunk, n)};
    check(H5Pset_chunk(dcpl.get(), 1, c), "chunk " + name);
    check(H5Pset_shuffle(dcpl.get()), "shuffle " + name);
    check(H5Pset_deflate(dcpl.get(), static_cast<unsigned>(deflate)), "deflate " + name);
  }
  set_ = Handle(H5Dcreate2(parent, name.c_str(), type, space_.get(), H5P_DEFAULT, dcpl.get(), H5P_DEFAULT),
                H5Dclose, "dataset " + name);
}

void Column::write(std::uint64_t offset, std::uint64_t count, const void* data) {
  if (count == 0) return;
  const hsize_t start[1] = {offset}, n[1] = {count};
  check(H5Sselect_hyperslab(space_.get(), H5S_SELECT_SET, start, nullptr, n, nullptr), "select " + name_);
  Handle mem(H5Screate_simple(1, n, nullptr), H5Sclose, "memory space");
  check(H5Dwrite(set_.get(), type_, mem.get(), space_.get(), H5P_DEFAULT, data), "write " + name_);
}

}  // namespace fogrig::exports::h5
