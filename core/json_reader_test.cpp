#include "core/json_reader.hpp"

#include <gtest/gtest.h>

namespace fogrig::core {
namespace {

using nlohmann::json;
using Kind = JsonFieldError::Kind;

// The error a reading throws (path, problem, kind); fails the test when none is thrown.
template <class F>
JsonFieldError error_of(F&& read) {
  try {
    read();
  } catch (const JsonFieldError& e) {
    return e;
  }
  ADD_FAILURE() << "no JsonFieldError";
  return JsonFieldError(Kind::invalid, "", "none");
}

enum class Colour { red, green };
constexpr EnumName<Colour> kColours[] = {{"red", Colour::red}, {"green", Colour::green}};

TEST(JsonReader, NumbersWithRanges) {
  const json j = {{"a", 2.5}, {"b", 0}, {"c", "x"}, {"d", 11}};
  ObjectReader r(j, "imu");
  double a = 1.0, b = 1.0, absent = 7.0;
  EXPECT_TRUE(r.get("a", a, Range{0.0, 10.0}));
  EXPECT_EQ(a, 2.5);
  EXPECT_FALSE(r.get("zz", absent, Range{0.0, 1.0}));
  EXPECT_EQ(absent, 7.0) << "an absent key leaves the default";
  EXPECT_TRUE(r.get("b", b, Range{0.0, 1.0}));  // lo included
  auto e = error_of([&] { r.get("b", b, Range{0.0, 1.0, true}); });
  EXPECT_EQ(e.kind(), Kind::out_of_range);
  EXPECT_EQ(e.path(), "imu.b");
  EXPECT_EQ(e.problem(), "0 is out of range (0, 1]");
  EXPECT_EQ(std::string(e.what()), "imu.b: 0 is out of range (0, 1]");
  e = error_of([&] { r.get("d", b, Range{-10.0, 10.0}); });
  EXPECT_EQ(e.problem(), "11 is out of range [-10, 10]");
  EXPECT_EQ(e.value(), json(11));
  e = error_of([&] { r.get("c", b); });
  EXPECT_EQ(e.kind(), Kind::wrong_type);
  EXPECT_EQ(e.problem(), "must be a number, got a string");
  EXPECT_EQ(e.expected(), "a number");
  EXPECT_EQ(e.value(), json("x"));
}

TEST(JsonReader, Integers) {
  const json j =
      json::parse(R"({"n": 3, "f": 3.0, "h": 2.5, "s": "3", "neg": -4, "big": 18446744073709551615})");
  ObjectReader r(j, "");
  int n = 0;
  std::int64_t k = 0;
  EXPECT_TRUE(r.get("n", n, IntRange{1, 3}));
  EXPECT_EQ(n, 3);
  EXPECT_TRUE(r.get("f", n, IntRange{1, 3})) << "an integral number is an integer";
  EXPECT_EQ(error_of([&] { r.get("n", n, IntRange{1, 2}); }).problem(), "3 is out of range [1, 2]");
  EXPECT_EQ(error_of([&] { r.get("h", n, IntRange{}); }).problem(), "must be an integer, got 2.5");
  EXPECT_EQ(error_of([&] { r.get("s", n, IntRange{}); }).problem(), "must be an integer, got a string");
  EXPECT_TRUE(r.get("neg", k));
  EXPECT_EQ(k, -4);
  EXPECT_EQ(error_of([&] { r.get("big", k); }).kind(), Kind::out_of_range) << "beyond int64";
  EXPECT_EQ(error_of([&] { r.get("big", n, IntRange{}); }).kind(), Kind::out_of_range) << "beyond int";
  std::uint64_t u = 0;
  EXPECT_TRUE(r.get("big", u));
  EXPECT_EQ(u, 18446744073709551615ull);
  EXPECT_EQ(error_of([&] { r.get("neg", u); }).problem(), "must be a non-negative integer, got -4");
  EXPECT_EQ(error_of([&] { r.get("h", u); }).problem(), "must be a non-negative integer, got 2.5");
}

TEST(JsonReader, BooleansStringsAndEnums) {
  const json j = {{"b", true}, {"z", 0}, {"s", "lv6"}, {"e", ""}, {"c", "green"}, {"x", "blue"}};
  ObjectReader r(j, "unit");
  bool b = false;
  EXPECT_TRUE(r.get("b", b));
  EXPECT_TRUE(b);
  EXPECT_EQ(error_of([&] { r.get("z", b); }).problem(), "must be true or false, got a number");
  std::string s;
  EXPECT_TRUE(r.get("s", s, {"space4", "lv6"}));
  EXPECT_EQ(s, "lv6");
  auto e = error_of([&] { r.get("s", s, {"space4", "auto"}); });
  EXPECT_EQ(e.kind(), Kind::not_allowed);
  EXPECT_EQ(e.problem(), "'lv6' is not one of: space4, auto");
  EXPECT_EQ(e.allowed(), (std::vector<std::string>{"space4", "auto"}));
  EXPECT_TRUE(r.get("e", s));
  EXPECT_EQ(s, "");
  e = error_of([&] { r.get_nonempty("e", s); });
  EXPECT_EQ(e.path(), "unit.e");
  EXPECT_EQ(e.problem(), "must not be empty");
  Colour c = Colour::red;
  EXPECT_TRUE(r.get("c", c, kColours));
  EXPECT_EQ(c, Colour::green);
  EXPECT_EQ(error_of([&] { r.get("x", c, kColours); }).problem(), "'blue' is not one of: red, green");
  EXPECT_EQ(r.optional<Colour>("c", kColours), Colour::green);
  EXPECT_EQ(r.optional<Colour>("none", kColours), std::nullopt);
  EXPECT_EQ(r.optional<double>("zz"), std::nullopt);
}

TEST(JsonReader, ArraysNameTheirElements) {
  const json j = json::parse(R"({"lsb": [1, 2, "x"], "ok": [0.5, 1], "names": ["g1", 2], "obj": {}})");
  ObjectReader r(j, "layout");
  std::vector<double> v;
  EXPECT_TRUE(r.get("ok", v, Range{0.0, 1.0}));
  EXPECT_EQ(v, (std::vector<double>{0.5, 1.0}));
  auto e = error_of([&] { r.get("lsb", v); });
  EXPECT_EQ(e.path(), "layout.lsb[2]");
  EXPECT_EQ(e.problem(), "must be a number, got a string");
  EXPECT_EQ(v, (std::vector<double>{0.5, 1.0})) << "a failed read leaves the value";
  EXPECT_EQ(error_of([&] { r.get("ok", v, Range{0.0, 0.9}); }).path(), "layout.ok[1]");
  std::vector<std::string> names;
  EXPECT_EQ(error_of([&] { r.get("names", names); }).path(), "layout.names[1]");
  e = error_of([&] { r.get("obj", v); });
  EXPECT_EQ(e.problem(), "must be an array of numbers, got an object");
  EXPECT_EQ(error_of([&] { r.array("obj", "an array of 4 gyros"); }).problem(),
            "must be an array of 4 gyros, got an object");
  EXPECT_EQ(index_path("imu.gyros", 2), "imu.gyros[2]");
}

TEST(JsonReader, NestedObjectsAndUnknownKeys) {
  const json j = json::parse(R"({"imu": {"gyros": [{"bias_dph": 1}, {"bias_dpx": 2}]}, "seed": 1})");
  ObjectReader root(j, "");
  std::uint64_t seed = 0;
  root.get("seed", seed);
  EXPECT_EQ(error_of([&] { root.finish(); }).path(), "imu") << "imu was not read";
  ObjectReader imu(*root.child("imu"), root.path_of("imu"));
  const json* gyros = imu.array("gyros");
  ASSERT_NE(gyros, nullptr);
  double bias = 0.0;
  ObjectReader g0((*gyros)[0], index_path(imu.path_of("gyros"), 0));
  g0.get("bias_dph", bias);
  g0.finish();
  ObjectReader g1((*gyros)[1], index_path(imu.path_of("gyros"), 1));
  g1.get("bias_dph", bias);
  const auto e = error_of([&] { g1.finish(); });
  EXPECT_EQ(e.kind(), Kind::unknown_key);
  EXPECT_EQ(e.path(), "imu.gyros[1].bias_dpx");
  EXPECT_EQ(std::string(e.what()), "imu.gyros[1].bias_dpx: unknown key");
  imu.finish();
  root.finish();
}

TEST(JsonReader, OnlyKeysReportsAnUnknownKeyFirst) {
  const json j = {{"reply", "done"}};
  ObjectReader r(j, "");
  const auto e = error_of([&] { r.only_keys({"answer"}); });
  EXPECT_EQ(e.kind(), Kind::unknown_key);
  EXPECT_EQ(e.path(), "reply");
  ObjectReader ok(j, "");
  ok.only_keys({"answer", "reply"});
  ok.finish();
  EXPECT_EQ(error_of([&] { ok.required("answer"); }).kind(), Kind::missing);
  // An empty key is named "", at the top and inside an object.
  const json empty = {{"", 1}};
  EXPECT_EQ(error_of([&] { ObjectReader(empty, "").finish(); }).path(), "\"\"");
  EXPECT_EQ(error_of([&] { ObjectReader(empty, "steps[0]").finish(); }).path(), "steps[0].\"\"");
}

TEST(JsonReader, NotAnObjectRequiredAndFail) {
  const json arr = json::array({1});
  auto e = error_of([&] { ObjectReader r(arr, ""); });
  EXPECT_EQ(e.kind(), Kind::not_object);
  EXPECT_EQ(std::string(e.what()), "must be an object, got an array") << "the document has no path";
  e = error_of([&] { ObjectReader r(json(3), "site"); });
  EXPECT_EQ(std::string(e.what()), "site: must be an object, got a number");
  const json j = {{"a", nullptr}};
  ObjectReader r(j, "x");
  e = error_of([&] { r.required("b"); });
  EXPECT_EQ(e.kind(), Kind::missing);
  EXPECT_EQ(std::string(e.what()), "x.b: is required");
  double a = 0.0;
  EXPECT_EQ(error_of([&] { r.get("a", a); }).problem(), "must be a number, got null")
      << "null is a wrong type";
  e = error_of([&] { r.fail("a", "must be above b"); });
  EXPECT_EQ(e.kind(), Kind::invalid);
  EXPECT_EQ(std::string(e.what()), "x.a: must be above b");
  r.skip("a");
  r.finish();
}

}  // namespace
}  // namespace fogrig::core
