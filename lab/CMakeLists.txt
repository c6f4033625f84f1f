fogrig_add_library(lab DEPS fogrig::storage PkgConfig::LIBPQ nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog
  TEST_DEPS fogrig::lab_testing fogrig::storage_testing)
# Test support (lab/testing/, linked only by tests and benches): a throwaway PostgreSQL cluster.
fogrig_add_library(lab_testing DIR ${CMAKE_CURRENT_SOURCE_DIR}/testing DEPS fogrig::lab fogrig::storage_testing)
if(TARGET lab_tests)
  add_dependencies(lab_tests fogrig fogrigd)  # push_cli_test and uploader_demo_test run the built CLI, fogrigd
endif()
