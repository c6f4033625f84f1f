// libFuzzer target for HTTP request handling: bytes -> the request parser the server uses
// (Beast request_parser<string_body> with ServerOptions' default body and header limits) ->
// detail::respond() (what Session calls: target split and decoded, headers copied) ->
// Api::handle on a real temporary SQLite database holding two runs (one with a stream of
// samples, segments, events, results), a static directory with a secret file planted beside it,
// and bearer tokens. Properties checked on every input:
//  * a parser error maps to the server's 400 / 413 / 431 reply (detail::parse_error_reply);
//  * every response has a status in the set docs/api.md documents, and never 500 "internal";
//  * a JSON response body parses; an error (status >= 400) has the documented shape
//    {"error": {"code": string, "message": string, "field"?: string}} with the status's code;
//  * no body holds a token, a token's SHA-256, the temporary directory's path (the database,
//    the secret file) or the secret file's content unless the request itself carried it (a
//    path echoed in a 404); a 200 from the static files is one of the files in the static
//    directory, byte for byte.
// The first input byte picks the Api: bit 0 set = tokens required (viewer / operator tokens
// below; the failure limit is set high so that fuzzing does not lock itself out, the lockout
// has its own tests), else open. The control hooks are set so that their routes exist and the
// web layer's validation (body JSON, fields, run ids) runs; past it they throw Conflict (the
// harness has no procedure engine: that is documented, not a success).
// Run: fuzz_http_request fuzz/corpus/fuzz_http_request -max_total_time=60
#include <stdlib.h>

#include <boost/beast/http.hpp>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <string>

#include "core/sha256.hpp"
#include "storage/run_store.hpp"
#include "storage/sample_store.hpp"
#include "web/api.hpp"
#include "web/session.hpp"

namespace fs = std::filesystem;
namespace http = boost::beast::http;
using namespace fogrig;

namespace {

[[noreturn]] void fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "fuzz_http_request: property failed: %s\n%s\n", what, detail.c_str());
  std::abort();
}

constexpr const char* kViewerToken = "viewer-token-0123456789";
constexpr const char* kOperatorToken = "operator-token-0123456789";
constexpr const char* kSecret = "SECRET-FILE-BESIDE-THE-STATIC-DIR";

struct Harness {
  fs::path dir;
  std::map<std::string, std::string> static_files;  // content of every file under www/
  std::unique_ptr<web::Api> open_api, auth_api;
  std::vector<std::string> forbidden;  // must appear in no response body

  Harness() {
    std::string tmpl = (fs::temp_directory_path() / "fuzz-http-XXXXXX").string();
    if (!mkdtemp(tmpl.data())) fail("mkdtemp", tmpl);
    dir = tmpl;
    const auto db = (dir / "runs.db").string();
    {
      storage::RunStore store(db);
      const auto run1 = store.create_run("noise", {{"duration_s", 2}}, {{"steps", nlohmann::json::array()}},
                                         {{"imu", "space4"}}, {{"seed", 42}}, "alice");
      store.set_status(run1, storage::RunStatus::running);
      const auto seg = store.begin_segment(run1, 0, "static", "static", 0, {{"azimuth_deg", 0}});
      store.end_segment(seg, 199);
      store.add_event(run1, "info", "engine", "started");
      store.add_event(run1, "warning", "daq", "gap of 2 samples", {{"lost", 2}}, 50);
      store.put_result(run1, "noise", 1, {{"pipeline", "noise"}, {"verdict", "pass"}});
      {
        storage::SampleWriter writer(db);
        writer.open_stream(run1, 0, storage::StreamLayout{});
        for (int i = 0; i < 200; ++i) {
          core::RawSample s;
          s.index = i;
          s.counter = static_cast<std::uint16_t>(i);
          s.time_us = static_cast<std::uint32_t>(i * 5000);
          s.rate = {3000, i, -i, 0, 0, 0};
          s.temp = {static_cast<std::int16_t>(25 * 256), 0, 0, 0};
          writer.push(run1, 0, s);
        }
        writer.flush();
      }
      store.set_status(run1, storage::RunStatus::completed);
      const auto run2 = store.create_run("multiposition", {}, {}, {}, nullptr, "bob");
      store.set_status(run2, storage::RunStatus::failed, "turntable fault");
    }
    const fs::path www = dir / "www";
    fs::create_directories(www / "sub");
    auto put = [](const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; };
    put(www / "index.html", "<h1>operator page</h1>");
    put(www / "app.js", "console.log('app');");
    put(www / "sub" / "style.css", "body{}");
    put(dir / "secret.txt", kSecret);
    fs::create_directories(dir / "www-evil");
    put(dir / "www-evil" / "x.txt", kSecret);
    for (const auto& e : fs::recursive_directory_iterator(www)) {
      if (!e.is_regular_file()) continue;
      std::ifstream in(e.path(), std::ios::binary);
      static_files[e.path().string()] = std::string(std::istreambuf_iterator<char>(in), {});
    }

    web::ApiContext ctx;
    ctx.db_path = db;
    ctx.static_dir = www.string();
    ctx.version = "fuzz";
    ctx.hooks.start_run = [](const std::string&, const nlohmann::json&, const std::string&) -> std::int64_t {
      throw web::Conflict("the fuzz harness has no procedure engine");
    };
    ctx.hooks.control_run = [](std::int64_t, const std::string&) {
      throw web::Conflict("the fuzz harness has no procedure engine");
    };
    ctx.hooks.answer_prompt = [](std::int64_t, const std::string&) {
      throw web::Conflict("no prompt is open (fuzz harness)");
    };
    ctx.hooks.rig_status = [] {
      return nlohmann::json{{"imu", {{"connected", false}}}, {"simulated", true}};
    };
    ctx.hooks.list_procedures = [] { return nlohmann::json::array(); };
    open_api = std::make_unique<web::Api>(ctx);
    ctx.auth.enabled = true;
    ctx.auth.max_failures = 1 << 30;
    ctx.auth.tokens = {{"viewer", web::Role::viewer, core::sha256(kViewerToken)},
                       {"operator", web::Role::operator_, core::sha256(kOperatorToken)}};
    auth_api = std::make_unique<web::Api>(ctx);
    forbidden = {
        kViewerToken, kOperatorToken, core::sha256_hex(kViewerToken), core::sha256_hex(kOperatorToken),
        dir.string(), kSecret};
  }
  ~Harness() {
    open_api.reset();
    auth_api.reset();
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
  Harness(const Harness&) = delete;
  Harness& operator=(const Harness&) = delete;
};

Harness& harness() {
  static Harness h;
  return h;
}

const std::map<int, std::set<std::string>>& documented_statuses() {
  // docs/api.md "Conventions" (and the success statuses of the endpoints).
  static const std::map<int, std::set<std::string>> m = {
      {200, {}},
      {201, {}},
      {202, {}},
      {400, {"bad_request"}},
      {401, {"unauthorized"}},
      {403, {"forbidden"}},
      {404, {"not_found"}},
      {405, {"method_not_allowed"}},
      {409, {"conflict"}},
      {413, {"payload_too_large"}},
      {415, {"unsupported_media_type"}},
      {429, {"too_many_requests"}},
      {431, {"header_too_large"}},
  };
  return m;
}

void check_error_shape(int status, const std::string& code, const std::string& message) {
  const auto& m = documented_statuses();
  const auto it = m.find(status);
  if (it == m.end()) fail("undocumented status", std::to_string(status) + " " + code + ": " + message);
  if (status >= 400 && !it->second.count(code))
    fail("error code does not match the status", std::to_string(status) + " " + code);
  if (status >= 400 && message.empty()) fail("error without a message", std::to_string(status));
}

void check_response(const web::Response& r, const std::string& request) {
  if (r.stream) fail("unexpected stream", request);
  if (r.status == 500) fail("500 internal", request + "\n-> " + r.body);
  if (!documented_statuses().count(r.status)) fail("undocumented status", std::to_string(r.status));
  const bool json = r.content_type.rfind("application/json", 0) == 0;
  if (json) {
    const auto j = nlohmann::json::parse(r.body, nullptr, false);
    if (j.is_discarded()) fail("JSON body does not parse", request + "\n-> " + r.body);
    if (r.status >= 400) {
      if (!j.is_object() || !j.contains("error") || !j["error"].is_object()) fail("error shape", r.body);
      const auto& e = j["error"];
      if (!e.contains("code") || !e["code"].is_string() || !e.contains("message") ||
          !e["message"].is_string())
        fail("error shape", r.body);
      if (e.contains("field") && !e["field"].is_string()) fail("error field not a string", r.body);
      for (const auto& [k, v] : e.items())
        if (k != "code" && k != "message" && k != "field") fail("error has an undocumented key", r.body);
      check_error_shape(r.status, e["code"].get<std::string>(), e["message"].get<std::string>());
    }
  } else if (r.status >= 400) {
    fail("error response is not JSON", std::to_string(r.status) + " " + r.content_type);
  }
  // (What the request itself carries may be echoed, e.g. its path in a 404: not a leak.)
  for (const auto& f : harness().forbidden)
    if (r.body.find(f) != std::string::npos && request.find(f) == std::string::npos)
      fail("response leaks", f + "\nin " + request + "\n-> " + r.body);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  Harness& h = harness();
  const bool with_auth = (data[0] & 1) != 0;
  const std::string bytes(reinterpret_cast<const char*>(data + 1), size - 1);
  const web::ServerOptions options;  // the server's defaults: body 1 MiB, header 16 KiB

  http::request_parser<http::string_body> parser;
  parser.body_limit(options.body_limit);
  parser.header_limit(static_cast<std::uint32_t>(options.header_limit));
  parser.eager(true);
  boost::beast::error_code ec;
  std::size_t used = 0;
  while (!parser.is_done() && used < bytes.size()) {
    const auto n = parser.put(boost::asio::buffer(bytes.data() + used, bytes.size() - used), ec);
    used += n;
    if (ec == http::error::need_more) {
      ec = {};
      break;  // all the input there is
    }
    if (ec || n == 0) break;
  }
  if (!ec && !parser.is_done()) {
    parser.put_eof(ec);  // the client closed: a body delimited by the end of the stream ends here
  }
  if (ec) {
    const auto reply = fogrig::web::detail::parse_error_reply(ec, options);
    if (!reply) return 0;  // the client left mid-request: no reply, the connection closes
    check_error_shape(reply->status, reply->code, reply->message);
    const web::Response r = web::error_response(reply->status, reply->code, reply->message);
    check_response(r, bytes);
    return 0;
  }
  if (!parser.is_done()) return 0;
  auto req = parser.release();
  const std::string target(req.target());
  const web::Api& api = with_auth ? *h.auth_api : *h.open_api;
  const web::Response r = fogrig::web::detail::respond(api.handler(), std::move(req), "192.0.2.7");
  check_response(r, bytes);
  auto is_static_file = [&] {
    for (const auto& [path, content] : h.static_files)
      if (content == r.body) return true;
    return false;
  };
  if (r.status == 200 && target.rfind("/api/", 0) != 0 && target.rfind("/metrics", 0) != 0 &&
      !is_static_file())
    fail("a static 200 that is no file of the static directory", target + "\n-> " + r.body);
  // Tokens required: without a valid token only the health check and the static files answer.
  const bool has_token =
      bytes.find(kViewerToken) != std::string::npos || bytes.find(kOperatorToken) != std::string::npos;
  if (with_auth && !has_token && r.status < 300 && !is_static_file()) {
    const auto j = nlohmann::json::parse(r.body, nullptr, false);
    const bool health = j.is_object() && j.value("status", "") == "ok" && j.value("version", "") == "fuzz";
    if (!health) fail("answered without a token", bytes + "\n-> " + r.body.substr(0, 200));
  }
  return 0;
}
