// MocapSource: motion capture of the robot's body. Implementations: the ROS 2 bridges' messages
// (MakeRos2MocapSource, ros2_backends.h) and CsvReplaySource (a recorded Vicon-style export, csv_mocap.h).
// Frames: world x, y on the floor, z up (right-handed), metres. Used from the control-loop thread only.
#pragma once

#include <string>
#include <vector>

#include "gait/status.h"
#include "robot-agent/motor_bus.h"

namespace gaitopt::robot {

struct Attitude {  // rad, ZYX (yaw about z, then pitch about y, then roll about x)
  double roll_rad = 0.0;
  double pitch_rad = 0.0;
  double yaw_rad = 0.0;
};

// One motion-capture frame of the body.
struct MocapSample {
  double stamp_unix_s = 0.0;  // when the frame was captured, Unix seconds
  bool valid = false;         // false when the body was not tracked in this frame (occluded)
  double x_m = 0.0, y_m = 0.0, z_m = 0.0;
  double qx = 0.0, qy = 0.0, qz = 0.0, qw = 1.0;  // orientation (need not be normalised)
};

// ZYX angles of a quaternion (normalised first). The identity for a zero quaternion.
Attitude AttitudeOf(double qx, double qy, double qz, double qw);
inline Attitude AttitudeOf(const MocapSample& sample) { return AttitudeOf(sample.qx, sample.qy, sample.qz, sample.qw); }

class MocapSource {
 public:
  virtual ~MocapSource() = default;
  // A trial begins at now_unix_s (a replay starts again from its first frame; live sources ignore it).
  virtual void Restart(double now_unix_s) = 0;
  // Frames captured up to now_unix_s that were not returned before, oldest first.
  virtual Result<std::vector<MocapSample>> Poll(double now_unix_s) = 0;
  virtual std::string Describe() const = 0;
  // The DDS link and the number of messages taken from it, with or without the configured body (a
  // replay has none: topic empty).
  virtual LinkStatus Link() const { return {}; }
  virtual long MessagesTaken() const { return 0; }
};

}  // namespace gaitopt::robot
