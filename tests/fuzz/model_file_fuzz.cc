// Model files (gaitopt-sim --model): ParseModelJson never crashes, and what it accepts is Valid and
// survives ModelToJson exactly.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "sim-agent/model_file.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  gaitopt::Result<gaitopt::sim::ModelParams> params =
      gaitopt::sim::ParseModelJson(std::string(reinterpret_cast<const char*>(data), size));
  if (!params.ok()) return 0;
  std::string why;
  const std::string written = gaitopt::sim::ModelToJson(*params);
  gaitopt::Result<gaitopt::sim::ModelParams> reread = gaitopt::sim::ParseModelJson(written);
  if (!params->Valid(&why) || !reread.ok() || gaitopt::sim::ModelToJson(*reread) != written) {
    std::fprintf(stderr, "an accepted model does not round-trip: %s %s\n", why.c_str(), reread.message().c_str());
    std::abort();
  }
  return 0;
}
