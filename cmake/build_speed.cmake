# Build time is a feature (README "Build times"): unity builds and precompiled headers.
#
# FOGRIG_UNITY: the sources of each target are compiled in batches of FOGRIG_UNITY_BATCH files
#   (one translation unit each), so the heavy headers (nlohmann/json, fmt, Eigen, Asio/Beast,
#   gtest) are parsed and their templates instantiated once per batch instead of once per file.
#   A file that cannot share a unit (macros or pragmas that must not leak, a name that collides)
#   is marked SKIP_UNITY_BUILD_INCLUSION below, with the reason.
# FOGRIG_PCH: each library and test executable precompiles the third-party headers it uses
#   (the table below), per target, so the PCH is built with exactly the target's flags (the
#   sanitizer presets included). ccache caches both the PCH and the units that use it when
#   CCACHE_SLOPPINESS has pch_defines,time_macros (scripts/build sets it).
# FOGRIG_UNITY is ON (every preset but debug, whose edit-compile loop wants one unit per file,
# and fuzz); a name that two files of one target define in their anonymous namespaces is a
# compile error in a unity unit, so such helpers carry file-specific names. ccache reuses unity
# units across clones (CCACHE_BASEDIR; checked: a second clone hits), but in its preprocessor
# mode: CMake 3.25 writes a unit's includes as absolute paths, so the direct mode misses.
# FOGRIG_PCH stays OFF: on top of unity it is a loss. Core's PCH took 85-184 s (wall, load 20) to
# generate, its one unity unit of 5 files 56-58 s to compile with it; a target has only 1 to 4
# units to amortise a PCH over.
# bench/build_time.sh measures any combination (-DFOGRIG_UNITY=ON ...).
option(FOGRIG_UNITY "Unity builds: each target's sources compiled in batches" ON)
set(FOGRIG_UNITY_BATCH 8 CACHE STRING "Files per unity unit (FOGRIG_UNITY)")
option(FOGRIG_PCH "Precompiled third-party headers per target" OFF)

if(FOGRIG_PCH)
  # ccache's conditions for caching units that use a PCH (with CCACHE_SLOPPINESS, scripts/build):
  # GCC emits the PCH pragma into its preprocessed output; clang leaves no timestamp in the PCH.
  target_compile_options(fogrig_options INTERFACE $<$<CXX_COMPILER_ID:GNU>:-fpch-preprocess>
                         "$<$<CXX_COMPILER_ID:Clang>:SHELL:-Xclang -fno-pch-timestamp>")
endif()
if(FOGRIG_UNITY)
  # GCC warns of a class with a member of an anonymous-namespace type when the class is not in
  # the main file: in a unity unit no source file is, so every such (correct) class would warn.
  target_compile_options(fogrig_options INTERFACE $<$<CXX_COMPILER_ID:GNU>:-Wno-subobject-linkage>)
  set(CMAKE_UNITY_BUILD ON)
  set(CMAKE_UNITY_BUILD_BATCH_SIZE ${FOGRIG_UNITY_BATCH})
endif()

# Files kept out of the unity units (paths from the checkout), each with its reason.
set(fogrig_unity_skip
  # Its target("avx2") kernels and FOGRIG_ALLAN_* macros and pragmas are for this file only.
  procedures/pipelines/allan.cpp
)

# fogrig_unity_skips(<source...>): marks the listed ones among them SKIP_UNITY_BUILD_INCLUSION
# (called from the directory that creates the target, where the property has to be set).
function(fogrig_unity_skips)
  foreach(src IN LISTS ARGN)
    file(RELATIVE_PATH rel ${PROJECT_SOURCE_DIR} ${src})
    if(rel IN_LIST fogrig_unity_skip)
      set_source_files_properties(${src} PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
    endif()
  endforeach()
endfunction()

# The headers a library's sources use, in groups; a test executable adds gtest. Every table
# starts with std and json: nlohmann/json brings <utility>, which Boost 1.74's Asio needs first.
set(fogrig_pch_std <algorithm> <chrono> <cstdint> <filesystem> <functional> <map> <memory> <mutex> <optional>
    <stdexcept> <string> <thread> <vector>)
set(fogrig_pch_json <nlohmann/json.hpp>)
set(fogrig_pch_fmt <fmt/format.h>)
set(fogrig_pch_log <fmt/format.h> <spdlog/spdlog.h>)
set(fogrig_pch_eigen <Eigen/Core> <Eigen/Geometry>)
set(fogrig_pch_eigen_dense <Eigen/Dense>)
set(fogrig_pch_asio <boost/asio.hpp>)
set(fogrig_pch_beast <boost/asio.hpp> <boost/beast/core.hpp> <boost/beast/http.hpp>)
set(fogrig_pch_test <gtest/gtest.h>)  # gmock: one file uses it, not worth a bigger PCH per test target
set(fogrig_pch_cli <CLI/CLI.hpp>)

set(fogrig_pch_core std json eigen)
set(fogrig_pch_daq std json eigen log asio)
set(fogrig_pch_storage std json eigen log)
set(fogrig_pch_sim std json eigen log asio)
set(fogrig_pch_rig std json eigen log asio)
set(fogrig_pch_pipelines std json eigen_dense fmt)
set(fogrig_pch_procedures std json eigen_dense log asio)
set(fogrig_pch_web std json eigen log beast)
set(fogrig_pch_app std json eigen_dense log beast cli)
set(fogrig_pch_integration std json eigen log asio)

# fogrig_speed_up(<target> <table name> [TEST]): the PCH of the table's groups (plus gtest with
# TEST and, for a test executable, test/test_paths.hpp, which it would otherwise get through
# -include: a force-included header before the PCH would make GCC skip the PCH).
function(fogrig_speed_up target table)
  cmake_parse_arguments(S "TEST" "" "" ${ARGN})
  if(NOT FOGRIG_PCH)
    return()
  endif()
  set(headers "")
  foreach(group IN LISTS fogrig_pch_${table})
    list(APPEND headers ${fogrig_pch_${group}})
  endforeach()
  if(S_TEST)
    list(APPEND headers ${fogrig_pch_test} [["test/test_paths.hpp"]])
  endif()
  list(REMOVE_DUPLICATES headers)
  if(headers)
    target_precompile_headers(${target} PRIVATE ${headers})
    set_property(TARGET ${target} PROPERTY FOGRIG_HAS_PCH ON)  # no -include utility (options.cmake)
  endif()
endfunction()
