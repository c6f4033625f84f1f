fogrig_add_library(daq DEPS fogrig::core Boost::boost Threads::Threads fmt::fmt spdlog::spdlog nlohmann_json::nlohmann_json
  TEST_DEPS fogrig::daq_testing)
# Test support (daq/testing/, linked only by tests and benches): a real pty pair whose master
# plays the unit, synthetic byte streams with known defects.
fogrig_add_library(daq_testing DIR ${CMAKE_CURRENT_SOURCE_DIR}/testing DEPS fogrig::daq)
