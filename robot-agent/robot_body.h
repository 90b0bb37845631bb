// RobotBody: a trial on the physical robot. The control loop runs at the
// config's control_rate_hz with absolute-deadline sleeps and follows a TrialPlan (stand, settle, ramp to
// the clock's start angles, gait, back to the stand), sending set-points to a MotorBus and recording a
// MocapSource. Every tick it checks the safety limits; a stop (or SIGINT through the stop flag) ramps
// the legs from where they are to the nearest stand and reports the trial failed (safety) or aborted
// (interrupted) with the reason. A completed trial's trace is built from the frames captured during the
// gait (trace_builder.h), and its loop jitter (RMS wake-up lateness), its energy with its source
// (battery or joint-mechanical) and the share of its ticks with stale feedback go with the result. In a
// study scored from an IMU (request.height_source "imu") the trial's heights are left out and its IMU's
// vertical acceleration over the gait goes instead (imu_source.h); the planar track still comes from the
// MocapSource.
// Without one (mocap.backend none) the IMU's attitude stands in for the pose in the safety limits and the
// standing attitude, and the trace holds the trial's clock only: the operator measures the speed.
#pragma once

#include <atomic>

#include "agent/body.h"
#include "robot-agent/imu_source.h"
#include "robot-agent/mocap_source.h"
#include "robot-agent/motor_bus.h"
#include "robot-agent/power_source.h"
#include "robot-agent/robot_config.h"

namespace gaitopt::robot {

class RobotBody : public agent::Body {
 public:
  // motors, mocap, battery and imu must outlive the body. mocap null: mocap.backend none (imu required). battery null: the energy is the joints' mechanical
  // energy; otherwise the battery's over the gait ("battery"), or mechanical when its readings fail. imu
  // null: the heights come from motion capture.
  RobotBody(const RobotConfig& config, MotorBus* motors, MocapSource* mocap, PowerSource* battery = nullptr,
            ImuSource* imu = nullptr)
      : config_(config), motors_(motors), mocap_(mocap), battery_(battery), imu_(imu) {}
  TrialOutcome RunTrial(const TrialRequest& request, const std::atomic<bool>& stop) override;
  // An IMU study needs the IMU; a motion-capture study needs motion capture (a robot with both runs both).
  Status CanRun(const TrialRequest& request) const override;

 private:
  RobotConfig config_;
  MotorBus* motors_;
  MocapSource* mocap_;
  PowerSource* battery_;
  ImuSource* imu_;
};

}  // namespace gaitopt::robot
