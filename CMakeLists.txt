cmake_minimum_required(VERSION 3.25)
project(fogrig VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(FOGRIG_WERROR "Treat warnings as errors" OFF)
option(FOGRIG_SANITIZE "Build with ASan+UBSan" OFF)
option(FOGRIG_TSAN "Build with ThreadSanitizer" OFF)
option(FOGRIG_BUILD_TESTS "Build the test suites" ON)
option(FOGRIG_BUILD_BENCH "Build the benchmarks" ON)

include(cmake/options.cmake)
include(cmake/build_speed.cmake)
include(cmake/dependencies.cmake)
include(cmake/testing.cmake)

add_subdirectory(core)
add_subdirectory(daq)
add_subdirectory(storage)
add_subdirectory(lab)  # the lab store: push a rig database into PostgreSQL
add_subdirectory(export)
add_subdirectory(sim)
add_subdirectory(rig)
add_subdirectory(procedures)
add_subdirectory(sim/orbital)  # the orbit-sim scenario: links the pipelines
add_subdirectory(acceptance)
add_subdirectory(web)
add_subdirectory(lab_api)  # the read API over the lab store (fogrig lab serve)
add_subdirectory(certificate)
add_subdirectory(service)
add_subdirectory(app)
add_subdirectory(fuzz)  # libFuzzer targets: only with clang and -DFOGRIG_FUZZ=ON
if(FOGRIG_BUILD_TESTS)
  add_subdirectory(test)
endif()
if(FOGRIG_BUILD_BENCH)
  add_subdirectory(bench)
endif()

fogrig_unity_all()  # the unity units (cmake/build_speed.cmake), once every target has its sources
if(FOGRIG_UNITY AND FOGRIG_BUILD_TESTS)
  add_test(NAME build.unity_units COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
           -DBINARY_DIR=${PROJECT_BINARY_DIR} -P ${PROJECT_SOURCE_DIR}/cmake/check_unity_units.cmake)
  set_tests_properties(build.unity_units PROPERTIES LABELS build)
endif()
