# The acceptance certificate: the document, its Ed25519 signature, HTML and PDF (cairo).
fogrig_add_library(certificate DEPS fogrig::core fogrig::storage OpenSSL::Crypto PkgConfig::CAIRO
  nlohmann_json::nlohmann_json fmt::fmt
  TEST_DEPS fogrig::certificate_testing fogrig::storage_testing)
# Test support (certificate/testing/, linked only by tests and benches): records and a station.
fogrig_add_library(certificate_testing DIR ${CMAKE_CURRENT_SOURCE_DIR}/testing DEPS fogrig::certificate)
# The software version on the certificate: the project version and, when the checkout is a git
# work tree at configure time, `git describe --always --dirty`.
find_package(Git QUIET)
set(fogrig_git_describe "")
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} describe --always --dirty
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR} OUTPUT_VARIABLE fogrig_git_describe
    OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE fogrig_git_rc)
  if(NOT fogrig_git_rc EQUAL 0)
    set(fogrig_git_describe "")
  endif()
endif()
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/version.cpp PROPERTIES COMPILE_DEFINITIONS
  "FOGRIG_PROJECT_VERSION=\"${PROJECT_VERSION}\";FOGRIG_GIT_DESCRIBE=\"${fogrig_git_describe}\"")
# cli_test.cpp runs `fogrig keygen`, `fogrig verify` and fogrigd's config parser (equipment).
if(TARGET certificate_tests)
  add_dependencies(certificate_tests fogrig fogrigd)
endif()
