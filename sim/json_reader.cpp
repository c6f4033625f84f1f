#include "sim/json_reader.hpp"

#include <fmt/format.h>

#include <cmath>

namespace fogrig::sim::detail {

void fail(const std::string& path, const std::string& problem) { throw SimConfigError(path, problem); }

std::string type_name(const nlohmann::json& j) {
  if (j.is_boolean()) return "a boolean";
  if (j.is_number()) return "a number";
  if (j.is_string()) return "a string";
  if (j.is_array()) return "an array";
  if (j.is_object()) return "an object";
  return "null";
}

ObjectReader::ObjectReader(const nlohmann::json& j, std::string path) : j_(j), path_(std::move(path)) {
  if (!j_.is_object()) fail(path_, "must be an object, got " + type_name(j_));
}

std::string ObjectReader::path_of(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

const nlohmann::json* ObjectReader::child(const std::string& key) {
  used_.insert(key);
  auto it = j_.find(key);
  return it == j_.end() ? nullptr : &*it;
}

void ObjectReader::get(const std::string& key, double& out, Range r) {
  const nlohmann::json* v = child(key);
  if (v == nullptr) return;
  if (!v->is_number()) fail(path_of(key), "must be a number, got " + type_name(*v));
  const double x = v->get<double>();
  const bool low = r.lo_open ? !(x > r.lo) : !(x >= r.lo);
  if (low || !(x <= r.hi)) {
    fail(path_of(key), fmt::format("{} is out of range {}{}, {}]", x, r.lo_open ? "(" : "[", r.lo, r.hi));
  }
  out = x;
}

void ObjectReader::get(const std::string& key, int& out, int lo, int hi) {
  const nlohmann::json* v = child(key);
  if (v == nullptr) return;
  if (!v->is_number() || std::floor(v->get<double>()) != v->get<double>()) {
    fail(path_of(key), "must be an integer, got " + (v->is_number() ? v->dump() : type_name(*v)));
  }
  const double x = v->get<double>();
  if (x < lo || x > hi) fail(path_of(key), fmt::format("{} is out of range [{}, {}]", x, lo, hi));
  out = static_cast<int>(x);
}

void ObjectReader::get(const std::string& key, std::uint64_t& out) {
  const nlohmann::json* v = child(key);
  if (v == nullptr) return;
  if (v->is_number_unsigned()) {
    out = v->get<std::uint64_t>();
    return;
  }
  if (v->is_number_integer()) fail(path_of(key), "must be a non-negative integer, got " + v->dump());
  fail(path_of(key), "must be a non-negative integer, got " + (v->is_number() ? v->dump() : type_name(*v)));
}

void ObjectReader::get(const std::string& key, bool& out) {
  const nlohmann::json* v = child(key);
  if (v == nullptr) return;
  if (!v->is_boolean()) fail(path_of(key), "must be true or false, got " + type_name(*v));
  out = v->get<bool>();
}

void ObjectReader::get(const std::string& key, std::string& out, std::initializer_list<const char*> allowed) {
  const nlohmann::json* v = child(key);
  if (v == nullptr) return;
  if (!v->is_string()) fail(path_of(key), "must be a string, got " + type_name(*v));
  const auto s = v->get<std::string>();
  std::string list;
  for (const char* a : allowed) {
    if (s == a) {
      out = s;
      return;
    }
    list += list.empty() ? a : std::string(", ") + a;
  }
  fail(path_of(key), "'" + s + "' is not one of: " + list);
}

void ObjectReader::finish() const {
  for (auto it = j_.begin(); it != j_.end(); ++it) {
    if (!used_.contains(it.key())) fail(path_of(it.key()), "unknown key");
  }
}

}  // namespace fogrig::sim::detail
