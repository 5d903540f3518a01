#pragma once
// Static files of the dashboard (web/): path resolution that cannot leave the root, and MIME
// types by extension.

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>

namespace rebarcell::server {

// The file under `root` for the decoded URL path `path` ("/" and directories map to
// index.html). nullopt when the path has a ".." or "." segment, a backslash or NUL, is not
// absolute, or resolves (after symlinks) outside `root`. Does not check that the file exists.
std::optional<std::filesystem::path> ResolveStaticPath(const std::filesystem::path& root,
                                                       std::string_view path);

// Content-Type for a file name by its extension ("text/html; charset=utf-8", ...);
// "application/octet-stream" for unknown extensions.
std::string_view MimeTypeFor(const std::filesystem::path& file);

// Maps a dashboard URL path to a path under the web root: /vendor/three/... is served from
// node_modules/three/... (installed by `./run setup` with npm ci); node_modules/, tests/ and the
// npm manifests themselves are not served. nullopt for paths that are not served.
std::optional<std::string> DashboardFilePath(std::string_view path);

}  // namespace rebarcell::server
