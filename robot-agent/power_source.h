// PowerSource: the robot's battery as the robot agent sees it, for the electrical energy of a trial.
// Implementations: the ros2-battery back end (sensor_msgs/BatteryState, MakeRos2PowerSource in
// ros2_backends.h). BatteryEnergy integrates its readings over the gait. Used from the control-loop
// thread only.
#pragma once

#include <string>
#include <vector>

#include "gait/status.h"
#include "robot-agent/motor_bus.h"

namespace gaitopt::robot {

// One battery reading: terminal voltage and current (ROS's sign: negative while discharging).
struct PowerSample {
  double stamp_unix_s = 0.0;
  double voltage_v = 0.0;
  double current_a = 0.0;
  // Power drawn from the battery, W: -voltage * current (negative while it is charged, e.g. by a motor
  // braking).
  double drawn_w() const { return -voltage_v * current_a; }
};

class PowerSource {
 public:
  virtual ~PowerSource() = default;
  // Readings received since the last call with a finite voltage and current, oldest first (a driver
  // reports NaN for what it does not measure; such readings are dropped).
  virtual Result<std::vector<PowerSample>> Poll() = 0;
  virtual std::string Describe() const = 0;
  virtual LinkStatus Link() const { return {}; }
  virtual long MessagesTaken() const { return 0; }
};

// The energy drawn from the battery over [begin_unix_s, end_unix_s], J: the integral of drawn_w() with the
// trapezoid rule between readings, each reading's power interpolated linearly to the window's ends. Fails
// when the readings do not cover the window, or leave a gap longer than max_gap_s in it.
Result<double> BatteryEnergy(const std::vector<PowerSample>& readings, double begin_unix_s, double end_unix_s,
                             double max_gap_s);

}  // namespace gaitopt::robot
