// Where this build put the operator page, for `fogrig demo` and fogrigd's default static_dir.
#pragma once

#include <string>

namespace fogrig::web {

// The built operator page (${CMAKE_BINARY_DIR}/web/static, target fogrig_web_ui) when its
// index.html exists; else the source tree's placeholder page (web/static) when that exists (a
// build with FOGRIG_WEB_UI=OFF, or the page not built yet); else "" (the build tree is gone).
// Looked up at each call, so a page built after the binary is found.
std::string operator_page_dir();

}  // namespace fogrig::web
