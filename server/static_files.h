#pragma once
// Static files of the dashboard (web/): path resolution that cannot leave the root, and MIME
// types by extension.

#include <filesystem>
#include <optional>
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

}  // namespace rebarcell::server
