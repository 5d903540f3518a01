#pragma once
// Durable small files for the cell simulator's journal: a write either replaces the whole file
// or leaves the old one (temp file + fsync + rename + fsync of the directory).

#include <filesystem>
#include <optional>
#include <string>

namespace rebarcell::cell {

// Writes `bytes` to `path` durably: `path`.tmp is written and fsynced, renamed over `path`, and
// the directory is fsynced. Throws std::runtime_error naming the path and the errno text on
// failure. Thread-compatible (one writer per path).
void WriteFileDurably(const std::filesystem::path& path, const std::string& bytes);

// The whole file, or nullopt when it does not exist. Throws std::runtime_error when it exists
// but cannot be read.
std::optional<std::string> ReadWholeFile(const std::filesystem::path& path);

}  // namespace rebarcell::cell
