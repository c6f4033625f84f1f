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
# FOGRIG_UNITY is ON (every preset but debug, whose edit-compile loop wants one unit per file);
# a name that two files of one target define in their anonymous namespaces is a compile error in
# a unity unit, so such helpers carry file-specific names. The batch is 8 files in release (an
# edit recompiles its batch) and 16 in the asan, tsan and fuzz trees, which nobody edits in:
# there each template is instantiated and each header parsed over twice as many files (the
# libraries under ASan+UBSan: 1161 s of CPU in batches of 8, 1017 s in batches of 16).
# The units are ours, not CMake's (fogrig_unity_all below): CMake 3.25 writes a unit's includes
# as absolute paths, so a unit's text differs between two clones and ccache's direct mode (which
# hashes the text) missed in every new clone, leaving only its slower preprocessor mode. Ours
# include the sources by their path from the checkout ("core/units.cpp", found through the
# checkout's include directory), so a unit's text and, with CCACHE_BASEDIR, its command line are
# the same in every clone: a fresh clone's build hits in direct mode.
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

# fogrig_unity_all(): with FOGRIG_UNITY, replaces the C++ sources of every target defined under
# the checkout by unity units of FOGRIG_UNITY_BATCH files each (in the targets' source order),
# written to the build tree as `<target>_unity_<n>.cpp`, each a list of `#include "<path from the
# checkout>"`. A unit is rewritten only when its text changes, so reconfiguring rebuilds nothing;
# ninja's depfiles make a unit recompile when any of its sources changes. Left out of the units,
# as CMake leaves them: the files of fogrig_unity_skip, generated files (in the build tree) and
# files with their own COMPILE_DEFINITIONS or COMPILE_OPTIONS. Called once, at the end of the
# top-level CMakeLists.txt, when every target has its sources.
function(fogrig_unity_all)
  if(NOT FOGRIG_UNITY)
    return()
  endif()
  set(dirs ${PROJECT_SOURCE_DIR})
  set(targets "")
  while(dirs)
    list(POP_FRONT dirs dir)
    get_property(sub DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
    get_property(dir_targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
    list(APPEND dirs ${sub})
    list(APPEND targets ${dir_targets})
  endwhile()
  foreach(target IN LISTS targets)
    get_target_property(type ${target} TYPE)
    if(NOT type MATCHES "^(STATIC_LIBRARY|SHARED_LIBRARY|OBJECT_LIBRARY|EXECUTABLE)$")
      continue()
    endif()
    get_target_property(sources ${target} SOURCES)
    get_target_property(source_dir ${target} SOURCE_DIR)
    get_target_property(binary_dir ${target} BINARY_DIR)
    set(kept "")
    set(batch "")
    set(units "")
    foreach(src IN LISTS sources)
      set(alone ON)
      if(src MATCHES "\\.cpp$" AND NOT src MATCHES "^\\$<")
        cmake_path(ABSOLUTE_PATH src BASE_DIRECTORY ${source_dir} NORMALIZE OUTPUT_VARIABLE abs)
        cmake_path(IS_PREFIX PROJECT_SOURCE_DIR ${abs} NORMALIZE in_tree)
        cmake_path(IS_PREFIX PROJECT_BINARY_DIR ${abs} NORMALIZE generated)
        file(RELATIVE_PATH rel ${PROJECT_SOURCE_DIR} ${abs})
        get_source_file_property(defs ${abs} TARGET_DIRECTORY ${target} COMPILE_DEFINITIONS)
        get_source_file_property(opts ${abs} TARGET_DIRECTORY ${target} COMPILE_OPTIONS)
        if(in_tree AND NOT generated AND NOT rel IN_LIST fogrig_unity_skip AND NOT defs AND NOT opts)
          set(alone OFF)
          list(APPEND batch ${rel})
        endif()
      endif()
      if(alone)
        list(APPEND kept ${src})
      endif()
      list(LENGTH batch n)
      if(n EQUAL FOGRIG_UNITY_BATCH)
        fogrig_unity_write(${target} ${binary_dir} units ${batch})
        set(batch "")
      endif()
    endforeach()
    if(batch)
      fogrig_unity_write(${target} ${binary_dir} units ${batch})
    endif()
    if(units)
      set_property(TARGET ${target} PROPERTY SOURCES ${kept} ${units})
    endif()
  endforeach()
endfunction()

# fogrig_unity_write(<target> <binary dir> <list var> <paths from the checkout...>): writes the
# next unity unit of <target> and appends its path to <list var> in the caller.
function(fogrig_unity_write target binary_dir units_var)
  list(LENGTH ${units_var} index)
  set(text "// Unity unit of ${target}, written by cmake/build_speed.cmake (fogrig_unity_all).\n")
  foreach(rel IN LISTS ARGN)
    string(APPEND text "#include \"${rel}\"\n")
  endforeach()
  set(path ${binary_dir}/${target}_unity_${index}.cpp)
  set(old "")
  if(EXISTS ${path})
    file(READ ${path} old)
  endif()
  if(NOT old STREQUAL text)
    file(WRITE ${path} "${text}")
  endif()
  list(APPEND ${units_var} ${path})
  set(${units_var} ${${units_var}} PARENT_SCOPE)
endfunction()
