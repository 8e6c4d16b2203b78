#include "engine/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "engine/error.hpp"
#include "engine/fault_injection.hpp"

namespace epc {
namespace {

namespace fs = std::filesystem;

std::string reason(int err) { return std::strerror(err); }

// write(2) until done; false with errno set on failure.
bool write_all(int fd, const char* data, size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data += n;
    size -= size_t(n);
  }
  return true;
}

// Makes the folder entry of a rename durable.
int fsync_dir(const fs::path& dir) {
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) return errno;
  const int rc = ::fsync(fd) == 0 ? 0 : errno;
  ::close(fd);
  return rc;
}

}  // namespace

void write_file_atomically(const fs::path& file, const std::vector<std::span<const char>>& parts) {
  const std::string name = file.filename().string();
  fs::path tmp = file;
  tmp += ".tmp." + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) throw Error(file.string() + ": cannot create the temporary " + tmp.string() + ": " + reason(errno));
  auto fail = [&](const std::string& what, int err) {
    ::close(fd);
    ::unlink(tmp.c_str());
    throw Error(file.string() + ": " + what + ": " + reason(err));
  };
  size_t total = 0, done = 0;
  for (const auto& p : parts) total += p.size();
  bool halfway = false;
  for (const auto& p : parts) {
    if (!write_all(fd, p.data(), p.size())) fail("write failed", errno);
    done += p.size();
    if (!halfway && 2 * done >= total) {  // the fault points of the crash-safety tests
      halfway = true;
      if (fault::write_fails(name)) fail("write failed", ENOSPC);
      fault::kill_point("write:" + name);
    }
  }
  if (::fsync(fd) != 0) fail("fsync failed", errno);  // delayed allocation reports a full disk here
  if (::close(fd) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw Error(file.string() + ": close failed: " + reason(err));
  }
  if (::rename(tmp.c_str(), file.c_str()) != 0) {
    const int err = errno;
    ::unlink(tmp.c_str());
    throw Error(file.string() + ": cannot rename " + tmp.string() + " over it: " + reason(err));
  }
  if (const int err = fsync_dir(file.parent_path()))
    throw Error(file.string() + ": fsync of its folder failed: " + reason(err));
}

size_t remove_stale_temporaries(const fs::path& dir) {
  size_t removed = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    const size_t at = n.rfind(".tmp.");
    if (at == std::string::npos || at == 0 || at + 5 == n.size()) continue;
    if (n.find_first_not_of("0123456789", at + 5) != std::string::npos) continue;
    if (e.is_regular_file(ec) && fs::remove(e.path(), ec)) ++removed;
  }
  return removed;
}

}  // namespace epc
