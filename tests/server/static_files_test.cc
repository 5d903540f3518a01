#include "server/static_files.h"

#include <gtest/gtest.h>

#include <fstream>

#include "tests/server/server_test_util.h"

namespace rebarcell::server {
namespace {

TEST(StaticFilesTest, ResolvesInsideTheRootOnly) {
  testing::TempDir dir;
  const auto root = dir.path() / "web";
  std::filesystem::create_directories(root / "js");
  std::ofstream(root / "index.html") << "<!doctype html>";
  std::ofstream(root / "js" / "app.js") << "export {}";
  std::ofstream(dir.path() / "secret.txt") << "no";
  std::filesystem::create_symlink(dir.path() / "secret.txt", root / "link.txt");
  const auto canonical = std::filesystem::weakly_canonical(root);
  EXPECT_EQ(ResolveStaticPath(root, "/").value(), canonical / "index.html");
  EXPECT_EQ(ResolveStaticPath(root, "/js/app.js").value(), canonical / "js" / "app.js");
  EXPECT_EQ(ResolveStaticPath(root, "//js//app.js").value(), canonical / "js" / "app.js");
  EXPECT_FALSE(ResolveStaticPath(root, "/../secret.txt"));
  EXPECT_FALSE(ResolveStaticPath(root, "/js/../../secret.txt"));
  EXPECT_FALSE(ResolveStaticPath(root, "/./index.html"));
  EXPECT_FALSE(ResolveStaticPath(root, "/js\\..\\..\\secret.txt"));
  EXPECT_FALSE(ResolveStaticPath(root, std::string("/index.html\0.js", 15)));
  EXPECT_FALSE(ResolveStaticPath(root, "relative.html"));
  EXPECT_FALSE(ResolveStaticPath(root, "/link.txt")) << "a symlink out of the root is refused";
}

TEST(StaticFilesTest, MimeTypesByExtension) {
  EXPECT_EQ(MimeTypeFor("index.html"), "text/html; charset=utf-8");
  EXPECT_EQ(MimeTypeFor("a/app.JS"), "text/javascript; charset=utf-8");
  EXPECT_EQ(MimeTypeFor("m.mjs"), "text/javascript; charset=utf-8");
  EXPECT_EQ(MimeTypeFor("s.css"), "text/css; charset=utf-8");
  EXPECT_EQ(MimeTypeFor("d.json"), "application/json");
  EXPECT_EQ(MimeTypeFor("i.svg"), "image/svg+xml");
  EXPECT_EQ(MimeTypeFor("i.png"), "image/png");
  EXPECT_EQ(MimeTypeFor("f.woff2"), "font/woff2");
  EXPECT_EQ(MimeTypeFor("x.wasm"), "application/wasm");
  EXPECT_EQ(MimeTypeFor("unknown.bin"), "application/octet-stream");
}

}  // namespace
}  // namespace rebarcell::server
