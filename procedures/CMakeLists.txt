# Pure calibration math first: no I/O, depends on core only.
fogrig_add_library(pipelines DIR ${CMAKE_CURRENT_SOURCE_DIR}/pipelines
  DEPS fogrig::core Eigen3::Eigen nlohmann_json::nlohmann_json Boost::boost PkgConfig::FFTW3
  # The synthetic segment generator of the accuracy tests (tests only).
  TEST_DEPS fogrig::pipelines_testing)
# Test support: synthetic runs from the sensor model, linked only by tests and benches.
fogrig_add_library(pipelines_testing DIR ${CMAKE_CURRENT_SOURCE_DIR}/pipelines/testing DEPS fogrig::pipelines)
fogrig_add_library(procedures
  DEPS fogrig::core fogrig::daq fogrig::rig fogrig::storage fogrig::pipelines Boost::boost Threads::Threads
       nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog
  # The engine's tests drive the real turntable and chamber emulators over TCP; the run
  # pipelines' tests store synthetic runs (tests only).
  TEST_DEPS fogrig::sim fogrig::procedures_testing fogrig::storage_testing fogrig::pipelines_testing)
# Test support (procedures/testing/, linked only by tests): the engine on the real turntable and
# chamber drivers against their emulators.
fogrig_add_library(procedures_testing DIR ${CMAKE_CURRENT_SOURCE_DIR}/testing
  DEPS fogrig::procedures fogrig::rig fogrig::sim)
