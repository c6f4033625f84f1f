#include "web/router.hpp"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <charconv>
#include <set>
#include <stdexcept>
#include <string_view>

namespace fogrig::web {

const std::string& PathParams::str(const std::string& name) const { return values_.at(name); }

std::int64_t PathParams::id(const std::string& name) const {
  const std::string& s = str(name);
  std::int64_t v = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc{} || end != s.data() + s.size() || v < 1) {
    throw BadRequest(fmt::format("{} must be a positive integer (got '{}')", name, s), name);
  }
  return v;
}

std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < path.size()) {
    if (path[i] == '/') {
      ++i;
      continue;
    }
    const auto j = path.find('/', i);
    out.push_back(path.substr(i, j == std::string::npos ? std::string::npos : j - i));
    i = j == std::string::npos ? path.size() : j;
  }
  // A trailing slash is a different resource: keep "/runs/" distinct from "/runs".
  if (path.size() > 1 && path.back() == '/') out.emplace_back();
  return out;
}

void Router::add(const std::string& method, const std::string& pattern, RouteHandler handler) {
  if (pattern.empty() || pattern.front() != '/') {
    throw std::invalid_argument("route pattern must start with /: " + pattern);
  }
  for (const auto& r : routes_) {
    if (r.method == method && r.pattern == pattern) {
      throw std::invalid_argument(fmt::format("duplicate route {} {}", method, pattern));
    }
  }
  Route r{method, pattern, split_path(pattern), std::move(handler)};
  for (const auto& seg : r.segments) {
    const bool opens = seg.find('{') != std::string::npos;
    const auto close = seg.find('}');
    // "{name}" or "{name}.ext": a capture of a whole segment, or of a segment less its extension.
    const bool capture = seg.size() > 2 && seg.front() == '{' && close != std::string::npos && close > 1 &&
                         seg.find('{', 1) == std::string::npos &&
                         (close + 1 == seg.size() || (seg[close + 1] == '.' && close + 2 < seg.size() &&
                                                      seg.find('}', close + 1) == std::string::npos));
    if (opens && !capture)
      throw std::invalid_argument("a capture must be a whole segment or one with an extension: " + pattern);
  }
  routes_.push_back(std::move(r));
}

bool Router::match(const Route& route, const std::vector<std::string>& path, PathParams& params) {
  if (route.segments.size() != path.size()) return false;
  PathParams found;
  for (std::size_t i = 0; i < path.size(); ++i) {
    const std::string& seg = route.segments[i];
    if (!seg.empty() && seg.front() == '{') {
      const auto close = seg.find('}');
      const std::string_view ext = std::string_view(seg).substr(close + 1);  // "" or ".pdf"
      const std::string& got = path[i];
      if (got.size() <= ext.size() || std::string_view(got).substr(got.size() - ext.size()) != ext)
        return false;
      found.set(seg.substr(1, close - 1), got.substr(0, got.size() - ext.size()));
    } else if (seg != path[i]) {
      return false;
    }
  }
  params = std::move(found);
  return true;
}

Response Router::dispatch(const Request& req) const {
  const auto path = split_path(req.path);
  std::set<std::string> allowed;
  for (const auto& r : routes_) {
    PathParams params;
    if (!match(r, path, params)) continue;
    if (r.method == req.method) return r.handler(req, params);
    allowed.insert(r.method);
  }
  if (!allowed.empty()) {
    std::string allow;
    for (const auto& m : allowed) allow += (allow.empty() ? "" : ", ") + m;
    Response resp =
        error_response(405, "method_not_allowed",
                       fmt::format("{} is not allowed on {}; allowed: {}", req.method, req.path, allow));
    resp.headers["Allow"] = allow;
    return resp;
  }
  if (fallback_) return fallback_(req);
  throw NotFound(fmt::format("no resource at {}", req.path));
}

Response Router::handle(const Request& req) const {
  try {
    return dispatch(req);
  } catch (const HttpError& e) {
    return error_response(e);
  } catch (const std::invalid_argument& e) {
    return error_response(400, "bad_request", e.what());
  } catch (const std::exception& e) {
    spdlog::error("web: {} {} failed: {}", req.method, req.target, e.what());
    return error_response(500, "internal", e.what());
  }
}

std::string Router::route_of(const Request& req) const {
  const auto path = split_path(req.path);
  for (const auto& r : routes_) {
    PathParams params;
    if (r.method == req.method && match(r, path, params)) return r.pattern;
  }
  return {};
}

std::vector<RouteInfo> Router::routes() const {
  std::vector<RouteInfo> out;
  out.reserve(routes_.size());
  for (const auto& r : routes_) out.push_back({r.method, r.pattern});
  return out;
}

}  // namespace fogrig::web
