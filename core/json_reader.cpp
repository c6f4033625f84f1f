#include "core/json_reader.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

namespace fogrig::core {

using nlohmann::json;
using Kind = JsonFieldError::Kind;

JsonFieldError::JsonFieldError(Kind kind, std::string path, std::string problem, std::string expected,
                               nlohmann::json value, std::vector<std::string> allowed)
    : std::invalid_argument(path.empty() ? problem : path + ": " + problem),
      kind_(kind),
      path_(std::move(path)),
      problem_(std::move(problem)),
      expected_(std::move(expected)),
      value_(std::move(value)),
      allowed_(std::move(allowed)) {}

std::string json_type_name(const json& j) {
  if (j.is_boolean()) return "a boolean";
  if (j.is_number()) return "a number";
  if (j.is_string()) return "a string";
  if (j.is_array()) return "an array";
  if (j.is_object()) return "an object";
  return "null";
}

std::string index_path(const std::string& array_path, std::size_t i) {
  return fmt::format("{}[{}]", array_path, i);
}

void json_fail(const std::string& path, const std::string& problem) {
  throw JsonFieldError(Kind::invalid, path, problem);
}

namespace {

[[noreturn]] void wrong_type(const json& v, const std::string& path, const std::string& expected,
                             const std::string& got) {
  throw JsonFieldError(Kind::wrong_type, path, "must be " + expected + ", got " + got, expected, v);
}

bool integral(const json& v) {
  if (v.is_number_integer()) return true;
  if (!v.is_number_float()) return false;
  const double x = v.get<double>();
  return std::isfinite(x) && std::floor(x) == x;
}

}  // namespace

double read_number(const json& v, const std::string& path, Range r) {
  if (!v.is_number()) wrong_type(v, path, "a number", json_type_name(v));
  const double x = v.get<double>();
  const bool low = r.lo_open ? !(x > r.lo) : !(x >= r.lo);
  if (low || !(x <= r.hi)) {
    throw JsonFieldError(Kind::out_of_range, path,
                         fmt::format("{} is out of range {}{}, {}]", x, r.lo_open ? "(" : "[", r.lo, r.hi),
                         {}, v);
  }
  return x;
}

std::int64_t read_integer(const json& v, const std::string& path, IntRange r) {
  if (!integral(v)) wrong_type(v, path, "an integer", v.is_number() ? v.dump() : json_type_name(v));
  // An unsigned value above INT64_MAX, or a float beyond the int64 range, is out of any IntRange.
  const bool huge = v.is_number_unsigned() ? v.get<std::uint64_t>() > static_cast<std::uint64_t>(INT64_MAX)
                                           : (v.is_number_float() && std::abs(v.get<double>()) >= 9.2e18);
  const std::int64_t x = huge ? 0 : v.get<std::int64_t>();
  if (huge || x < r.lo || x > r.hi) {
    throw JsonFieldError(
        Kind::out_of_range, path,
        fmt::format("{} is out of range [{}, {}]", huge ? v.dump() : std::to_string(x), r.lo, r.hi), {}, v);
  }
  return x;
}

std::string read_string(const json& v, const std::string& path) {
  if (!v.is_string()) wrong_type(v, path, "a string", json_type_name(v));
  return v.get<std::string>();
}

bool read_bool(const json& v, const std::string& path) {
  if (!v.is_boolean()) wrong_type(v, path, "true or false", json_type_name(v));
  return v.get<bool>();
}

ObjectReader::ObjectReader(const json& j, std::string path) : j_(j), path_(std::move(path)) {
  if (!j_.is_object())
    throw JsonFieldError(Kind::not_object, path_, "must be an object, got " + json_type_name(j_), "an object",
                         j_);
}

std::string ObjectReader::path_of(const std::string& key) const {
  return path_.empty() ? key : path_ + "." + key;
}

void ObjectReader::fail(const std::string& key, const std::string& problem) const {
  json_fail(path_of(key), problem);
}

const json* ObjectReader::child(const std::string& key) {
  used_.insert(key);
  auto it = j_.find(key);
  return it == j_.end() ? nullptr : &*it;
}

const json& ObjectReader::required(const std::string& key) {
  const json* v = child(key);
  if (v == nullptr) throw JsonFieldError(Kind::missing, path_of(key), "is required");
  return *v;
}

const json* ObjectReader::array(const std::string& key, const std::string& expected) {
  const json* v = child(key);
  if (v != nullptr && !v->is_array()) wrong_type(*v, path_of(key), expected, json_type_name(*v));
  return v;
}

bool ObjectReader::get(const std::string& key, double& out, Range r) {
  const json* v = child(key);
  if (v == nullptr) return false;
  out = read_number(*v, path_of(key), r);
  return true;
}

bool ObjectReader::get(const std::string& key, std::int64_t& out, IntRange r) {
  const json* v = child(key);
  if (v == nullptr) return false;
  out = read_integer(*v, path_of(key), r);
  return true;
}

bool ObjectReader::get(const std::string& key, int& out, IntRange r) {
  std::int64_t x = 0;
  if (!get(key, x,
           IntRange{std::max<std::int64_t>(r.lo, INT32_MIN), std::min<std::int64_t>(r.hi, INT32_MAX)}))
    return false;
  out = static_cast<int>(x);
  return true;
}

bool ObjectReader::get(const std::string& key, std::uint64_t& out) {
  const json* v = child(key);
  if (v == nullptr) return false;
  if (!v->is_number_unsigned())
    wrong_type(*v, path_of(key), "a non-negative integer", v->is_number() ? v->dump() : json_type_name(*v));
  out = v->get<std::uint64_t>();
  return true;
}

bool ObjectReader::get(const std::string& key, bool& out) {
  const json* v = child(key);
  if (v == nullptr) return false;
  out = read_bool(*v, path_of(key));
  return true;
}

bool ObjectReader::get(const std::string& key, std::string& out) {
  const json* v = child(key);
  if (v == nullptr) return false;
  out = read_string(*v, path_of(key));
  return true;
}

bool ObjectReader::get_nonempty(const std::string& key, std::string& out) {
  std::string s;
  if (!get(key, s)) return false;
  if (s.empty()) throw JsonFieldError(Kind::invalid, path_of(key), "must not be empty", {}, s);
  out = std::move(s);
  return true;
}

bool ObjectReader::get_enum(const std::string& key, const std::vector<std::string>& names,
                            std::size_t& index) {
  std::string s;
  if (!get(key, s)) return false;
  std::string list;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (s == names[i]) {
      index = i;
      return true;
    }
    list += list.empty() ? names[i] : ", " + names[i];
  }
  throw JsonFieldError(Kind::not_allowed, path_of(key), "'" + s + "' is not one of: " + list, {}, s, names);
}

bool ObjectReader::get(const std::string& key, std::string& out, std::initializer_list<const char*> allowed) {
  const std::vector<std::string> names(allowed.begin(), allowed.end());
  std::size_t i = 0;
  if (!get_enum(key, names, i)) return false;
  out = names[i];
  return true;
}

bool ObjectReader::get(const std::string& key, std::vector<double>& out, Range r) {
  const json* v = array(key, "an array of numbers");
  if (v == nullptr) return false;
  std::vector<double> values;
  for (std::size_t i = 0; i < v->size(); ++i)
    values.push_back(read_number((*v)[i], index_path(path_of(key), i), r));
  out = std::move(values);
  return true;
}

bool ObjectReader::get(const std::string& key, std::vector<std::string>& out) {
  const json* v = array(key, "an array of strings");
  if (v == nullptr) return false;
  std::vector<std::string> values;
  for (std::size_t i = 0; i < v->size(); ++i)
    values.push_back(read_string((*v)[i], index_path(path_of(key), i)));
  out = std::move(values);
  return true;
}

void ObjectReader::only_keys(std::initializer_list<const char*> keys) {
  for (const char* k : keys) used_.insert(k);
  finish();
}

void ObjectReader::finish() const {
  for (auto it = j_.begin(); it != j_.end(); ++it) {
    if (!used_.contains(it.key()))  // an empty key is named "" (a path must name something)
      throw JsonFieldError(Kind::unknown_key, path_of(it.key().empty() ? "\"\"" : it.key()), "unknown key");
  }
}

}  // namespace fogrig::core
