#include "server/single_server.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

namespace gaitopt::server {

Result<DatabaseLock> DatabaseLock::Acquire(const std::string& db_path, const std::string& holder) {
  if (db_path == ":memory:" || db_path.empty()) return DatabaseLock(-1);
  const std::string path = db_path + ".lock";
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0)
    return Status::IOError("cannot open database " + db_path + ": cannot create its lock file " + path + ": " +
                           std::strerror(errno));
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    char text[512] = {};
    const ssize_t read = ::pread(fd, text, sizeof(text) - 1, 0);
    ::close(fd);
    if (error != EWOULDBLOCK)
      return Status::IOError("cannot lock " + path + ": " + std::strerror(error));
    const std::string other = read > 0 ? std::string(text, static_cast<std::size_t>(read)) : "another process";
    return Status::FailedPrecondition("database " + db_path + " is in use by " + other +
                                      "; one gaitopt-server per database file");
  }
  // Ours: say who holds it, for the next server that is refused.
  if (::ftruncate(fd, 0) == 0) {
    const ssize_t written = ::pwrite(fd, holder.data(), holder.size(), 0);
    (void)written;  // the description is a courtesy; the lock is what counts
  }
  return DatabaseLock(fd);
}

DatabaseLock& DatabaseLock::operator=(DatabaseLock&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = other.fd_;
    other.fd_ = -1;
  }
  return *this;
}

DatabaseLock::~DatabaseLock() {
  if (fd_ >= 0) ::close(fd_);  // closing the last descriptor releases the flock
}

}  // namespace gaitopt::server
