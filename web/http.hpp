// Transport-free HTTP request/response values and the JSON error contract of the API.
//
// The handler layer (router, API) works only on these types, so it can be tested without a
// socket and compiled without Boost.Beast; web/server.cpp converts to and from Beast messages.
#pragma once

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "web/errors.hpp"
#include "web/query.hpp"

namespace fogrig::web {

inline constexpr std::string_view kJsonContentType = "application/json; charset=utf-8";

// Case-insensitive header name comparison (RFC 9110 field names).
struct HeaderNameLess {
  bool operator()(const std::string& a, const std::string& b) const;
};
using Headers = std::map<std::string, std::string, HeaderNameLess>;

struct Request {
  std::string method;  // as received, e.g. "GET"
  std::string target;  // raw request-target, e.g. "/api/v1/runs?limit=5"
  std::string path;    // percent-decoded path without the query, e.g. "/api/v1/runs"
  Query query;         // parsed query string
  Headers headers;
  std::string body;
  std::string remote_address;  // the peer's IP address (set by the server; "" in handler tests)
  // Who the bearer token names, set by web::Api after its check: the token's name, role
  // ("viewer" | "operator" | "admin") and source ("config" | "database"); "" when no token
  // matched (auth off, an open read).
  std::string auth_name;
  std::string auth_role;
  std::string auth_source;

  // Builds path and query from a raw target; throws BadRequest (field "target") when the
  // target is not an origin-form path or has a bad percent escape.
  static Request from_target(std::string method, std::string target, std::string body = {});
  // The header's value or "" when absent.
  std::string header(const std::string& name) const;
};

// The body of a streamed response (server-sent events): the server writes the head, then what
// take() returns whenever the source calls its wake function, a heartbeat() after
// heartbeat_interval() without data, and closing() before it closes on shutdown. The connection
// is not kept alive. start(), take() and finished() are called on the connection's strand;
// the wake function may be called from any thread.
class StreamSource {
 public:
  virtual ~StreamSource() = default;
  virtual void start(std::function<void()> wake) = 0;
  virtual std::string take() = 0;  // "" = nothing now
  virtual std::string heartbeat() = 0;
  virtual std::string closing() = 0;
  virtual bool finished() const = 0;  // the source has ended (after take() returned the rest)
  virtual std::chrono::milliseconds heartbeat_interval() const = 0;
};

struct Response {
  int status = 200;
  std::string content_type{kJsonContentType};
  std::string body;
  Headers headers;  // extra headers (e.g. Allow); Content-Type/Length are set by the server
  std::shared_ptr<StreamSource> stream;  // set: a streamed body instead of `body`

  static Response json(const nlohmann::json& body, int status = 200);
  static Response text(std::string body, std::string content_type, int status = 200);
};

// The JSON error response of an HttpError / of a status, code and message.
Response error_response(const HttpError& e);
Response error_response(int status, const std::string& code, const std::string& message,
                        const std::string& field = {});

// Parses the request body as a JSON object; throws BadRequest (field "body") otherwise.
nlohmann::json json_body(const Request& req);

}  // namespace fogrig::web
