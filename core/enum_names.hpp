// A table of the names of an enum's values, for the strings of a contract (config keys, stored
// columns): `constexpr EnumName<Colour> kColours[] = {{"red", Colour::red}, ...};`. Read with
// core::ObjectReader::get (core/json_reader.hpp), written with name_of.
#pragma once

#include <cstddef>
#include <optional>
#include <string_view>

namespace fogrig::core {

template <class E>
struct EnumName {
  const char* name;
  E value;
};

// The name of v in the table (nullptr when it has none).
template <class E, std::size_t N>
constexpr const char* name_of(E v, const EnumName<E> (&names)[N]) {
  for (const auto& n : names)
    if (n.value == v) return n.name;
  return nullptr;
}

// The value named s, or nullopt.
template <class E, std::size_t N>
constexpr std::optional<E> value_of(std::string_view s, const EnumName<E> (&names)[N]) {
  for (const auto& n : names)
    if (s == n.name) return n.value;
  return std::nullopt;
}

}  // namespace fogrig::core
