// Strict reading of one JSON object of the sim config: every key read is checked for type and
// range, and finish() rejects the keys nobody read. Errors are SimConfigError naming the key's
// full path ("imu.gyros[2].bias_dph"). Used only by sim_config.cpp.
#pragma once

#include <initializer_list>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "sim/sim_config.hpp"

namespace fogrig::sim::detail {

struct Range {
  double lo;
  double hi;
  bool lo_open = false;  // lo itself excluded
};

class ObjectReader {
 public:
  // Throws unless j is an object. path is the object's own path ("" for the document).
  ObjectReader(const nlohmann::json& j, std::string path);

  // Each get() leaves `out` unchanged when the key is absent (the default stays).
  void get(const std::string& key, double& out, Range r);
  void get(const std::string& key, int& out, int lo, int hi);
  void get(const std::string& key, std::uint64_t& out);
  void get(const std::string& key, bool& out);
  void get(const std::string& key, std::string& out, std::initializer_list<const char*> allowed);

  // The value of key (marked as read), or nullptr when absent.
  const nlohmann::json* child(const std::string& key);
  std::string path_of(const std::string& key) const;
  bool has(const std::string& key) const { return j_.contains(key); }

  // Throws for the first key (in key order) that no get()/child() asked for.
  void finish() const;

 private:
  const nlohmann::json& j_;
  std::string path_;
  std::set<std::string> used_;
};

[[noreturn]] void fail(const std::string& path, const std::string& problem);
std::string type_name(const nlohmann::json& j);

}  // namespace fogrig::sim::detail
