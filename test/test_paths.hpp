// Paths the tests need: the source and build trees and the built CLI and daemon. Force-included
// into every test translation unit (cmake/testing.cmake); the values live in one generated file
// of the build tree (fogrig_test_paths.cpp), so that the test sources' compile commands hold no
// absolute path and a clone elsewhere on the machine reuses their compiled objects (ccache).
#pragma once

namespace fogrig::test_paths {
const char* source_dir();  // the checkout (PROJECT_SOURCE_DIR)
const char* binary_dir();  // the build tree (PROJECT_BINARY_DIR)
const char* fogrig_cli();  // the built `fogrig`
const char* fogrigd();     // the built `fogrigd`
}  // namespace fogrig::test_paths

#define FOGRIG_SOURCE_DIR (::fogrig::test_paths::source_dir())
#define FOGRIG_BINARY_DIR (::fogrig::test_paths::binary_dir())
#define FOGRIG_CLI (::fogrig::test_paths::fogrig_cli())
#define FOGRIGD (::fogrig::test_paths::fogrigd())
