fogrig_add_library(sim DEPS fogrig::core fogrig::daq Boost::boost Threads::Threads PkgConfig::MODBUS nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog
  # fixture_test checks the fixture faces against the pipelines' setup attitudes (tests only).
  TEST_DEPS fogrig::pipelines)
