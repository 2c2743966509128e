#include "hsd/model/atomic_file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace hsd {
namespace {

[[noreturn]] void Fail(const std::string& path, const std::string& what,
                       int err) {
  throw std::runtime_error("cannot write '" + path + "': " + what + ": " +
                           std::strerror(err));
}

}  // namespace

void WriteFileAtomically(const std::string& path, std::string_view content) {
  namespace fs = std::filesystem;
  const fs::path target(path);
  if (target.filename().empty()) Fail(path, "not a file name", EISDIR);
  std::error_code ec;
  if (fs::is_directory(target, ec)) Fail(path, "is a folder", EISDIR);
  const fs::path dir =
      target.has_parent_path() ? target.parent_path() : fs::path(".");
  // Built by appending: GCC 12 warns falsely (-Wrestrict) on "." + string.
  std::string name(".");
  name += target.filename().string();
  name += ".tmp.XXXXXX";
  std::string tmpl = (dir / name).string();
  const int fd = mkstemp(tmpl.data());
  if (fd < 0) Fail(path, "cannot create a temporary file in its folder", errno);
  const char* data = content.data();
  std::size_t left = content.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, data, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      ::close(fd);
      ::unlink(tmpl.c_str());
      Fail(path, "write failed", err);
    }
    data += n;
    left -= static_cast<std::size_t>(n);
  }
  // mkstemp makes the file 0600; outputs are ordinary user files.
  ::fchmod(fd, 0644);
  if (::fsync(fd) != 0 || ::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmpl.c_str());
    Fail(path, "flush failed", err);
  }
  if (std::rename(tmpl.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmpl.c_str());
    Fail(path, "rename failed", err);
  }
}

}  // namespace hsd
