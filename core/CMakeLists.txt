fogrig_add_library(core DEPS Eigen3::Eigen nlohmann_json::nlohmann_json OpenSSL::Crypto Threads::Threads fmt::fmt)
