#include "gateway/static_files.h"

#include <httplib.h>

#include <fstream>
#include <sstream>

#include "services/common/log.h"

namespace ambulo::gateway {
namespace {

namespace fs = std::filesystem;

void NotFoundPage(httplib::Response& res, const std::string& what) {
  res.status = 404;
  res.set_content("<!doctype html><html><head><meta charset=\"utf-8\"><title>Not found</title>"
                  "</head><body><h1>404 Not found</h1><p>" + what + "</p></body></html>",
                  "text/html; charset=utf-8");
}

std::string HtmlEscape(std::string_view s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      case '"': out += "&quot;"; break;
      default: out.push_back(c);
    }
  }
  return out;
}

// True if every segment of the URL path is a plain name.
bool SafeRelative(std::string_view rel) {
  if (rel.find('\\') != std::string_view::npos || rel.find('\0') != std::string_view::npos) {
    return false;
  }
  std::size_t start = 0;
  while (start <= rel.size()) {
    std::size_t end = rel.find('/', start);
    if (end == std::string_view::npos) end = rel.size();
    const std::string_view seg = rel.substr(start, end - start);
    if (seg.empty() || seg == "." || seg == "..") return false;
    start = end + 1;
  }
  return true;
}

}  // namespace

std::string_view ContentTypeFor(const fs::path& file) {
  std::string ext = file.extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".html" || ext == ".htm") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json" || ext == ".map") return "application/json";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".gif") return "image/gif";
  if (ext == ".ico") return "image/x-icon";
  if (ext == ".woff2") return "font/woff2";
  if (ext == ".woff") return "font/woff";
  if (ext == ".txt") return "text/plain; charset=utf-8";
  if (ext == ".wasm") return "application/wasm";
  return "application/octet-stream";
}

fs::path DefaultWebRoot() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (ec || exe.empty()) return {};
  return (exe.parent_path().parent_path() / "web").lexically_normal();
}

void AddStaticRoutes(httplib::Server& server, const fs::path& web_root) {
  std::error_code ec;
  const bool present = !web_root.empty() && fs::is_directory(web_root, ec);
  const fs::path root = present ? fs::canonical(web_root, ec) : web_root;
  if (!present || ec) {
    services::LogWarn("web root missing: the dashboard is not served",
                      {{"web_root", web_root.string()}});
  } else {
    services::LogInfo("serving the dashboard", {{"web_root", root.string()}});
  }
  server.Get(R"(/(.*))", [root, present](const httplib::Request& req, httplib::Response& res) {
    const std::string rel = req.matches[1];
    if (rel.rfind("v1/", 0) == 0) {
      res.status = 404;
      res.set_content("{\"error\":{\"code\":\"NOT_FOUND\",\"message\":\"no route for GET " +
                          HtmlEscape(req.path) + "\"}}",
                      "application/json");
      return;
    }
    if (!present) {
      NotFoundPage(res, "The dashboard is not installed: the web root " +
                            HtmlEscape(root.string()) +
                            " does not exist. Build the dashboard target or pass --web-root.");
      return;
    }
    if (!rel.empty() && !SafeRelative(rel.back() == '/' ? std::string_view(rel).substr(0, rel.size() - 1)
                                                        : std::string_view(rel))) {
      res.status = 400;
      res.set_content("bad path", "text/plain; charset=utf-8");
      return;
    }
    std::error_code fec;
    fs::path file = rel.empty() ? root / "index.html" : root / rel;
    if (fs::is_directory(file, fec)) file /= "index.html";
    const fs::path real = fs::canonical(file, fec);
    const auto [root_end, real_it] =
        std::mismatch(root.begin(), root.end(), real.begin(), real.end());
    if (fec || root_end != root.end() || !fs::is_regular_file(real, fec)) {
      NotFoundPage(res, "No such page: " + HtmlEscape(req.path));
      return;
    }
    std::ifstream in(real, std::ios::binary);
    std::ostringstream body;
    body << in.rdbuf();
    if (!in.good() && !in.eof()) {
      res.status = 500;
      res.set_content("cannot read file", "text/plain; charset=utf-8");
      return;
    }
    res.status = 200;
    res.set_content(body.str(), std::string(ContentTypeFor(real)));
    res.set_header("X-Content-Type-Options", "nosniff");
  });
}

}  // namespace ambulo::gateway
