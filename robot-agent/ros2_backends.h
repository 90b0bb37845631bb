// The ROS 2 back ends of the robot agent, over DDS without a ROS installation (idl/ros2_messages.h):
//  - Ros2ControlBus: position set-points as std_msgs/Float64MultiArray on <controller>/commands (a
//    ros2_control forward position controller, joints in the config's order) and feedback from
//    sensor_msgs/JointState on the joint-state topic (joint_state_broadcaster), matched by joint name.
//  - Ros2MocapSource: the body's frames from a motion-capture bridge, in one of five messages
//    (robot_config.h MocapBackend): PoseStamped (vrpn_mocap), TransformStamped (vicon_bridge), TFMessage
//    on /tf (one frame pair), Odometry (a pose estimate), RigidBodies (MOCAP4ROS2, one body by name).
//    Frames are stamped by the bridge (the DDS source time when the stamp is 0). The FramesFrom*
//    functions turn one message into frames, without DDS.
//  - the ros2-battery power source: sensor_msgs/BatteryState readings (voltage, current) of the battery.
//  - the ros2-imu source: sensor_msgs/Imu readings (orientation, specific force) of the on-board IMU.
// Constructors throw wire::DdsError when DDS refuses an entity; afterwards errors are values.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "idl/dds.h"
#include "idl/ros2_messages.h"
#include "robot-agent/imu_source.h"
#include "robot-agent/mocap_source.h"
#include "robot-agent/motor_bus.h"
#include "robot-agent/power_source.h"
#include "robot-agent/robot_config.h"

namespace gaitopt::robot {

class Ros2ControlBus : public MotorBus {
 public:
  // participant must outlive the bus.
  Ros2ControlBus(const wire::Participant& participant, const MotorConfig& config);
  Status Command(const LegAngles& angle_rad) override;
  Result<std::vector<JointSample>> Poll() override;
  std::string Describe() const override;
  LinkStatus CommandLink() const override;
  LinkStatus FeedbackLink() const override;
  JointFeedbackSeen FeedbackSeen() const override { return seen_; }

 private:
  MotorConfig config_;
  wire::ros2::Ros2Writer<wire::ros2::Float64MultiArray> commands_;
  wire::ros2::Ros2Reader<wire::ros2::JointState> joint_states_;
  bool warned_names_ = false;
  JointFeedbackSeen seen_;
};

// One message's frames of the body, as the config selects them (frame names compared without a leading
// '/'); source_timestamp_ns stamps a frame whose header stamp is 0. A frame is invalid (occluded) when its
// position or orientation is not finite, or (RigidBodies) when the message lacks the configured body.
// A message for other frames (TF, and TransformStamped or Odometry with frames configured) gives none.
std::vector<MocapSample> FramesFrom(const wire::ros2::PoseStamped& msg, const MocapConfig& config,
                                    std::int64_t source_timestamp_ns);
std::vector<MocapSample> FramesFrom(const wire::ros2::TransformStamped& msg, const MocapConfig& config,
                                    std::int64_t source_timestamp_ns);
std::vector<MocapSample> FramesFrom(const wire::ros2::TFMessage& msg, const MocapConfig& config,
                                    std::int64_t source_timestamp_ns);
std::vector<MocapSample> FramesFrom(const wire::ros2::Odometry& msg, const MocapConfig& config,
                                    std::int64_t source_timestamp_ns);
std::vector<MocapSample> FramesFrom(const wire::ros2::RigidBodies& msg, const MocapConfig& config,
                                    std::int64_t source_timestamp_ns);

// A battery reading from a BatteryState (stamped by its header, else the DDS source time); nullopt when its
// voltage or current is not finite (unmeasured).
std::optional<PowerSample> PowerSampleFrom(const wire::ros2::BatteryState& msg, std::int64_t source_timestamp_ns);

// The ros2-battery power source: sensor_msgs/BatteryState on config.topic. Throws wire::DdsError when DDS
// refuses the reader.
std::unique_ptr<PowerSource> MakeRos2PowerSource(const wire::Participant& participant, const EnergyConfig& config);

// An IMU reading from an Imu message (stamped by its header, else the DDS source time); nullopt when the
// driver provides no orientation or no acceleration (covariance element 0 is -1: a raw IMU driver without
// an attitude filter), a value is not finite or the orientation is a zero quaternion.
std::optional<ImuReading> ImuReadingFrom(const wire::ros2::Imu& msg, std::int64_t source_timestamp_ns);

// The ros2-imu source: sensor_msgs/Imu on config.topic. Its Describe() says how many messages it dropped
// for want of an orientation. Throws wire::DdsError when DDS refuses the reader.
std::unique_ptr<ImuSource> MakeRos2ImuSource(const wire::Participant& participant, const ImuConfig& config);

// The ROS 2 motion-capture source of config.backend (any but csv). Throws wire::DdsError when DDS
// refuses the reader.
std::unique_ptr<MocapSource> MakeRos2MocapSource(const wire::Participant& participant, const MocapConfig& config);

}  // namespace gaitopt::robot
