#include "tools/rebarcell-cell/durable_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace rebarcell::cell {

namespace {

[[noreturn]] void Throw(const std::string& what, const std::filesystem::path& path) {
  throw std::runtime_error(what + " '" + path.string() + "': " + std::strerror(errno));
}

void FsyncPath(const std::filesystem::path& path, int flags) {
  const int fd = ::open(path.c_str(), flags);
  if (fd < 0) Throw("cannot open", path);
  if (::fsync(fd) != 0) {
    ::close(fd);
    Throw("cannot fsync", path);
  }
  ::close(fd);
}

}  // namespace

void WriteFileDurably(const std::filesystem::path& path, const std::string& bytes) {
  const std::filesystem::path tmp = path.string() + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) Throw("cannot create", tmp);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      ::close(fd);
      Throw("cannot write", tmp);
    }
    done += static_cast<std::size_t>(n);
  }
  if (::fsync(fd) != 0) {
    ::close(fd);
    Throw("cannot fsync", tmp);
  }
  if (::close(fd) != 0) Throw("cannot close", tmp);
  if (::rename(tmp.c_str(), path.c_str()) != 0) Throw("cannot rename onto", path);
  std::filesystem::path dir = path.parent_path();
  if (dir.empty()) dir = ".";
  FsyncPath(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
}

std::optional<std::string> ReadWholeFile(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return std::nullopt;
  std::ifstream in(path, std::ios::binary);
  if (!in) Throw("cannot read", path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace rebarcell::cell
