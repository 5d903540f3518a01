#include "tools/rebarcell/cage_files.h"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>

#include "core/formats/cage_json.h"
#include "core/formats/ifc_import.h"

namespace rebarcell::cli {
namespace {

bool EndsWithIgnoringCase(const std::string& s, const std::string& suffix) {
  if (s.size() < suffix.size()) return false;
  for (std::size_t i = 0; i < suffix.size(); ++i) {
    const char a = s[s.size() - suffix.size() + i];
    const char b = suffix[i];
    if (std::tolower(static_cast<unsigned char>(a)) != b) return false;
  }
  return true;
}

std::optional<std::string> ReadWholeFile(const std::string& path, std::string& error) {
  if (path == "-") {
    std::ostringstream ss;
    ss << std::cin.rdbuf();
    return ss.str();
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    error = "cannot open '" + path + "': " + std::strerror(errno);
    return std::nullopt;
  }
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) {
    error = "cannot read '" + path + "': " + std::strerror(errno);
    return std::nullopt;
  }
  return text;
}

}  // namespace

LoadedCage LoadCageFile(const std::string& path) {
  LoadedCage out;
  if (EndsWithIgnoringCase(path, ".ifc")) {
    out.format = "ifc";
    auto imported = formats::ImportIfcFile(path);
    out.cage = std::move(imported.cage);
    out.problems = std::move(imported.problems);
    return out;
  }
  std::string error;
  const auto text = ReadWholeFile(path, error);
  if (!text) {
    out.problems.push_back({formats::Severity::kError, "", error});
    return out;
  }
  out.format = "cage-json";
  formats::CageReadResult r = formats::ReadCageJson(*text);
  out.cage = std::move(r.cage);
  out.problems = std::move(r.problems);
  return out;
}

}  // namespace rebarcell::cli
