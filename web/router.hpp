// Method + path-pattern routing for the handler layer (no I/O, no Beast).
//
//   Router r;
//   r.add("GET", "/api/v1/runs/{id}", [](const Request& req, const PathParams& p) { ... });
//   Response resp = r.handle(req);
//
// Patterns are literal segments, {name} captures of one whole segment and {name}.ext captures of
// a segment that ends in .ext, less the extension ("/certificates/{cid}.pdf"). handle():
//   * a route matches path and method      -> its handler's response;
//   * the path matches only other methods  -> 405 with `Allow: GET, POST`;
//   * nothing matches                      -> the fallback (if set) or 404.
// Exceptions from handlers become JSON errors: HttpError -> its status; std::invalid_argument
// -> 400; anything else -> 500 "internal" (logged). handle() is const and thread-safe once
// routes are added; handlers must be safe to call concurrently.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "web/http.hpp"

namespace fogrig::web {

class PathParams {
 public:
  void set(const std::string& name, std::string value) { values_[name] = std::move(value); }
  const std::string& str(const std::string& name) const;  // throws std::out_of_range if no capture
  // The capture as an integer >= 1 (ids); throws BadRequest naming it otherwise.
  std::int64_t id(const std::string& name) const;

 private:
  std::map<std::string, std::string> values_;
};

using RouteHandler = std::function<Response(const Request&, const PathParams&)>;
using Handler = std::function<Response(const Request&)>;

struct RouteInfo {
  std::string method;   // "GET"
  std::string pattern;  // "/api/v1/runs/{id}" (OpenAPI path syntax)
};

class Router {
 public:
  // Throws std::invalid_argument on a malformed pattern or a duplicate (method, pattern).
  void add(const std::string& method, const std::string& pattern, RouteHandler handler);
  // Called for paths no route matches (e.g. static files); it may throw NotFound.
  void set_fallback(Handler fallback) { fallback_ = std::move(fallback); }

  Response handle(const Request& req) const;
  std::vector<RouteInfo> routes() const;
  // The pattern of the route that matches path and method, or "" (metrics labels).
  std::string route_of(const Request& req) const;

 private:
  struct Route {
    std::string method;
    std::string pattern;
    std::vector<std::string> segments;  // "{name}" for captures
    RouteHandler handler;
  };
  Response dispatch(const Request& req) const;
  static bool match(const Route& route, const std::vector<std::string>& path, PathParams& params);

  std::vector<Route> routes_;
  Handler fallback_;
};

// Splits "/a/b/c" into {"a","b","c"}; "/" gives {}.
std::vector<std::string> split_path(const std::string& path);

}  // namespace fogrig::web
