// ImuSource: the robot's on-board IMU, for trials scored without motion capture (a study's
// cost.height_source imu). Implementations: the ros2-imu back end (sensor_msgs/Imu from an attitude
// filter, MakeRos2ImuSource in ros2_backends.h). BuildImuTrace turns a gait's readings into the trial's
// ImuTrace: each reading's world-vertical acceleration with gravity removed (gait/imu.h
// VerticalAcceleration, from the reading's own orientation, so the IMU may be mounted in any attitude),
// resampled onto the uniform grid the server scores. Used from the control-loop thread only.
#pragma once

#include <string>
#include <vector>

#include "gait/imu.h"
#include "gait/status.h"
#include "gait/trace.h"
#include "robot-agent/mocap_source.h"
#include "robot-agent/motor_bus.h"

namespace gaitopt::robot {

// One IMU reading: the IMU frame's orientation in the z-up world frame, the specific force its
// accelerometer measures in its own frame (+g on z at rest and level) and, when the driver publishes it,
// the gyroscope's angular velocity in that frame, as sensor_msgs/Imu carries them.
struct ImuReading {
  double stamp_unix_s = 0.0;
  Quaternion orientation;
  Vector3 specific_force;
  bool has_angular_velocity = false;
  Vector3 angular_velocity;  // rad/s
};

class ImuSource {
 public:
  virtual ~ImuSource() = default;
  // Readings received since the last call that carry an orientation and an acceleration, oldest first.
  virtual Result<std::vector<ImuReading>> Poll() = 0;
  virtual std::string Describe() const = 0;
  virtual LinkStatus Link() const { return {}; }
  virtual long MessagesTaken() const { return 0; }
};

struct ImuWindow {
  double start_unix_s = 0.0;  // trace time 0: the gait's start
  double duration_s = 0.0;
  double sample_rate_hz = 500.0;
  double max_gap_s = 0.02;
  Vector3 lever_arm_m;  // ImuConfig::lever_arm_m; zero: the IMU's own acceleration
};

// The gait's vertical acceleration on t_k = k / rate, k = 0 .. round(duration * rate) - 1 (trace time),
// interpolated linearly between the readings (any order) around each grid point. With a lever arm, each
// reading's specific force is first moved to the body centre (SpecificForceAt, the angular acceleration
// from AngularAccelerations over the usable readings in time order). A reading whose values are not
// finite or whose orientation is not a rotation counts as missing. Fails with "IMU gap of G s at t = T s
// (imu.max_gap_s ...)" when readings around a grid point, or the window's edge and the first or last
// reading, are further apart than max_gap_s; with a lever arm a reading without a (finite) angular velocity
// is missing too, and when none has one the failure says so.
Result<ImuTrace> BuildImuTrace(const std::vector<ImuReading>& readings, const ImuWindow& window);

// The mean attitude of the readings stamped in [from_unix_s, to_unix_s] (the standing attitude of a robot
// without motion capture); fails when none is.
Result<Attitude> MeanAttitude(const std::vector<ImuReading>& readings, double from_unix_s, double to_unix_s);
inline Attitude AttitudeOf(const ImuReading& reading) {
  return AttitudeOf(reading.orientation.x, reading.orientation.y, reading.orientation.z, reading.orientation.w);
}

}  // namespace gaitopt::robot
