# The read API over the lab store (`fogrig lab serve`): lab's reader behind web's router and
# server. Its own library so that fogrig::lab (push, uploader) stays free of the HTTP stack.
fogrig_add_library(lab_api DEPS fogrig::lab fogrig::web fogrig::acceptance fogrig::service fogrig::export nlohmann_json::nlohmann_json fmt::fmt
  spdlog::spdlog TEST_DEPS fogrig::lab_api_testing fogrig::certificate_testing fogrig::lab_testing fogrig::web_testing fogrig::storage_testing)
# Test support (lab_api/testing/, linked only by tests): a pushed lab store per test suite.
fogrig_add_library(lab_api_testing DIR ${CMAKE_CURRENT_SOURCE_DIR}/testing
  DEPS fogrig::lab_api fogrig::lab_testing fogrig::storage_testing)
if(TARGET lab_api_tests)
  add_dependencies(lab_api_tests fogrig)  # serve_cli_test runs the built CLI
endif()
target_compile_definitions(fogrig_lab_api PRIVATE FOGRIG_VERSION="${PROJECT_VERSION}")
# The lab's OpenAPI document (docs/api/lab-openapi.json) is compiled in, as web's openapi.json is,
# so `fogrig lab serve` serves the document of the routes it has (GET /api/v1/openapi.json).
set(fogrig_lab_openapi_json ${PROJECT_SOURCE_DIR}/docs/api/lab-openapi.json)
set(fogrig_lab_openapi_cpp ${CMAKE_CURRENT_BINARY_DIR}/lab_openapi_embedded.cpp)
add_custom_command(OUTPUT ${fogrig_lab_openapi_cpp}
  COMMAND ${CMAKE_COMMAND} -DIN=${fogrig_lab_openapi_json} -DOUT=${fogrig_lab_openapi_cpp}
          -DSYMBOL=fogrig::lab_api::detail::kLabOpenApiJson -P ${PROJECT_SOURCE_DIR}/web/embed_text.cmake
  DEPENDS ${fogrig_lab_openapi_json} ${PROJECT_SOURCE_DIR}/web/embed_text.cmake
  COMMENT "Embedding docs/api/lab-openapi.json")
target_sources(fogrig_lab_api PRIVATE ${fogrig_lab_openapi_cpp})
# serve_page_test serves the operator page this build made (and drives it in chromium).
if(TARGET lab_api_tests AND TARGET fogrig_web_ui)
  add_dependencies(lab_api_tests fogrig_web_ui)
endif()
