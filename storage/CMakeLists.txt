fogrig_add_library(storage DEPS fogrig::core SQLite::SQLite3 OpenSSL::Crypto PkgConfig::ZSTD nlohmann_json::nlohmann_json Threads::Threads fmt::fmt spdlog::spdlog
  TEST_DEPS fogrig::storage_testing)
# Test support (storage/testing/, linked only by tests and benches): temp dirs and sample data.
fogrig_add_library(storage_testing DIR ${CMAKE_CURRENT_SOURCE_DIR}/testing DEPS fogrig::storage)
