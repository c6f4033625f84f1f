fogrig_add_library(rig DEPS fogrig::core Boost::boost Threads::Threads PkgConfig::MODBUS fmt::fmt spdlog::spdlog
  # The drivers' integration tests run them against the emulators of the virtual rig (tests only:
  # the rig library itself never includes sim/).
  TEST_DEPS fogrig::sim fogrig::sim_testing)
