#include "certificate/version.hpp"

#ifndef FOGRIG_PROJECT_VERSION
#define FOGRIG_PROJECT_VERSION "unknown"
#endif
#ifndef FOGRIG_GIT_DESCRIBE
#define FOGRIG_GIT_DESCRIBE ""
#endif

namespace fogrig::certificate {

std::string software_version() {
  std::string v = std::string("fogrig ") + FOGRIG_PROJECT_VERSION;
  const std::string git = FOGRIG_GIT_DESCRIBE;
  if (!git.empty()) v += " (git " + git + ")";
  return v;
}

}  // namespace fogrig::certificate
