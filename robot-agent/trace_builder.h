// Trial traces from motion capture: the ground level and heading
// from the standing pose before the gait, then height above that ground and the planar track along
// that heading, resampled onto the study's uniform grid. Gaps (untracked frames, lost packets) up to
// max_gap_s are interpolated linearly; a longer gap fails the trial with where and how long it was.
// Pure functions; errors are values.
#pragma once

#include <vector>

#include "gait/status.h"
#include "gait/trace.h"
#include "robot-agent/mocap_source.h"

namespace gaitopt::robot {

// What the standing pose tells: where the ground is and which way is forward.
struct StandingReference {
  double ground_z_m = 0.0;  // mocap z of the ground under the robot
  double x_m = 0.0, y_m = 0.0;
  Attitude attitude;        // mean standing attitude (pitch/roll limits are taken from it)
  int frames = 0;
};

// Averages the valid frames with stamps in [from_unix_s, to_unix_s]; the ground is their mean height
// minus standing_height_m. Fails when no frame in the window was tracked.
Result<StandingReference> MeasureStanding(const std::vector<MocapSample>& frames, double from_unix_s,
                                          double to_unix_s, double standing_height_m);

struct TraceWindow {
  double start_unix_s = 0.0;  // trace time 0: the gait's start
  double duration_s = 0.0;
  double sample_rate_hz = 100.0;
  double max_gap_s = 0.1;
};

// Resamples the frames (any order; invalid ones are gaps) onto t_k = k / rate, k = 0 .. round(duration *
// rate) - 1. z is height above the standing ground; x, y are the track from the body's position at t = 0,
// x along the standing heading (forward), y to its left. A gap is the time between consecutive valid
// frames around a grid point, or from the window's edge to the first/last valid frame; one longer than
// max_gap_s fails with "motion capture gap of G s at t = T s (max_gap_s ...)".
Result<Trace> BuildTrace(std::vector<MocapSample> frames, const StandingReference& standing,
                         const TraceWindow& window);

// Where each grid time t_k = k / rate_hz (k = 0 .. samples - 1) falls among sample times (sorted, not
// empty): its value is (1 - weight) v[before] + weight v[after]; before the first or after the last sample
// it is that sample's. Fails with "<source> gap of G s at t = T s (<limit> L)" when two samples around a
// grid point, or the window's edge and the first or last sample, are further apart than max_gap_s.
struct GridBracket {
  std::size_t before = 0, after = 0;
  double weight = 0.0;
};
Result<std::vector<GridBracket>> BracketGrid(const std::vector<double>& times_s, long samples, double rate_hz,
                                             double max_gap_s, const char* source, const char* limit);

// The trace of a robot without motion capture (mocap.backend none): the same grid t_k, with no heights
// and no track.
Result<Trace> ClockOnlyTrace(const TraceWindow& window);

}  // namespace gaitopt::robot
