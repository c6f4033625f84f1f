#include "web/ui/static_dir.hpp"

#include <filesystem>

#ifndef FOGRIG_WEB_UI_DIR
#error "FOGRIG_WEB_UI_DIR must be defined by web/CMakeLists.txt"
#endif
#ifndef FOGRIG_WEB_PLACEHOLDER_DIR
#error "FOGRIG_WEB_PLACEHOLDER_DIR must be defined by web/CMakeLists.txt"
#endif

namespace fogrig::web {

std::string operator_page_dir() {
  std::error_code ec;
  for (const char* dir : {FOGRIG_WEB_UI_DIR, FOGRIG_WEB_PLACEHOLDER_DIR}) {
    if (dir[0] != '\0' && std::filesystem::is_regular_file(std::filesystem::path(dir) / "index.html", ec))
      return dir;
  }
  return {};
}

}  // namespace fogrig::web
