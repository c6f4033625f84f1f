# libFuzzer targets: clang only, and only with -DFOGRIG_FUZZ=ON, e.g.
#   cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 -DFOGRIG_FUZZ=ON
#   ninja -C build-fuzz fuzz_frame_decoder fuzz_csv_reader fuzz_plan_json fuzz_sim_config fuzz_http_request
#   build-fuzz/fuzz/fuzz_frame_decoder fuzz/corpus/fuzz_frame_decoder -max_total_time=60
# (or `cmake --preset fuzz && cmake --build --preset fuzz`: build/fuzz). The sources under test
# are compiled into the target (or into an instrumented static library here) so that they carry
# the fuzzer's coverage instrumentation; the regular fogrig_* libraries are not instrumented.
option(FOGRIG_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
if(NOT FOGRIG_FUZZ)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "FOGRIG_FUZZ=ON needs clang (CMAKE_CXX_COMPILER=clang++-14); fuzz targets skipped")
  return()
endif()

# Undefined behaviour stops the campaign (UBSan would otherwise print and carry on).
set(fogrig_fuzz_flags -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
set(fogrig_fuzz_lib_flags -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer)

add_executable(fuzz_frame_decoder fuzz_frame_decoder.cpp
  ${PROJECT_SOURCE_DIR}/daq/frame_decoder.cpp
  ${PROJECT_SOURCE_DIR}/daq/fog_frame.cpp
  ${PROJECT_SOURCE_DIR}/daq/unit_driver.cpp
  ${PROJECT_SOURCE_DIR}/daq/crc32.cpp)
target_link_libraries(fuzz_frame_decoder PRIVATE fogrig::options)
target_compile_options(fuzz_frame_decoder PRIVATE ${fogrig_fuzz_flags})
target_link_options(fuzz_frame_decoder PRIVATE -fsanitize=fuzzer,address,undefined)

# The CSV readers (daq/csv_table.cpp), the same way.
add_executable(fuzz_csv_reader fuzz_csv_reader.cpp ${PROJECT_SOURCE_DIR}/daq/csv_table.cpp)
target_link_libraries(fuzz_csv_reader PRIVATE fogrig::options)
target_compile_options(fuzz_csv_reader PRIVATE ${fogrig_fuzz_flags})
target_link_options(fuzz_csv_reader PRIVATE -fsanitize=fuzzer,address,undefined)


# core as an instrumented static library, for the fuzzers that parse through it (the strict JSON
# reader, the gyro model's JSON): listing a few of its files in a fuzzer beside fogrig::core would
# define them twice once core is a unity unit (its archive member holds every file of the unit).
file(GLOB fuzz_core_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/core/*.cpp)
list(FILTER fuzz_core_sources EXCLUDE REGEX "_test\\.cpp$")
add_library(fuzz_core_instrumented STATIC ${fuzz_core_sources})
target_link_libraries(fuzz_core_instrumented PUBLIC fogrig::options Eigen3::Eigen nlohmann_json::nlohmann_json
  OpenSSL::Crypto Threads::Threads fmt::fmt)
target_compile_options(fuzz_core_instrumented PRIVATE ${fogrig_fuzz_lib_flags})

# Plan and procedure JSON (procedures/plan.cpp, catalog.cpp and the templates of the library).
add_executable(fuzz_plan_json fuzz_plan_json.cpp
  ${PROJECT_SOURCE_DIR}/procedures/plan.cpp
  ${PROJECT_SOURCE_DIR}/procedures/catalog.cpp
  ${PROJECT_SOURCE_DIR}/procedures/library_common.cpp
  ${PROJECT_SOURCE_DIR}/procedures/library_ground.cpp
  ${PROJECT_SOURCE_DIR}/procedures/library_thermal.cpp
  ${PROJECT_SOURCE_DIR}/procedures/thermal_transit.cpp)
target_link_libraries(fuzz_plan_json PRIVATE fuzz_core_instrumented)
target_compile_options(fuzz_plan_json PRIVATE ${fogrig_fuzz_flags})
target_link_options(fuzz_plan_json PRIVATE -fsanitize=fuzzer,address,undefined)

# The sim config (sim/sim_config.cpp, sim_config_json.cpp, and core's JSON reader and gyro model JSON).
add_executable(fuzz_sim_config fuzz_sim_config.cpp
  ${PROJECT_SOURCE_DIR}/sim/sim_config.cpp
  ${PROJECT_SOURCE_DIR}/sim/sim_config_json.cpp)
target_link_libraries(fuzz_sim_config PRIVATE fuzz_core_instrumented)
target_compile_options(fuzz_sim_config PRIVATE ${fogrig_fuzz_flags})
target_link_options(fuzz_sim_config PRIVATE -fsanitize=fuzzer,address,undefined)

# HTTP request handling: the whole web layer as an instrumented static library (its own copy of
# the embedded OpenAPI document), on the regular storage and export libraries.
file(GLOB fuzz_web_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/web/*.cpp)
list(FILTER fuzz_web_sources EXCLUDE REGEX "_test\\.cpp$")
set(fuzz_openapi_cpp ${CMAKE_CURRENT_BINARY_DIR}/openapi_embedded.cpp)
add_custom_command(OUTPUT ${fuzz_openapi_cpp}
  COMMAND ${CMAKE_COMMAND} -DIN=${PROJECT_SOURCE_DIR}/docs/api/openapi.json -DOUT=${fuzz_openapi_cpp}
          -DSYMBOL=fogrig::web::detail::kOpenApiJson -P ${PROJECT_SOURCE_DIR}/web/embed_text.cmake
  DEPENDS ${PROJECT_SOURCE_DIR}/docs/api/openapi.json ${PROJECT_SOURCE_DIR}/web/embed_text.cmake)
add_library(fuzz_web_instrumented STATIC ${fuzz_web_sources} ${fuzz_openapi_cpp})
target_link_libraries(fuzz_web_instrumented PUBLIC fogrig::options fogrig::storage fogrig::export OpenSSL::SSL OpenSSL::Crypto Boost::boost
  Threads::Threads nlohmann_json::nlohmann_json fmt::fmt spdlog::spdlog)
target_compile_definitions(fuzz_web_instrumented PRIVATE FOGRIG_VERSION="${PROJECT_VERSION}")
target_compile_options(fuzz_web_instrumented PRIVATE ${fogrig_fuzz_lib_flags})
add_executable(fuzz_http_request fuzz_http_request.cpp)
target_link_libraries(fuzz_http_request PRIVATE fuzz_web_instrumented)
target_compile_options(fuzz_http_request PRIVATE ${fogrig_fuzz_flags})
target_link_options(fuzz_http_request PRIVATE -fsanitize=fuzzer,address,undefined)
