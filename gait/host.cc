#include "gait/host.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>

namespace gaitopt {

std::string HostName() {
  char host[256] = {};
  if (::gethostname(host, sizeof(host) - 1) != 0 || host[0] == '\0') return "unknown";
  return host;
}

bool ProcessGoneFromThisHost(const std::string& host, std::int32_t pid) {
  return pid > 0 && host == HostName() && ::kill(pid, 0) != 0 && errno == ESRCH;
}

}  // namespace gaitopt
