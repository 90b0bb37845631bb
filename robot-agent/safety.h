// Safety stops of a trial: the checks the control loop runs every tick. Each
// check returns the reason to stop ("pitch 0.82 rad from standing exceeds safety.max_pitch_rad 0.7"), or
// nothing. What a stop does (a ramp to the stand, the trial reported failed) is the control loop's job;
// this class only decides. Not thread-safe; used from the control-loop thread.
#pragma once

#include <optional>
#include <string>

#include "robot-agent/mocap_source.h"
#include "robot-agent/robot_config.h"

namespace gaitopt::robot {

class SafetyMonitor {
 public:
  explicit SafetyMonitor(const SafetyConfig& limits) : limits_(limits) {}

  // Attitude limits apply from here on, relative to the standing attitude.
  void SetStandingAttitude(const Attitude& standing) { standing_ = standing; }

  // A tracked frame: inside the corridor, and (once the standing attitude is set) pitch and roll within
  // their limits. Untracked frames are not judged here (see CheckMocapFresh).
  std::optional<std::string> CheckPose(const MocapSample& frame) const;
  // Pitch and roll within their limits of the standing attitude (none before it is set): a pose without a
  // position, the IMU's attitude on a robot without motion capture (mocap.backend none).
  std::optional<std::string> CheckAttitude(const Attitude& attitude) const;
  // now_s and last_valid_s on one clock (the loop's); last_valid_s < 0 when no tracked frame came yet.
  std::optional<std::string> CheckMocapFresh(double now_s, double last_valid_s) const;
  // The same for the IMU's readings where it stands in for motion capture, with the same timeout.
  std::optional<std::string> CheckImuFresh(double now_s, double last_reading_s) const;
  std::optional<std::string> CheckJointsFresh(double now_s, double last_joint_s) const;
  // The commanded against the measured joint angles; stops when some leg stays further off than
  // max_following_error_rad for following_error_time_s.
  std::optional<std::string> CheckFollowing(double now_s, const LegAngles& commanded_rad, const LegAngles& measured_rad);

 private:
  SafetyConfig limits_;
  std::optional<Attitude> standing_;
  std::array<double, kLegCount> over_since_s_ = {-1.0, -1.0, -1.0, -1.0};  // < 0: within the limit
};

// The wrapped difference a - b in (-pi, pi].
double WrapAngle(double angle_rad);

}  // namespace gaitopt::robot
