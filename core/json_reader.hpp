// Strict reading of JSON objects (configs, sheets, calibration files): every key read is
// checked for type and range, and finish() rejects the keys nobody read.
//
//   core::ObjectReader r(j, "imu");                    // throws unless j is an object
//   r.get("rate_hz", imu.rate_hz, core::Range{0, 1e4, true});
//   if (const auto* g = r.child("gyros")) ...          // nested objects: ObjectReader(*g,
//   r.path_of("gyros")) r.finish();                                        // "imu.colour: unknown key"
//
// Errors: one type, core::JsonFieldError, naming the key's full path ("imu.gyros[2].bias_dph")
// and the problem ("-1 is out of range [0, 10]"); kind() and the details (expected, value,
// allowed) let a library word its messages its own way. This reader knows no library's error:
// each library converts JsonFieldError to its own error in one place. Absent keys leave the
// output unchanged (the default stays); a key present with null is a wrong type. Integers are
// numbers of integral value (2 and 2.0 alike). Not thread-safe; the reader refers to j (j must
// outlive it).
#pragma once

#include <cstdint>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/enum_names.hpp"

namespace fogrig::core {

class JsonFieldError : public std::invalid_argument {
 public:
  enum class Kind {
    not_object,    // the value that must be an object is not (expected() "an object")
    wrong_type,    // expected() says what it must be ("a number", "true or false", ...)
    missing,       // a required key is absent
    out_of_range,  // value() is outside the range the problem names
    not_allowed,   // value() is a string not among allowed()
    unknown_key,   // a key no one read
    invalid,       // anything else the caller checks (fail()); problem() says what
  };

  JsonFieldError(Kind kind, std::string path, std::string problem, std::string expected = {},
                 nlohmann::json value = {}, std::vector<std::string> allowed = {});

  Kind kind() const { return kind_; }
  // The key's path, e.g. "imu.gyros[2].bias_dph" ("" for the document itself).
  const std::string& path() const { return path_; }
  // The problem in the house wording, e.g. "must be a number, got a string", "unknown key".
  const std::string& problem() const { return problem_; }
  const std::string& expected() const { return expected_; }
  const nlohmann::json& value() const { return value_; }
  const std::vector<std::string>& allowed() const { return allowed_; }

 private:
  Kind kind_;
  std::string path_;
  std::string problem_;
  std::string expected_;
  nlohmann::json value_;
  std::vector<std::string> allowed_;
};

// A closed or half-open range of numbers: [lo, hi], or (lo, hi] with lo_open.
struct Range {
  double lo = -1e308;
  double hi = 1e308;
  bool lo_open = false;
};

// An integer range [lo, hi].
struct IntRange {
  std::int64_t lo = INT64_MIN;
  std::int64_t hi = INT64_MAX;
};

// "a boolean", "a number", "a string", "an array", "an object" or "null".
std::string json_type_name(const nlohmann::json& j);
// "imu.gyros" + 2 → "imu.gyros[2]".
std::string index_path(const std::string& array_path, std::size_t i);
// Throws JsonFieldError::Kind::invalid for path.
[[noreturn]] void json_fail(const std::string& path, const std::string& problem);

// Checks of one value at `path` (an array element, or what a reader's key holds).
double read_number(const nlohmann::json& v, const std::string& path, Range r = {});
std::int64_t read_integer(const nlohmann::json& v, const std::string& path, IntRange r = {});
std::string read_string(const nlohmann::json& v, const std::string& path);
bool read_bool(const nlohmann::json& v, const std::string& path);

class ObjectReader {
 public:
  // Throws (not_object) unless j is an object. path is the object's own path ("" for the document).
  ObjectReader(const nlohmann::json& j, std::string path);

  // Each get() leaves `out` unchanged when the key is absent and returns whether it was present.
  bool get(const std::string& key, double& out, Range r = {});
  bool get(const std::string& key, int& out, IntRange r);
  bool get(const std::string& key, std::int64_t& out, IntRange r = {});
  bool get(const std::string& key, std::uint64_t& out);  // "must be a non-negative integer"
  bool get(const std::string& key, bool& out);
  bool get(const std::string& key, std::string& out);
  // A string that must be one of `allowed` ("'x' is not one of: a, b").
  bool get(const std::string& key, std::string& out, std::initializer_list<const char*> allowed);
  // An array of numbers, each in r (errors name the element: "channel_lsb[2]").
  bool get(const std::string& key, std::vector<double>& out, Range r = {});
  bool get(const std::string& key, std::vector<std::string>& out);
  // An enumerated string mapped to its value by `names`.
  template <class E, std::size_t N>
  bool get(const std::string& key, E& out, const EnumName<E> (&names)[N]);

  // A string that must not be empty ("must not be empty").
  bool get_nonempty(const std::string& key, std::string& out);

  template <class T, class... Args>
  std::optional<T> optional(const std::string& key, Args&&... args) {
    T v{};
    if (!get(key, v, std::forward<Args>(args)...)) return std::nullopt;
    return v;
  }
  // The value of a key that must be present (missing: "is required").
  const nlohmann::json& required(const std::string& key);

  // The value of key (marked as read), or nullptr when absent.
  const nlohmann::json* child(const std::string& key);
  // An array (marked as read), or nullptr when absent; otherwise wrong_type with `expected`
  // ("an array of 4 gyros").
  const nlohmann::json* array(const std::string& key, const std::string& expected = "an array");
  // Marks key as read without reading it (its caller checks it another way).
  void skip(const std::string& key) { used_.insert(key); }

  bool has(const std::string& key) const { return j_.contains(key); }
  std::string path_of(const std::string& key) const;
  const std::string& path() const { return path_; }
  const nlohmann::json& object() const { return j_; }
  // Throws JsonFieldError::Kind::invalid naming key.
  [[noreturn]] void fail(const std::string& key, const std::string& problem) const;

  // Throws (unknown_key) for the first key, in key order, that nothing asked for.
  void finish() const;
  // Throws (unknown_key) for the first key, in key order, not among `keys`, before anything is
  // read (an API reports an unknown field before a missing one); marks them all as read.
  void only_keys(std::initializer_list<const char*> keys);

 private:
  bool get_enum(const std::string& key, const std::vector<std::string>& names, std::size_t& index);

  const nlohmann::json& j_;
  std::string path_;
  std::set<std::string> used_;
};

template <class E, std::size_t N>
bool ObjectReader::get(const std::string& key, E& out, const EnumName<E> (&names)[N]) {
  std::vector<std::string> list;
  for (const auto& n : names) list.emplace_back(n.name);
  std::size_t i = 0;
  if (!get_enum(key, list, i)) return false;
  out = names[i].value;
  return true;
}

}  // namespace fogrig::core
