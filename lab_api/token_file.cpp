// The token file of `fogrig lab serve --token-file` (lab_api/serve_api.hpp load_token_file).
#include <fmt/format.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

#include "lab_api/serve_api.hpp"

namespace fogrig::lab_api {

using nlohmann::json;

web::AuthOptions load_token_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::invalid_argument(fmt::format("--token-file: cannot read {}", path));
  std::stringstream ss;
  ss << in.rdbuf();
  json doc;
  try {
    doc = json::parse(ss.str());
  } catch (const json::exception& e) {
    throw std::invalid_argument(fmt::format("{}: not JSON: {}", path, e.what()));
  }
  const auto fail = [&](const std::string& field, const std::string& why) {
    throw std::invalid_argument(fmt::format("{}: {} {}", path, field, why));
  };
  if (!doc.is_object() || !doc.contains("tokens") || !doc["tokens"].is_array())
    fail("tokens", "must be an array of {\"name\", \"role\", \"sha256\"}");
  web::AuthOptions o;
  o.enabled = true;
  for (std::size_t i = 0; i < doc["tokens"].size(); ++i) {
    const auto& t = doc["tokens"][i];
    const std::string at = fmt::format("tokens[{}]", i);
    if (!t.is_object()) fail(at, "must be an object");
    for (const auto& [k, v] : t.items())
      if (k != "name" && k != "role" && k != "sha256") fail(at + "." + k, "is not a key of a token");
    web::TokenEntry e;
    if (t.contains("name")) {
      if (!t["name"].is_string()) fail(at + ".name", "must be a string");
      e.name = t["name"].get<std::string>();
    }
    if (!t.contains("role") || !t["role"].is_string())
      fail(at + ".role", "is required (viewer|operator|admin)");
    try {
      e.role = web::role_from_string(t["role"].get<std::string>());
    } catch (const std::invalid_argument& ex) {
      fail(at + ".role", ex.what());
    }
    if (!t.contains("sha256") || !t["sha256"].is_string())
      fail(at + ".sha256", "is required (sha256sum of the token)");
    try {
      e.sha256 = web::digest_from_hex(t["sha256"].get<std::string>());
    } catch (const std::invalid_argument& ex) {
      fail(at + ".sha256", ex.what());
    }
    if (e.name.empty()) e.name = "token " + std::to_string(i);
    o.tokens.push_back(std::move(e));
  }
  if (o.tokens.empty()) fail("tokens", "needs at least one token");
  return o;
}

}  // namespace fogrig::lab_api
