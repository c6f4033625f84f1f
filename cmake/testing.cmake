# fogrig_add_tests(NAME <exe> SOURCES <files...> LIBS <targets...>)
# One GoogleTest executable per folder, registered with gtest_discover_tests.
include(GoogleTest)
if(FOGRIG_BUILD_TESTS)
  enable_testing()
endif()
# The paths of test/test_paths.hpp, in one generated file: test sources are compiled with no
# absolute path on their command line, so ccache (CCACHE_BASEDIR) shares them between clones.
if(FOGRIG_BUILD_TESTS)
  file(GENERATE OUTPUT ${PROJECT_BINARY_DIR}/fogrig_test_paths.cpp CONTENT
"#include \"test/test_paths.hpp\"
namespace fogrig::test_paths {
const char* source_dir() { return \"${PROJECT_SOURCE_DIR}\"; }
const char* binary_dir() { return \"${PROJECT_BINARY_DIR}\"; }
const char* fogrig_cli() { return \"$<TARGET_FILE:fogrig>\"; }
const char* fogrigd() { return \"$<TARGET_FILE:fogrigd>\"; }
}  // namespace fogrig::test_paths
")
  add_library(fogrig_test_paths STATIC ${PROJECT_BINARY_DIR}/fogrig_test_paths.cpp)
  target_link_libraries(fogrig_test_paths PRIVATE fogrig::options)
endif()

# The test executables that open pseudo-terminals or start the virtual rig (fogrig sim, fogrig
# demo, fogrigd on an emulated IMU) link test/private_ptys.cpp: each test process gets ptys of its
# own (a private devpts instance), so these tests run in parallel like the others (that file
# says why it matters, and what happens where it is not permitted). test/CMakeLists.txt runs the
# browser and load tests through test/private_ptys.sh for the same reason.
set(FOGRIG_PTY_TEST_EXECUTABLES daq_tests sim_tests rig_tests procedures_tests lab_tests integration_tests)
if(FOGRIG_BUILD_TESTS)
  add_library(fogrig_private_ptys OBJECT ${PROJECT_SOURCE_DIR}/test/private_ptys.cpp)
  target_link_libraries(fogrig_private_ptys PRIVATE fogrig::options GTest::gtest)
endif()

function(fogrig_add_tests)
  if(NOT FOGRIG_BUILD_TESTS)
    return()
  endif()
  cmake_parse_arguments(T "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  fogrig_unity_skips(${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} fogrig_test_paths fogrig::options GTest::gtest GTest::gtest_main
                        GTest::gmock)
  if(T_NAME IN_LIST FOGRIG_PTY_TEST_EXECUTABLES)
    target_link_libraries(${T_NAME} PRIVATE fogrig_private_ptys)
  endif()
  # FOGRIG_SOURCE_DIR, FOGRIG_BINARY_DIR, FOGRIG_CLI, FOGRIGD (test/test_paths.hpp): in the PCH
  # when there is one (cmake/build_speed.cmake), else force-included.
  string(REGEX REPLACE "_tests$" "" table ${T_NAME})
  if(FOGRIG_PCH)
    fogrig_speed_up(${T_NAME} ${table} TEST)
  else()
    target_compile_options(${T_NAME} PRIVATE -include ${PROJECT_SOURCE_DIR}/test/test_paths.hpp)
  endif()
  # Labelled with the executable's name, so a preset can pick executables (tsan: the threaded ones).
  gtest_discover_tests(${T_NAME} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 LABELS ${T_NAME})
endfunction()

# fogrig_add_library(<name> [DIR <dir>] DEPS <targets...>)
# Library fogrig_<name> (alias fogrig::<name>) from every *.cpp in DIR (default: the current
# folder) except *_test.cpp; those go into the test executable <name>_tests.
function(fogrig_add_library name)
  cmake_parse_arguments(L "" "DIR" "DEPS;TEST_DEPS" ${ARGN})
  if(NOT L_DIR)
    set(L_DIR ${CMAKE_CURRENT_SOURCE_DIR})
  endif()
  file(GLOB all_sources CONFIGURE_DEPENDS ${L_DIR}/*.cpp)
  file(GLOB test_sources CONFIGURE_DEPENDS ${L_DIR}/*_test.cpp)
  set(lib_sources ${all_sources})
  if(test_sources)
    list(REMOVE_ITEM lib_sources ${test_sources})
  endif()
  if(lib_sources)
    add_library(fogrig_${name} STATIC ${lib_sources})
    fogrig_unity_skips(${lib_sources})
    target_link_libraries(fogrig_${name} PUBLIC fogrig::options ${L_DEPS})
    fogrig_speed_up(fogrig_${name} ${name})
  else()
    add_library(fogrig_${name} INTERFACE)
    target_link_libraries(fogrig_${name} INTERFACE fogrig::options ${L_DEPS})
  endif()
  add_library(fogrig::${name} ALIAS fogrig_${name})
  if(test_sources)
    fogrig_add_tests(NAME ${name}_tests SOURCES ${test_sources} LIBS fogrig::${name} ${L_TEST_DEPS})
  endif()
endfunction()
