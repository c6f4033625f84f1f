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
# compile: every C++ file gets <utility> first.
target_compile_options(fogrig_options INTERFACE $<$<COMPILE_LANGUAGE:CXX>:SHELL:-include utility>)
# Boost.Asio/Beast: no deprecated interfaces, separate-compilation not needed.
target_compile_definitions(fogrig_options INTERFACE BOOST_ASIO_NO_DEPRECATED BOOST_BIND_GLOBAL_PLACEHOLDERS)
if(FOGRIG_SANITIZE)
  target_compile_options(fogrig_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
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
