// The drivers' health check (gaitopt-robot --check, and before the first trial): every configured topic is
// matched and arriving at its expected rate with fresh stamps, the joint states name the configured joints,
// the battery (energy.backend ros2-battery) and the IMU (imu.backend ros2-imu, with an orientation) report at
// their rates, and the DDS config's socket receive buffer
// fits under the kernel's net.core.rmem_max. Each check is
// reported by name; a robot agent whose check fails runs no trial.
//
//   HealthReport report = CheckDrivers(&motors, mocap.get(), battery.get(), imu.get(), config, program::StopRequested());
//   report.checks.insert(report.checks.begin(), CheckSocketBuffer(requested, rmem_max));
//   std::cout << report.Format();  if (!report.ok()) ...
//
// EvaluateDrivers and the socket-buffer functions are pure (unit-tested); CheckDrivers polls real back ends
// on the wall clock.
#pragma once

#include <atomic>
#include <optional>
#include <string>
#include <vector>

#include "gait/status.h"
#include "robot-agent/imu_source.h"
#include "robot-agent/mocap_source.h"
#include "robot-agent/motor_bus.h"
#include "robot-agent/power_source.h"
#include "robot-agent/robot_config.h"

namespace gaitopt::robot {

struct CheckResult {
  std::string name;  // e.g. "motors.joint_names"
  bool ok = false;
  std::string detail;
};

struct HealthReport {
  std::vector<CheckResult> checks;
  bool ok() const;
  // The names of the failed checks, comma-separated ("" when none failed).
  std::string Failures() const;
  // One line per check: "check <name> ok|FAILED: <detail>".
  std::string Format() const;
};

// What was seen of the drivers: links after discovery, and the samples of the measuring window.
struct DriverObservation {
  double window_s = 0.0;
  LinkStatus commands, joint_states, mocap;
  JointFeedbackSeen joints_seen;  // over discovery and the window
  long joint_samples = 0;         // complete joint states in the window
  std::vector<double> joint_ages_s;  // receipt - stamp of the stamped ones
  long mocap_messages = 0;        // messages taken over discovery and the window
  long mocap_frames = 0;          // frames of the configured body in the window
  long mocap_tracked = 0;         // ... of which valid (the body tracked)
  std::vector<double> mocap_ages_s;
  bool mocap_replay = false;      // csv: nothing to check
  bool battery_configured = false;  // energy.backend ros2-battery
  LinkStatus battery;
  long battery_messages = 0;      // over discovery and the window
  long battery_readings = 0;      // readings with a finite voltage and current in the window
  bool imu_configured = false;    // imu.backend ros2-imu
  LinkStatus imu;
  long imu_messages = 0;          // over discovery and the window
  long imu_readings = 0;          // readings with an orientation and a finite acceleration in the window
  long imu_gyro_readings = 0;     // of those, readings with an angular velocity
  std::vector<double> imu_ages_s;
};

// The checks of an observation against the config's joints, expected rates and config.check.
HealthReport EvaluateDrivers(const DriverObservation& observed, const RobotConfig& config);

// Observes the back ends (config.check.discovery_s at most for the first messages, then window_s) and
// evaluates. Stops early, with what it has, when stop is set.
// mocap: null for mocap.backend none; battery: the ros2-battery source, or null; imu: the ros2-imu source, or null.
HealthReport CheckDrivers(MotorBus* motors, MocapSource* mocap, PowerSource* battery, ImuSource* imu,
                          const RobotConfig& config, const std::atomic<bool>& stop);

// The socket receive buffer a Cyclone DDS config asks for, in bytes (SocketReceiveBufferSize's min, or its
// max when min is "default" or absent); nullopt when it sets none. dds_config is what CYCLONEDDS_URI
// holds: "file://<path>", a path, inline XML, or a comma-separated list of those (the last size wins).
// Sizes take Cyclone's units (B, KiB/kB, MiB/MB, GiB/GB, all powers of 1024).
Result<std::optional<long long>> RequestedReceiveBufferBytes(const std::string& dds_config);
// net.core.rmem_max, in bytes.
Result<long long> ReadRmemMax(const std::string& path = "/proc/sys/net/core/rmem_max");
// "dds.socket_buffer": fails when the request exceeds rmem_max (the kernel would cap it; Cyclone then
// refuses to start or runs with the smaller buffer, which drops fragments of large samples).
CheckResult CheckSocketBuffer(std::optional<long long> requested_bytes, long long rmem_max_bytes);

}  // namespace gaitopt::robot
