# All dependencies are Debian 12 packages (scripts/install-deps installs them).
find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(Boost 1.74 REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL 3.0 REQUIRED COMPONENTS Crypto)  # libssl-dev: SHA-256 of API tokens (web/auth.cpp)
find_package(nlohmann_json 3.11 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET libmodbus)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)  # libcairo2-dev: the certificate's PDF
# libhdf5-dev: whole runs exported as HDF5 (export/), the C API (thread-safe build). By pkg-config,
# as FindHDF5 test-compiles C and the project enables only CXX.
pkg_check_modules(HDF5 REQUIRED IMPORTED_TARGET hdf5)
find_package(ZLIB REQUIRED)  # zlib1g-dev: the HDF5 chunks deflated on worker threads (export/)
if(FOGRIG_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(FOGRIG_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()
