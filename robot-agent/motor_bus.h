// MotorBus: the robot's leg motors as the control loop sees them, in the Buehler clock's angle
// convention (robot_config.h); each back end maps that onto its joints. Implementations: Ros2ControlBus
// (ros2_backends.h). Used from the control-loop thread only.
#pragma once

#include <string>
#include <vector>

#include "gait/status.h"
#include "robot-agent/robot_config.h"

namespace gaitopt::robot {

// One feedback sample of all four joints, clock convention.
struct JointSample {
  double stamp_unix_s = 0.0;  // when the driver measured it (0 when it does not say)
  LegAngles position_rad{};
  LegAngles velocity_rad_s{};
  LegAngles effort_nm{};
  bool has_velocity = false;
  bool has_effort = false;
};

// What a back end can tell about one of its DDS links, for the health check (health_check.h).
struct LinkStatus {
  std::string topic;  // e.g. "rt/joint_states"; empty when the back end has no such link
  int matched = -1;   // peers matched on it (readers of a writer, writers of a reader); -1 unknown
};

// The joint-state messages a bus received, complete or not (a message lacking a configured joint gives
// no JointSample, so the health check needs this to say which names the driver does publish).
struct JointFeedbackSeen {
  long messages = 0;
  std::vector<std::string> last_names;  // the names of the latest message
};

class MotorBus {
 public:
  virtual ~MotorBus() = default;
  // Sends position set-points (clock angles, rad). Fails with the transport's reason.
  virtual Status Command(const LegAngles& angle_rad) = 0;
  // The feedback samples received since the last call, oldest first.
  virtual Result<std::vector<JointSample>> Poll() = 0;
  // For logs: e.g. "ros2-control rt/forward_position_controller/commands, rt/joint_states".
  virtual std::string Describe() const = 0;
  // The set-point and feedback links and what arrived on the latter (defaults: nothing known).
  virtual LinkStatus CommandLink() const { return {}; }
  virtual LinkStatus FeedbackLink() const { return {}; }
  virtual JointFeedbackSeen FeedbackSeen() const { return {}; }
};

}  // namespace gaitopt::robot
