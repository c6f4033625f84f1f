// shipped_specs_dir() (service/acceptance_service.hpp) alone in its file: the path of the
// checkout's specs/ is a compile definition, which makes this unit's text differ between clones;
// the rest of the service compiles the same everywhere and is shared through the compiler cache.
#include <filesystem>

#include "service/acceptance_service.hpp"

#ifndef FOGRIG_SPECS_DIR
#error "FOGRIG_SPECS_DIR must be defined by service/CMakeLists.txt"
#endif

namespace fogrig::service {

std::string shipped_specs_dir() {
  std::error_code ec;
  return std::filesystem::is_directory(FOGRIG_SPECS_DIR, ec) ? std::string(FOGRIG_SPECS_DIR) : std::string();
}

}  // namespace fogrig::service
