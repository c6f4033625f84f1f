# Whole runs out of the store in files other tools open: HDF5 (libhdf5's C API). Its own library,
# so only what exports links libhdf5.
fogrig_add_library(export DEPS fogrig::storage PkgConfig::HDF5 ZLIB::ZLIB Threads::Threads nlohmann_json::nlohmann_json fmt::fmt)
