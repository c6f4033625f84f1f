#include "web/query.hpp"

#include <fmt/format.h>

#include <charconv>

#include "web/errors.hpp"

namespace fogrig::web {
namespace {

int hex_digit_value(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

std::string range_message(const std::string& key, std::int64_t lo, std::int64_t hi) {
  return fmt::format("{} must be an integer {}..{}", key, lo, hi);
}

}  // namespace

std::string percent_decode(std::string_view s, bool plus_is_space, const std::string& field) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    const char c = s[i];
    if (c == '%') {
      const int hi = i + 2 < s.size() ? hex_digit_value(s[i + 1]) : -1;
      const int lo = i + 2 < s.size() ? hex_digit_value(s[i + 2]) : -1;
      if (hi < 0 || lo < 0) {
        throw BadRequest(fmt::format("{} has a malformed percent escape", field), field);
      }
      out.push_back(static_cast<char>(hi * 16 + lo));
      i += 2;
    } else if (c == '+' && plus_is_space) {
      out.push_back(' ');
    } else {
      out.push_back(c);
    }
  }
  return out;
}

Query Query::parse(std::string_view qs) {
  Query q;
  while (!qs.empty()) {
    const auto amp = qs.find('&');
    const std::string_view pair = qs.substr(0, amp);
    qs = amp == std::string_view::npos ? std::string_view{} : qs.substr(amp + 1);
    if (pair.empty()) continue;
    const auto eq = pair.find('=');
    std::string key = percent_decode(pair.substr(0, eq), true, "query");
    std::string value =
        eq == std::string_view::npos ? std::string{} : percent_decode(pair.substr(eq + 1), true, key);
    if (q.items_.count(key) != 0) {
      throw BadRequest(fmt::format("{} is given more than once", key), key);
    }
    q.items_.emplace(std::move(key), std::move(value));
  }
  return q;
}

bool Query::has(const std::string& key) const {
  const auto it = items_.find(key);
  return it != items_.end() && !it->second.empty();
}

std::optional<std::string> Query::get(const std::string& key) const {
  if (!has(key)) return std::nullopt;
  return items_.at(key);
}

std::string Query::get_or(const std::string& key, const std::string& fallback) const {
  return has(key) ? items_.at(key) : fallback;
}

std::optional<std::int64_t> Query::opt_integer(const std::string& key, std::int64_t lo,
                                               std::int64_t hi) const {
  if (!has(key)) return std::nullopt;
  const std::string& s = items_.at(key);
  std::int64_t v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc{} || end != s.data() + s.size() || v < lo || v > hi) {
    throw BadRequest(range_message(key, lo, hi), key);
  }
  return v;
}

std::int64_t Query::integer(const std::string& key, std::int64_t lo, std::int64_t hi,
                            std::int64_t fallback) const {
  return opt_integer(key, lo, hi).value_or(fallback);
}

std::string Query::choice(const std::string& key, std::initializer_list<std::string_view> choices,
                          const std::string& fallback) const {
  if (!has(key)) return fallback;
  const std::string& v = items_.at(key);
  for (auto c : choices) {
    if (c == v) return v;
  }
  throw BadRequest(fmt::format("{} must be one of {}", key, fmt::join(choices, "|")), key);
}

void Query::only_keys(std::initializer_list<std::string_view> allowed) const {
  for (const auto& [key, value] : items_) {
    bool known = false;
    for (auto a : allowed) known = known || a == key;
    if (!known) {
      throw BadRequest(
          allowed.size() == 0
              ? fmt::format("unknown query parameter {}; this endpoint takes none", key)
              : fmt::format("unknown query parameter {}; known: {}", key, fmt::join(allowed, ", ")),
          key);
    }
  }
}

}  // namespace fogrig::web
