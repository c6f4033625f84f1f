# libFuzzer targets: clang only, and only with -DFOGRIG_FUZZ=ON, e.g.
#   cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 -DFOGRIG_FUZZ=ON
#   ninja -C build-fuzz fuzz_frame_decoder fuzz_csv_reader
#   build-fuzz/fuzz/fuzz_frame_decoder fuzz/corpus/fuzz_frame_decoder -max_total_time=60
# The decoder sources are compiled into the target so that they carry the fuzzer's coverage
# instrumentation (the regular fogrig_daq library is not instrumented).
option(FOGRIG_FUZZ "Build the libFuzzer targets (needs clang)" OFF)
if(NOT FOGRIG_FUZZ)
  return()
endif()
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "FOGRIG_FUZZ=ON needs clang (CMAKE_CXX_COMPILER=clang++-14); fuzz targets skipped")
  return()
endif()

add_executable(fuzz_frame_decoder fuzz_frame_decoder.cpp
  ${PROJECT_SOURCE_DIR}/daq/frame_decoder.cpp
  ${PROJECT_SOURCE_DIR}/daq/fog_frame.cpp
  ${PROJECT_SOURCE_DIR}/daq/unit_driver.cpp
  ${PROJECT_SOURCE_DIR}/daq/crc32.cpp)
target_link_libraries(fuzz_frame_decoder PRIVATE fogrig::options)
target_compile_options(fuzz_frame_decoder PRIVATE -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer)
target_link_options(fuzz_frame_decoder PRIVATE -fsanitize=fuzzer,address,undefined)

# The CSV readers (procedures/pipelines/csv_table.cpp), the same way.
add_executable(fuzz_csv_reader fuzz_csv_reader.cpp ${PROJECT_SOURCE_DIR}/procedures/pipelines/csv_table.cpp)
target_link_libraries(fuzz_csv_reader PRIVATE fogrig::options)
target_compile_options(fuzz_csv_reader PRIVATE -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer)
target_link_options(fuzz_csv_reader PRIVATE -fsanitize=fuzzer,address,undefined)
