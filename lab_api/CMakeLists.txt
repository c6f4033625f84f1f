# The read API over the lab store (`fogrig lab serve`): lab's reader behind web's router and
# server. Its own library so that fogrig::lab (push, uploader) stays free of the HTTP stack.
fogrig_add_library(lab_api DEPS fogrig::lab fogrig::web nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog
  TEST_DEPS fogrig::lab_testing fogrig::web_testing fogrig::storage_testing)
if(TARGET lab_api_tests)
  add_dependencies(lab_api_tests fogrig)  # serve_cli_test runs the built CLI
endif()
target_compile_definitions(fogrig_lab_api PRIVATE FOGRIG_VERSION="${PROJECT_VERSION}")
