fogrig_add_library(storage DEPS fogrig::core SQLite::SQLite3 OpenSSL::Crypto PkgConfig::ZSTD nlohmann_json::nlohmann_json Threads::Threads fmt::fmt spdlog::spdlog)
