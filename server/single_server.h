// One gaitopt-server per database file and per DDS domain. Two servers on one file would each abandon the
// other's trials; two on one domain (even with different files) would each answer the other's agents.
// So a server holds an exclusive lock on its database file while it runs, and announces itself on the
// gaitopt/server_presence topic; a second server finds either and refuses to start, naming the first.
#pragma once

#include <string>

#include "gait/host.h"
#include "gait/status.h"

namespace gaitopt::server {

// An exclusive advisory lock (flock) on `<db_path>.lock`, held until destroyed or the process ends (the
// kernel releases it when the process dies, so a killed server never leaves a stale lock). The file holds
// the holder's description, which a refused second server quotes.
class DatabaseLock {
 public:
  // Fails with FailedPrecondition naming the holder when another process holds the lock, or IOError when
  // the lock file cannot be created. ":memory:" databases need no lock.
  static Result<DatabaseLock> Acquire(const std::string& db_path, const std::string& holder);
  DatabaseLock(DatabaseLock&& other) noexcept : fd_(other.fd_) { other.fd_ = -1; }
  DatabaseLock& operator=(DatabaseLock&& other) noexcept;
  DatabaseLock(const DatabaseLock&) = delete;
  DatabaseLock& operator=(const DatabaseLock&) = delete;
  ~DatabaseLock();

 private:
  explicit DatabaseLock(int fd) : fd_(fd) {}
  int fd_ = -1;
};

}  // namespace gaitopt::server
