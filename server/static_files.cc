#include "server/static_files.h"

#include <algorithm>
#include <cctype>
#include <string>
#include <system_error>

namespace rebarcell::server {

std::optional<std::filesystem::path> ResolveStaticPath(const std::filesystem::path& root,
                                                       std::string_view path) {
  if (path.empty() || path.front() != '/') return std::nullopt;
  if (path.find('\0') != std::string_view::npos || path.find('\\') != std::string_view::npos)
    return std::nullopt;
  std::filesystem::path rel;
  std::string_view rest = path.substr(1);
  while (!rest.empty()) {
    const auto slash = rest.find('/');
    const std::string_view seg = rest.substr(0, slash);
    rest = slash == std::string_view::npos ? std::string_view() : rest.substr(slash + 1);
    if (seg.empty()) continue;
    if (seg == "." || seg == "..") return std::nullopt;
    rel /= std::string(seg);
  }
  std::error_code ec;
  const auto canonical_root = std::filesystem::weakly_canonical(root, ec);
  if (ec) return std::nullopt;
  auto candidate = canonical_root / rel;
  if (std::filesystem::is_directory(candidate, ec)) candidate /= "index.html";
  const auto resolved = std::filesystem::weakly_canonical(candidate, ec);
  if (ec) return std::nullopt;
  // The resolved file (symlinks followed) must stay under the root.
  auto r = canonical_root.begin();
  auto f = resolved.begin();
  for (; r != canonical_root.end(); ++r, ++f) {
    if (r->empty()) continue;  // trailing separator of the root
    if (f == resolved.end() || *r != *f) return std::nullopt;
  }
  return resolved;
}

std::optional<std::string> DashboardFilePath(std::string_view path) {
  constexpr std::string_view kVendorThree = "/vendor/three/";
  if (path.starts_with(kVendorThree)) {
    return "/node_modules/three/" + std::string(path.substr(kVendorThree.size()));
  }
  for (std::string_view hidden : {"/node_modules/", "/tests/"}) {
    if (path.starts_with(hidden)) return std::nullopt;
  }
  if (path == "/package.json" || path == "/package-lock.json") return std::nullopt;
  return std::string(path);
}

std::string_view MimeTypeFor(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".html" || ext == ".htm") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json" || ext == ".map") return "application/json";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".gif") return "image/gif";
  if (ext == ".ico") return "image/vnd.microsoft.icon";
  if (ext == ".webp") return "image/webp";
  if (ext == ".woff") return "font/woff";
  if (ext == ".woff2") return "font/woff2";
  if (ext == ".wasm") return "application/wasm";
  if (ext == ".txt" || ext == ".md") return "text/plain; charset=utf-8";
  if (ext == ".glb") return "model/gltf-binary";
  if (ext == ".gltf") return "model/gltf+json";
  if (ext == ".ifc") return "model/ifc";
  return "application/octet-stream";
}

}  // namespace rebarcell::server
