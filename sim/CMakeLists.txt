fogrig_add_library(sim DEPS fogrig::core fogrig::daq Boost::boost Threads::Threads PkgConfig::MODBUS nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog
  # fixture_test checks the fixture faces against the pipelines' setup attitudes (tests only).
  TEST_DEPS fogrig::pipelines fogrig::sim_testing)
# Test support (sim/testing/, linked only by tests): a reader of the emulated IMU's frames.
fogrig_add_library(sim_testing DIR ${CMAKE_CURRENT_SOURCE_DIR}/testing DEPS fogrig::sim fogrig::daq)
