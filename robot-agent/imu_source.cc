#include "robot-agent/imu_source.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "robot-agent/trace_builder.h"

namespace gaitopt::robot {

Result<ImuTrace> BuildImuTrace(const std::vector<ImuReading>& readings, const ImuWindow& window) {
  const long samples = std::lround(window.duration_s * window.sample_rate_hz);
  if (!(window.sample_rate_hz > 0.0) || samples < 1) return Status::InvalidArgument("IMU window holds no samples");
  const Vector3& arm = window.lever_arm_m;
  const bool compensate = !arm.IsZero();
  std::vector<const ImuReading*> usable;
  usable.reserve(readings.size());
  std::size_t without_rate = 0;  // with a lever arm: readings dropped for want of an angular velocity
  for (const ImuReading& reading : readings) {
    if (!std::isfinite(reading.stamp_unix_s) || !VerticalAcceleration(reading.orientation, reading.specific_force).ok())
      continue;
    const Vector3& w = reading.angular_velocity;
    if (compensate && (!reading.has_angular_velocity || !std::isfinite(w.x) || !std::isfinite(w.y) || !std::isfinite(w.z))) {
      ++without_rate;
      continue;
    }
    usable.push_back(&reading);
  }
  if (compensate && usable.empty() && without_rate > 0)
    return Status::InvalidArgument("imu.lever_arm_m is set but none of the IMU's " + std::to_string(without_rate) +
                                   " reading(s) carries an angular velocity (angular_velocity_covariance[0] = -1, or "
                                   "not finite): the lever arm needs the gyroscope");
  std::sort(usable.begin(), usable.end(),
            [](const ImuReading* a, const ImuReading* b) { return a->stamp_unix_s < b->stamp_unix_s; });
  std::vector<Vector3> alpha;
  if (compensate) {
    std::vector<double> stamps;
    std::vector<Vector3> omega;
    for (const ImuReading* reading : usable) {
      stamps.push_back(reading->stamp_unix_s);
      omega.push_back(reading->angular_velocity);
    }
    alpha = AngularAccelerations(stamps, omega);
  }
  struct Point {
    double t_s, accel_z;
  };
  std::vector<Point> points;
  points.reserve(usable.size());
  for (std::size_t k = 0; k < usable.size(); ++k) {
    const ImuReading& reading = *usable[k];
    const Vector3 force = compensate ? SpecificForceAt(reading.specific_force, reading.angular_velocity, alpha[k], arm)
                                     : reading.specific_force;
    Result<double> accel_z = VerticalAcceleration(reading.orientation, force);
    if (accel_z.ok()) points.push_back({reading.stamp_unix_s - window.start_unix_s, *accel_z});
  }
  const double last_t_s = static_cast<double>(samples - 1) / window.sample_rate_hz;
  char text[200];
  if (points.empty() || points.back().t_s < 0.0 || points.front().t_s > last_t_s) {
    std::snprintf(text, sizeof text, "the IMU sent no reading during the %.3g s gait", window.duration_s);
    return Status::InvalidArgument(text);
  }
  std::vector<double> times;
  times.reserve(points.size());
  for (const Point& p : points) times.push_back(p.t_s);
  Result<std::vector<GridBracket>> grid =
      BracketGrid(times, samples, window.sample_rate_hz, window.max_gap_s, "IMU", "imu.max_gap_s");
  if (!grid.ok()) return grid.status();
  ImuTrace imu;
  imu.sample_rate_hz = window.sample_rate_hz;
  imu.t_s.reserve(static_cast<std::size_t>(samples));
  imu.accel_z_mps2.reserve(static_cast<std::size_t>(samples));
  for (long k = 0; k < samples; ++k) {
    const GridBracket& at = (*grid)[static_cast<std::size_t>(k)];
    const double a = points[at.before].accel_z, b = points[at.after].accel_z;
    imu.t_s.push_back(static_cast<double>(k) / window.sample_rate_hz);
    imu.accel_z_mps2.push_back(a + at.weight * (b - a));
  }
  return imu;
}

Result<Attitude> MeanAttitude(const std::vector<ImuReading>& readings, double from_unix_s, double to_unix_s) {
  // Roll and yaw wrap at +-pi (an IMU mounted upside down reads roll near pi): their means are circular.
  double roll_sin = 0.0, roll_cos = 0.0, pitch = 0.0, yaw_sin = 0.0, yaw_cos = 0.0;
  int count = 0;
  for (const ImuReading& reading : readings) {
    if (!(reading.stamp_unix_s >= from_unix_s && reading.stamp_unix_s <= to_unix_s)) continue;
    const Attitude attitude = AttitudeOf(reading);
    roll_sin += std::sin(attitude.roll_rad);
    roll_cos += std::cos(attitude.roll_rad);
    pitch += attitude.pitch_rad;
    yaw_sin += std::sin(attitude.yaw_rad);
    yaw_cos += std::cos(attitude.yaw_rad);
    ++count;
  }
  if (count == 0) {
    char text[120];
    std::snprintf(text, sizeof text, "the IMU sent no reading while the robot stood (%.3f s before the gait)",
                  to_unix_s - from_unix_s);
    return Status::InvalidArgument(text);
  }
  return Attitude{std::atan2(roll_sin, roll_cos), pitch / count, std::atan2(yaw_sin, yaw_cos)};
}

}  // namespace gaitopt::robot
