// The parts of web/session.hpp that do not depend on the stream type: the shared server state
// (connection caps, the session registry), the handler call and the parse-error replies.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "web/session.hpp"

// GCC's -Wnull-dereference fires inside inlined Boost.Asio internals at -O2 (see server.cpp).
#pragma GCC diagnostic ignored "-Wnull-dereference"

namespace fogrig::web::detail {

namespace beast = boost::beast;
namespace http = boost::beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;

// --- ServerShared ---------------------------------------------------------------------------

std::uint64_t ServerShared::add(std::weak_ptr<SessionBase> s) {
  std::lock_guard lock(mutex);
  const auto id = ++next_session;
  sessions.emplace(id, std::move(s));
  return id;
}

void ServerShared::remove(std::uint64_t id) {
  {
    std::lock_guard lock(mutex);
    sessions.erase(id);
  }
  changed.notify_all();
}

std::size_t ServerShared::open_sessions() {
  std::lock_guard lock(mutex);
  return sessions.size();
}

bool ServerShared::admit(const std::string& address) {
  std::lock_guard lock(mutex);
  auto& n = per_address[address];
  if (admitted >= max_connections || n >= options.max_connections_per_address) {
    if (n == 0) per_address.erase(address);
    return false;
  }
  ++n;
  ++admitted;
  return true;
}

void ServerShared::release(const std::string& address) {
  std::lock_guard lock(mutex);
  --admitted;
  const auto it = per_address.find(address);
  if (it != per_address.end() && --it->second == 0) per_address.erase(it);
}

std::vector<std::shared_ptr<SessionBase>> ServerShared::live_sessions() {
  std::lock_guard lock(mutex);
  std::vector<std::shared_ptr<SessionBase>> out;
  for (auto& [id, weak] : sessions) {
    if (auto s = weak.lock()) out.push_back(std::move(s));
  }
  return out;
}

namespace {

bool is_http_parse_error(const beast::error_code& ec) {
  return ec.category() == make_error_code(http::error::bad_target).category();
}

}  // namespace

web::Response respond(const Handler& handler, http::request<http::string_body>&& req,
                      const std::string& remote_address) {
  try {
    Request r = Request::from_target(std::string(req.method_string()), std::string(req.target()),
                                     std::move(req.body()));
    for (const auto& field : req) r.headers[std::string(field.name_string())] = std::string(field.value());
    r.remote_address = remote_address;
    return handler(r);
  } catch (const HttpError& e) {
    return error_response(e);
  } catch (const std::exception& e) {
    spdlog::error("web: handler failed on {} {}: {}", std::string(req.method_string()),
                  std::string(req.target()), e.what());
    return error_response(500, "internal", e.what());
  }
}

std::optional<ParseErrorReply> parse_error_reply(const beast::error_code& ec, const ServerOptions& options) {
  if (ec == http::error::end_of_stream || ec == http::error::partial_message || ec == http::error::need_more)
    return std::nullopt;  // the client left (mid-request or between requests)
  if (ec == http::error::body_limit)
    return ParseErrorReply{
        413, "payload_too_large",
        "request body exceeds the limit of " + std::to_string(options.body_limit) + " bytes"};
  if (ec == http::error::header_limit)
    return ParseErrorReply{
        431, "header_too_large",
        "request header exceeds the limit of " + std::to_string(options.header_limit) + " bytes"};
  if (is_http_parse_error(ec))
    return ParseErrorReply{400, "bad_request", "malformed HTTP request: " + ec.message()};
  return std::nullopt;
}

std::string peer_address(const tcp::socket& socket) {
  beast::error_code ec;
  const auto peer = socket.remote_endpoint(ec);
  if (ec) return {};
  const auto a = peer.address();
  return a.is_v6() && a.to_v6().is_v4_mapped()
             ? net::ip::make_address_v4(net::ip::v4_mapped, a.to_v6()).to_string()
             : a.to_string();
}

}  // namespace fogrig::web::detail
