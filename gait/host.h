// This machine and its processes, as the programs name them to each other: a server or agent announces
// its host and pid, and one that finds the same id announced by a process of this host that no longer
// exists (killed before its DDS liveliness ran out) knows it is that process restarted.
#pragma once

#include <cstdint>
#include <string>

namespace gaitopt {

// gethostname(), or "unknown".
std::string HostName();

// True when host is this machine and no process pid exists on it.
bool ProcessGoneFromThisHost(const std::string& host, std::int32_t pid);

}  // namespace gaitopt
