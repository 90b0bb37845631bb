#include "robot-agent/power_source.h"

#include <algorithm>
#include <cstdio>

namespace gaitopt::robot {

Result<double> BatteryEnergy(const std::vector<PowerSample>& readings, double begin_unix_s, double end_unix_s,
                             double max_gap_s) {
  char text[200];
  if (readings.size() < 2 || readings.front().stamp_unix_s > begin_unix_s || readings.back().stamp_unix_s < end_unix_s) {
    std::snprintf(text, sizeof text, "the battery readings (%zu) do not cover the gait's %.3f s", readings.size(),
                  end_unix_s - begin_unix_s);
    return Status::InvalidArgument(text);
  }
  double energy_j = 0.0;
  for (std::size_t k = 1; k < readings.size(); ++k) {
    const PowerSample& a = readings[k - 1];
    const PowerSample& b = readings[k];
    const double span = b.stamp_unix_s - a.stamp_unix_s;
    const double from = std::max(a.stamp_unix_s, begin_unix_s), to = std::min(b.stamp_unix_s, end_unix_s);
    if (span <= 0.0 || to <= from) continue;
    if (span > max_gap_s) {
      std::snprintf(text, sizeof text, "the battery readings have a %.3f s gap in the gait (at most %g s)", span,
                    max_gap_s);
      return Status::InvalidArgument(text);
    }
    const auto power_at = [&](double t) { return a.drawn_w() + (b.drawn_w() - a.drawn_w()) * (t - a.stamp_unix_s) / span; };
    energy_j += 0.5 * (power_at(from) + power_at(to)) * (to - from);
  }
  return energy_j;
}

}  // namespace gaitopt::robot
