// Motion-capture exports (Vicon Nexus CSV) replayed by gaitopt-robot: ParseViconCsv never crashes, and
// what it accepts has finite, increasing time stamps.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "robot-agent/csv_mocap.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  gaitopt::Result<gaitopt::robot::MocapRecording> recording =
      gaitopt::robot::ParseViconCsv(std::string(reinterpret_cast<const char*>(data), size));
  if (!recording.ok()) return 0;
  for (std::size_t i = 0; i < recording->frames.size(); ++i) {
    const double stamp = recording->frames[i].stamp_unix_s;
    if (!std::isfinite(stamp) || (i > 0 && !(stamp > recording->frames[i - 1].stamp_unix_s))) {
      std::fprintf(stderr, "frame %zu has stamp %g after %g\n", i, stamp, i > 0 ? recording->frames[i - 1].stamp_unix_s : 0.0);
      std::abort();
    }
  }
  return 0;
}
