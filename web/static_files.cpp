// Static files for the operator page, safe against path traversal: the URL path is split into
// segments, "." / ".." / empty-name / backslash / NUL segments are refused, and the resolved
// file (symlinks followed) must still lie inside the canonical root directory.
#include "web/static_files.hpp"

#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "web/errors.hpp"
#include "web/http.hpp"

namespace fogrig::web {
namespace {

namespace fs = std::filesystem;

constexpr std::uintmax_t kMaxStaticFileBytes = 16u << 20;

std::string static_content_type(const fs::path& p) {
  const auto ext = p.extension().string();
  if (ext == ".html" || ext == ".htm") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json") return std::string(kJsonContentType);
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".ico") return "image/x-icon";
  if (ext == ".txt") return "text/plain; charset=utf-8";
  return "application/octet-stream";
}

bool static_inside(const fs::path& root, const fs::path& p) {
  auto r = root.begin();
  auto q = p.begin();
  for (; r != root.end(); ++r, ++q) {
    if (q == p.end() || *r != *q) return false;
  }
  return true;
}

}  // namespace

Handler static_files(const std::string& dir) {
  std::error_code ec;
  const fs::path root = fs::canonical(dir, ec);
  if (ec) throw std::invalid_argument(fmt::format("static_dir '{}' does not exist: {}", dir, ec.message()));
  return [root](const Request& req) -> Response {
    const NotFound not_found(fmt::format("no resource at {}", req.path));
    if (req.path.rfind("/api/", 0) == 0) throw not_found;
    if (req.method != "GET") {
      Response resp =
          error_response(405, "method_not_allowed",
                         fmt::format("{} is not allowed on {}; allowed: GET", req.method, req.path));
      resp.headers["Allow"] = "GET";
      return resp;
    }
    fs::path rel;
    const auto segments = split_path(req.path);
    for (std::size_t i = 0; i < segments.size(); ++i) {
      const auto& s = segments[i];
      const bool last_empty = s.empty() && i + 1 == segments.size();  // trailing slash
      if (last_empty) break;
      if (s.empty() || s == "." || s == ".." ||
          s.find_first_of(std::string_view("\\\0", 2)) != std::string::npos) {
        throw not_found;
      }
      rel /= s;
    }
    if (rel.empty() || req.path.back() == '/') rel /= "index.html";
    std::error_code err;
    const fs::path file = fs::canonical(root / rel, err);
    if (err || !static_inside(root, file) || !fs::is_regular_file(file, err)) throw not_found;
    if (fs::file_size(file, err) > kMaxStaticFileBytes)
      throw HttpError(500, "internal", "static file too large");
    std::ifstream in(file, std::ios::binary);
    std::ostringstream body;
    body << in.rdbuf();
    if (!in) throw HttpError(500, "internal", fmt::format("cannot read {}", req.path));
    return Response::text(body.str(), static_content_type(file));
  };
}

}  // namespace fogrig::web
