#include "robot-agent/trace_builder.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace gaitopt::robot {
namespace {

std::string Format(const char* format, double a, double b, double c) {
  char text[200];
  std::snprintf(text, sizeof text, format, a, b, c);
  return text;
}

struct Point {
  double t_s, x_m, y_m, z_m;
};

}  // namespace

Attitude AttitudeOf(double qx, double qy, double qz, double qw) {
  const double norm = std::sqrt(qx * qx + qy * qy + qz * qz + qw * qw);
  if (!(norm > 0.0)) return {};
  const double x = qx / norm, y = qy / norm, z = qz / norm, w = qw / norm;
  Attitude a;
  a.roll_rad = std::atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y));
  a.pitch_rad = std::asin(std::clamp(2.0 * (w * y - z * x), -1.0, 1.0));
  a.yaw_rad = std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z));
  return a;
}

Result<StandingReference> MeasureStanding(const std::vector<MocapSample>& frames, double from_unix_s,
                                          double to_unix_s, double standing_height_m) {
  StandingReference ref;
  // Roll and yaw wrap at +-pi (a marker body mounted upside down reads roll near pi): their means are circular.
  double z_sum = 0.0, roll_sin = 0.0, roll_cos = 0.0, pitch_sum = 0.0, yaw_sin = 0.0, yaw_cos = 0.0;
  for (const MocapSample& frame : frames) {
    if (!frame.valid || frame.stamp_unix_s < from_unix_s || frame.stamp_unix_s > to_unix_s) continue;
    const Attitude attitude = AttitudeOf(frame);
    ref.x_m += frame.x_m;
    ref.y_m += frame.y_m;
    z_sum += frame.z_m;
    roll_sin += std::sin(attitude.roll_rad);
    roll_cos += std::cos(attitude.roll_rad);
    pitch_sum += attitude.pitch_rad;
    yaw_sin += std::sin(attitude.yaw_rad);
    yaw_cos += std::cos(attitude.yaw_rad);
    ++ref.frames;
  }
  if (ref.frames == 0)
    return Status::InvalidArgument(Format("motion capture did not track the body while it stood (%.3f s before the gait)",
                                to_unix_s - from_unix_s, 0, 0));
  ref.x_m /= ref.frames;
  ref.y_m /= ref.frames;
  ref.ground_z_m = z_sum / ref.frames - standing_height_m;
  ref.attitude = {std::atan2(roll_sin, roll_cos), pitch_sum / ref.frames, std::atan2(yaw_sin, yaw_cos)};
  return ref;
}

Result<std::vector<GridBracket>> BracketGrid(const std::vector<double>& times_s, long samples, double rate_hz,
                                             double max_gap_s, const char* source, const char* limit) {
  std::vector<GridBracket> grid;
  grid.reserve(static_cast<std::size_t>(std::max(samples, 0L)));
  const double last_t_s = static_cast<double>(samples - 1) / rate_hz;
  std::size_t next = 0;  // the first sample after the grid time
  for (long k = 0; k < samples; ++k) {
    const double t_s = static_cast<double>(k) / rate_hz;
    while (next < times_s.size() && times_s[next] <= t_s) ++next;
    // The bracket around t_s; an open edge counts from the window's edge.
    const bool has_before = next > 0, has_after = next < times_s.size();
    const double gap_from = has_before ? times_s[next - 1] : 0.0;
    const double gap_to = has_after ? times_s[next] : last_t_s;
    const bool exact = has_before && times_s[next - 1] == t_s;
    if (!exact && gap_to - gap_from > max_gap_s) {
      char text[200];
      std::snprintf(text, sizeof text, "%s gap of %.3f s at t = %.3f s (%s %.3g)", source, gap_to - gap_from, gap_from,
                    limit, max_gap_s);
      return Status::InvalidArgument(text);
    }
    GridBracket at;
    if (!has_before) {
      at.before = at.after = next;
    } else if (!has_after || exact || !(times_s[next] > times_s[next - 1])) {
      at.before = at.after = next - 1;
    } else {
      at.before = next - 1;
      at.after = next;
      at.weight = (t_s - times_s[next - 1]) / (times_s[next] - times_s[next - 1]);
    }
    grid.push_back(at);
  }
  return grid;
}

Result<Trace> ClockOnlyTrace(const TraceWindow& window) {
  const long samples = std::lround(window.duration_s * window.sample_rate_hz);
  if (!(window.sample_rate_hz > 0.0) || samples < 1) return Status::InvalidArgument("trace window holds no samples");
  Trace trace;
  trace.sample_rate_hz = window.sample_rate_hz;
  for (long k = 0; k < samples; ++k) trace.t_s.push_back(static_cast<double>(k) / window.sample_rate_hz);
  return trace;
}

Result<Trace> BuildTrace(std::vector<MocapSample> frames, const StandingReference& standing,
                         const TraceWindow& window) {
  const long samples = std::lround(window.duration_s * window.sample_rate_hz);
  if (!(window.sample_rate_hz > 0.0) || samples < 1) return Status::InvalidArgument("trace window holds no samples");
  std::vector<Point> points;
  for (const MocapSample& f : frames)
    if (f.valid && std::isfinite(f.x_m) && std::isfinite(f.y_m) && std::isfinite(f.z_m) && std::isfinite(f.stamp_unix_s))
      points.push_back({f.stamp_unix_s - window.start_unix_s, f.x_m, f.y_m, f.z_m});
  std::sort(points.begin(), points.end(), [](const Point& a, const Point& b) { return a.t_s < b.t_s; });
  const double last_t_s = static_cast<double>(samples - 1) / window.sample_rate_hz;
  if (points.empty() || points.back().t_s < 0.0 || points.front().t_s > last_t_s)
    return Status::InvalidArgument(Format("motion capture tracked the body at no time of the %.3g s gait", window.duration_s, 0, 0));

  std::vector<double> times;
  times.reserve(points.size());
  for (const Point& p : points) times.push_back(p.t_s);
  Result<std::vector<GridBracket>> grid =
      BracketGrid(times, samples, window.sample_rate_hz, window.max_gap_s, "motion capture", "max_gap_s");
  if (!grid.ok()) return grid.status();
  Trace trace;
  trace.sample_rate_hz = window.sample_rate_hz;
  const double c = std::cos(standing.attitude.yaw_rad), s = std::sin(standing.attitude.yaw_rad);
  for (long k = 0; k < samples; ++k) {
    const double t_s = static_cast<double>(k) / window.sample_rate_hz;
    const GridBracket& at = (*grid)[static_cast<std::size_t>(k)];
    const Point& a = points[at.before];
    const Point& b = points[at.after];
    const double w = at.weight;
    const double x = a.x_m + w * (b.x_m - a.x_m), y = a.y_m + w * (b.y_m - a.y_m), z = a.z_m + w * (b.z_m - a.z_m);
    const double dx = x - standing.x_m, dy = y - standing.y_m;
    trace.t_s.push_back(t_s);
    trace.z_m.push_back(z - standing.ground_z_m);
    trace.x_m.push_back(c * dx + s * dy);   // along the standing heading
    trace.y_m.push_back(-s * dx + c * dy);  // to its left
  }
  // The track starts where the body was at t = 0.
  const double x0 = trace.x_m.front(), y0 = trace.y_m.front();
  for (long k = 0; k < samples; ++k) {
    trace.x_m[k] -= x0;
    trace.y_m[k] -= y0;
  }
  return trace;
}

}  // namespace gaitopt::robot
