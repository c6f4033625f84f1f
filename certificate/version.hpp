// The software version written on certificates: "fogrig <project version>", with " (git
// <describe>)" when the build was configured from a git work tree.
#pragma once

#include <string>

namespace fogrig::certificate {

std::string software_version();

}  // namespace fogrig::certificate
