// The dashboard's static files (gateway/web, built into <build>/web) on the gateway's HTTP port.
//
//   GET /            -> <root>/index.html
//   GET /<path>      -> <root>/<path> with its content type (by extension); a directory serves
//                       its index.html
// Paths are decoded by httplib; any segment "..", "." or empty, a backslash or NUL is rejected
// (400) before touching the file system, and the resolved file must lie inside the canonical
// root (symlinks pointing out are 404). A missing root is not fatal: the gateway logs a warning
// at start and every page request gets a clear HTML 404 naming the expected directory. Paths
// under /v1/ are never served from files (unknown API routes keep their JSON 404).
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace httplib {
class Server;
}

namespace ambulo::gateway {

// The Content-Type for a file name ("index.html" -> "text/html; charset=utf-8"); unknown
// extensions are application/octet-stream.
std::string_view ContentTypeFor(const std::filesystem::path& file);

// <directory of the running binary>/../web (/proc/self/exe); empty if that cannot be read.
std::filesystem::path DefaultWebRoot();

// Registers GET / and GET /<path> (call after the API routes: httplib matches in order).
void AddStaticRoutes(httplib::Server& server, const std::filesystem::path& web_root);

}  // namespace ambulo::gateway
