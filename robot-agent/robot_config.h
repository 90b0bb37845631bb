// The robot config file of gaitopt-robot (JSON; example deploy/robots/qrhex.json): which joints drive
// which legs and how their positions map onto the Buehler clock's angles, which motion-capture source
// tracks the body, the stand, and the safety limits. ParseRobotConfig checks every field and names the
// one that is wrong ("motors.joints[2].direction must be +1 or -1, got 0").
//
// Angle conventions: the clock's leg angle theta (0 = leg straight down, forward rotation positive,
// unwrapped) maps to the joint's position on the wire as  position = direction * theta + zero_offset_rad.
// Errors are values (Result); nothing here throws.
#pragma once

#include <array>
#include <string>

#include "gait/buehler_clock.h"
#include "gait/imu.h"
#include "gait/status.h"

namespace gaitopt::robot {

using LegAngles = std::array<double, kLegCount>;  // per leg, in the order of kLegNames, rad

struct JointConfig {
  std::string name;              // the joint's name in JointState and in the controller
  double direction = 1.0;        // +1 or -1
  double zero_offset_rad = 0.0;  // joint position when the leg points straight down
  double max_velocity_rad_s = 40.0;  // a gait or ramp needing more is refused before it moves
};

enum class MotorBackend { kRos2Control };
// ros2-pose: geometry_msgs/PoseStamped (vrpn_mocap); ros2-transform: geometry_msgs/TransformStamped
// (vicon_bridge); ros2-tf: tf2_msgs/TFMessage on /tf, the transform of one frame pair; ros2-odometry:
// nav_msgs/Odometry's pose; ros2-rigid-bodies: mocap4r2_msgs/RigidBodies (MOCAP4ROS2's Vicon, OptiTrack
// and Qualisys drivers), one body by name; csv: a recorded export; none: no pose of the body at all (needs
// imu.backend ros2-imu for the heights and trace.speed_source operator for the speed: the IMU's attitude
// then gives the pitch and roll limits, and nothing enforces safety.corridor).
enum class MocapBackend { kRos2Pose, kRos2Transform, kRos2Tf, kRos2Odometry, kRos2RigidBodies, kCsv, kNone };

struct MotorConfig {
  MotorBackend backend = MotorBackend::kRos2Control;
  std::string controller = "forward_position_controller";  // set-points on <controller>/commands
  std::string joint_state_topic = "joint_states";
  double joint_state_rate_hz = 100.0;  // what the driver publishes at (the health check's expectation)
  // joints[i] drives leg i (front-left, front-right, rear-left, rear-right) and is element i of the
  // command array, so the controller's joint list must be in this order.
  std::array<JointConfig, kLegCount> joints;
};

struct MocapConfig {
  MocapBackend backend = MocapBackend::kRos2Pose;
  // The ROS 2 topic; when the config names none, the back end's usual one (DefaultMocapTopic).
  std::string topic = "vrpn_mocap/qrhex/pose";
  bool reliable = false;  // ros2-*: reliable reader (matches reliable writers only) or best effort
  // The frames (tf2 names; a leading '/' is ignored). ros2-tf: both required, the transform whose
  // header.frame_id is `frame_id` and child_frame_id is `child_frame_id` (a direct one: chains are not
  // composed). ros2-transform and ros2-odometry: each, when set, must match, and other messages are ignored.
  std::string frame_id;
  std::string child_frame_id;
  std::string rigid_body;  // ros2-rigid-bodies (required): the rigid_body_name of the robot's body
  std::string csv_path;    // csv: a Vicon-style export, replayed in real time from each trial's start
  double rate_hz = 100.0;  // frames per second the bridge publishes (the health check's expectation)
};
// "vrpn_mocap/qrhex/pose", "vicon/qrhex/qrhex", "tf", "odom", "rigid_bodies"; "" for csv and none.
const char* DefaultMocapTopic(MocapBackend backend);

struct StandConfig {
  LegAngles angles_rad = {0.0, 0.0, 0.0, 0.0};  // clock angles of the stand
  double height_m = 0.145;  // body-centre height above the ground when standing (ground level from it)
  double ramp_s = 1.0;      // time of each ramp (to the stand, to the gait's start angles, back)
  double settle_s = 1.0;    // time standing still before the gait; the standing pose is measured here
};

struct CorridorConfig {  // the floor area the body centre must stay in, motion-capture frame, m
  double x_min_m = -1.0;
  double x_max_m = 10.0;
  double y_min_m = -1.0;
  double y_max_m = 1.0;
};

struct SafetyConfig {
  double max_pitch_rad = 0.7;  // from the standing attitude
  double max_roll_rad = 0.5;
  CorridorConfig corridor;
  double mocap_timeout_s = 0.2;   // no valid pose for this long: motion capture lost
  double joint_timeout_s = 0.1;   // no joint state for this long: motors lost
  double max_following_error_rad = 1.5;  // |set-point - position| above this ...
  double following_error_time_s = 0.25;  // ... for this long stops the trial
  double startup_timeout_s = 5.0;        // waiting for the first joint state and pose
  // The share of stall torque kept at a gait's peak leg speed: the server proposes only gaits whose clock
  // needs at most (1 - torque_margin) x the slowest joint's max_velocity_rad_s (LegSpeedLimit).
  double torque_margin = 0.1;
};

struct TraceConfig {
  double max_gap_s = 0.1;  // motion-capture gaps up to this are interpolated; longer ones fail the trial
  // Feedback is late at a control tick when the newest joint state is older than this (by its stamp): the
  // trial reports the late share of its gait's ticks (late_feedback_fraction), which the study judges
  // (drivers, or an emulator, behind real time: states delivered late or not at all).
  double max_feedback_lag_s = 0.02;
  // Where the trial's speed comes from: the motion-capture source's track (speed_source "mocap", or
  // "odometry" for mocap.backend ros2-odometry), or (operator) the distance the operator measures between
  // floor marks made when the agent says so, at the settle time and at the end of the gait. operator needs
  // operator mode (not --auto).
  bool operator_speed = false;  // JSON: "speed_source": "track" | "operator"
};

// Where a trial's energy comes from. mechanical: the joints' integral of sum |tau * omega| (needs effort and
// velocity in the joint states). ros2-battery: sensor_msgs/BatteryState on `topic`, -voltage * current
// integrated over the gait (falling back to mechanical, labelled so, when the readings do not cover it).
enum class EnergyBackend { kMechanical, kRos2Battery };
struct EnergyConfig {
  EnergyBackend backend = EnergyBackend::kMechanical;
  std::string topic = "battery_state";
  double rate_hz = 50.0;    // what the battery driver publishes at (the health check's expectation)
  double max_gap_s = 0.5;   // readings further apart than this in the gait fall back to mechanical
};
const char* EnergyBackendName(EnergyBackend backend);  // "mechanical", "ros2-battery"

// The on-board IMU. ros2-imu: sensor_msgs/Imu on `topic` with an orientation (an attitude filter's output,
// e.g. imu_filter_madgwick's imu/data); each trial then reports height_source "imu": the gait's vertical
// acceleration resampled at rate_hz instead of the motion-capture heights, for studies whose
// cost.height_source is imu. The motion-capture source (mocap, or ros2-odometry from the robot's own
// estimator) still gives the planar track, the standing pose and the safety limits.
enum class ImuBackend { kNone, kRos2Imu };
struct ImuConfig {
  ImuBackend backend = ImuBackend::kNone;
  std::string topic = "imu/data";
  bool reliable = false;    // reliable reader (matches reliable writers only) or best effort
  double rate_hz = 500.0;   // what the driver publishes at, and the trial's IMU sample rate, [50, 4000]
  double max_gap_s = 0.02;  // readings further apart than this in the gait fail the trial
  // From the IMU to the point whose height the study scores (the body centre motion capture tracks), in
  // the IMU's own frame, m. Non-zero: each reading's specific force is moved to that point with the IMU's
  // angular velocity and its rate of change (gait/imu.h SpecificForceAt), so the driver must publish the
  // angular velocity. Each component in [-2, 2] m.
  Vector3 lever_arm_m;
  bool HasLeverArm() const { return !lever_arm_m.IsZero(); }
};
const char* ImuBackendName(ImuBackend backend);  // "none", "ros2-imu"

// The health check of the drivers before the first trial and on demand (health_check.h).
struct CheckConfig {
  double discovery_s = 5.0;        // waiting for the drivers' topics to match and the first messages
  double window_s = 1.0;           // then measuring rates and stamps over this long
  double min_rate_fraction = 0.8;  // a topic below this fraction of its expected rate fails
  double max_stamp_age_s = 0.1;    // |receipt - stamp| above this fails (stale data or skewed clocks)
};

struct RobotConfig {
  std::string name = "robot";
  double mass_kg = 4.225;
  double control_rate_hz = 1000.0;
  int ros_domain_id = -1;  // DDS domain of the drivers' ROS 2 topics; -1 = the same as gaitopt's
  // The Cyclone config (URI) of the drivers' domain; empty = gaitopt's (--dds-config). Lets a robot agent
  // secured on gaitopt's domain talk to unsecured ROS 2 drivers on a domain of their own.
  std::string ros_dds_config;
  MotorConfig motors;
  MocapConfig mocap;
  StandConfig stand;
  SafetyConfig safety;
  TraceConfig trace;
  CheckConfig check;
  EnergyConfig energy;
  ImuConfig imu;
};

// What the robot agent announces to the server: the slowest joint's max_velocity_rad_s and the margin.
LegSpeedLimit LegSpeedLimitOf(const RobotConfig& config);

// Parses and validates a config document. Relative csv paths are taken relative to base_dir.
Result<RobotConfig> ParseRobotConfig(const std::string& json_text, const std::string& base_dir = ".");
// Reads and parses a config file; the error names the file.
Result<RobotConfig> LoadRobotConfig(const std::string& path);

const char* MotorBackendName(MotorBackend backend);  // "ros2-control"
const char* MocapBackendName(MocapBackend backend);  // "ros2-pose", ..., "csv", "none"

// Joint position (wire) from a clock angle and back.
inline double ToJointPosition(const JointConfig& joint, double angle_rad) {
  return joint.direction * angle_rad + joint.zero_offset_rad;
}
inline double ToLegAngle(const JointConfig& joint, double position_rad) {
  return (position_rad - joint.zero_offset_rad) / joint.direction;
}

}  // namespace gaitopt::robot
