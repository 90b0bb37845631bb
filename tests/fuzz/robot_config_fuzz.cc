// Robot configs (gaitopt-robot --config): ParseRobotConfig refuses what it cannot use, never crashes.
#include <cstdint>
#include <string>

#include "robot-agent/robot_config.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // A base folder that does not exist: files the config names are looked up, never found.
  (void)gaitopt::robot::ParseRobotConfig(std::string(reinterpret_cast<const char*>(data), size), "/nonexistent");
  return 0;
}
