fogrig_add_library(daq DEPS fogrig::core Boost::boost Threads::Threads fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json)
