# Project-wide compile options, applied through an interface target (not global flags).
add_library(fogrig_options INTERFACE)
add_library(fogrig::options ALIAS fogrig_options)
target_compile_features(fogrig_options INTERFACE cxx_std_20)
target_include_directories(fogrig_options INTERFACE ${PROJECT_SOURCE_DIR})
target_compile_options(fogrig_options INTERFACE
  -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wcast-align -Woverloaded-virtual
  -Wimplicit-fallthrough
  $<$<BOOL:${FOGRIG_WERROR}>:-Werror>)
# Boost 1.74's asio/awaitable.hpp uses std::exchange without including <utility>, so a file that
# includes Asio before <utility> (as the sorted include blocks of .clang-format may) fails to
# compile: every C++ file gets <utility> first, force-included, except in a target with a
# precompiled header (cmake/build_speed.cmake), whose PCH has it before Asio: GCC silently skips
# a PCH that comes after a force-included header.
target_compile_options(fogrig_options INTERFACE
  "$<$<AND:$<COMPILE_LANGUAGE:CXX>,$<NOT:$<BOOL:$<TARGET_PROPERTY:FOGRIG_HAS_PCH>>>>:SHELL:-include utility>")
# Boost.Asio/Beast: no deprecated interfaces, separate-compilation not needed.
target_compile_definitions(fogrig_options INTERFACE BOOST_ASIO_NO_DEPRECATED BOOST_BIND_GLOBAL_PLACEHOLDERS)
# ASan+UBSan, but for two UBSan checks that ASan makes in its own way: `null` (a null pointer
# dereferenced is ASan's SEGV report, with its stack) and `object-size` (ASan checks the bounds
# of every access, not only those the compiler can size). Together they were a fifth of the
# compile time of an Eigen-heavy unit under both sanitizers (86 s → 68 s of CPU) and a tenth of a
# Beast/CLI11 one (71 s → 64 s), the ASan tree being the cold CI's longest build (README "Build
# times"). What is given up: a member call through a null pointer or a null reference bound
# without an access. The fuzz tree (clang) keeps every UBSan check on the parsers it fuzzes.
if(FOGRIG_SANITIZE)
  target_compile_options(fogrig_options INTERFACE -fsanitize=address,undefined -fno-sanitize=null,object-size
                         -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  target_link_options(fogrig_options INTERFACE -fsanitize=address,undefined)
endif()
if(FOGRIG_TSAN)
  if(FOGRIG_SANITIZE)
    message(FATAL_ERROR "FOGRIG_TSAN and FOGRIG_SANITIZE cannot be combined (ThreadSanitizer excludes ASan)")
  endif()
  target_compile_options(fogrig_options INTERFACE -fsanitize=thread -fno-omit-frame-pointer)
  target_link_options(fogrig_options INTERFACE -fsanitize=thread)
endif()
# lld links the large test executables several times faster than GNU ld (Debian's lld package).
include(CheckLinkerFlag)
check_linker_flag(CXX -fuse-ld=lld FOGRIG_HAVE_LLD)
if(FOGRIG_HAVE_LLD)
  target_link_options(fogrig_options INTERFACE -fuse-ld=lld)
endif()
