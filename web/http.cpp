#include "web/http.hpp"

#include <algorithm>
#include <cctype>

namespace fogrig::web {

bool HeaderNameLess::operator()(const std::string& a, const std::string& b) const {
  return std::lexicographical_compare(a.begin(), a.end(), b.begin(), b.end(), [](char x, char y) {
    return std::tolower(static_cast<unsigned char>(x)) < std::tolower(static_cast<unsigned char>(y));
  });
}

Request Request::from_target(std::string method, std::string target, std::string body) {
  Request r;
  r.method = std::move(method);
  r.target = std::move(target);
  r.body = std::move(body);
  if (r.target.empty() || r.target.front() != '/') {
    throw BadRequest("request target must be an absolute path starting with /", "target");
  }
  const auto q = r.target.find('?');
  const std::string_view t{r.target};
  r.path = percent_decode(t.substr(0, q), false, "target");
  // An empty segment ("//", also as %2F%2F) would match routes as if it were absent while the
  // role check (Api::required_role) and the static files see another path: refuse it.
  if (r.path.find("//") != std::string::npos)
    throw BadRequest("request target has an empty path segment (//)", "target");
  if (q != std::string::npos) r.query = Query::parse(t.substr(q + 1));
  return r;
}

std::string Request::header(const std::string& name) const {
  const auto it = headers.find(name);
  return it == headers.end() ? std::string{} : it->second;
}

Response Response::json(const nlohmann::json& body, int status) {
  Response r;
  r.status = status;
  // Replace invalid UTF-8 (e.g. from a device string) instead of failing the whole response.
  r.body = body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  return r;
}

Response Response::text(std::string body, std::string content_type, int status) {
  Response r;
  r.status = status;
  r.body = std::move(body);
  r.content_type = std::move(content_type);
  return r;
}

Response error_response(int status, const std::string& code, const std::string& message,
                        const std::string& field) {
  nlohmann::json err{{"code", code}, {"message", message}};
  if (!field.empty()) err["field"] = field;
  return Response::json({{"error", err}}, status);
}

Response error_response(const HttpError& e) {
  return error_response(e.status(), e.code(), e.what(), e.field());
}

nlohmann::json json_body(const Request& req) {
  nlohmann::json j = nlohmann::json::parse(req.body, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded()) throw BadRequest("body must be a JSON object (it does not parse)", "body");
  if (!j.is_object()) throw BadRequest("body must be a JSON object", "body");
  return j;
}

}  // namespace fogrig::web
