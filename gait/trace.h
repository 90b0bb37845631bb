// Trial traces: what motion capture (or the simulator standing in for it) records during a trial, and
// the request/outcome pair that every Body speaks. Shared by the server (which scores traces) and the
// agents (which produce them).
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "gait/buehler_clock.h"

namespace gaitopt {

// Uniformly sampled body trajectory. All vectors have the same length; t_s starts at 0.
struct Trace {
  double sample_rate_hz = 0.0;
  std::vector<double> t_s;  // sample times, s
  std::vector<double> z_m;  // body height above the ground, m
  std::vector<double> x_m;  // planar track, forward, m
  std::vector<double> y_m;  // planar track, lateral, m
};

// One trial as an agent is asked to run it.
struct TrialRequest {
  std::uint64_t trial_id = 0;
  BuehlerGait gait;
  double duration_s = 0.0;
  double sample_rate_hz = 0.0;
  // The study's cost.settle_s: the speed is measured from this time of the gait to its end (where an
  // operator marks the floor, speed source "operator"). 0 from a server that does not send it.
  double settle_s = 0.0;
  // The study's cost.height_source: what the trial's heights must come from (kHeightSources). "mocap"
  // from a server that does not send it.
  std::string height_source = "mocap";
};

// An on-board IMU's reading of the body's vertical acceleration (gait/imu.h: world frame, gravity
// removed) at its own rate: what a trial without motion capture scores its harmonic score from.
struct ImuTrace {
  double sample_rate_hz = 0.0;
  std::vector<double> t_s;           // reading times, s, on the trace's clock
  std::vector<double> accel_z_mps2;  // vertical acceleration, m/s^2
};

// Where a trial's height spectrum came from: the trace's heights (motion capture, or the simulator's
// track) or an IMU's vertical acceleration. A study's cost.height_source names one; "" on the wire is an
// agent from before IMUs, which measures heights.
inline constexpr const char* kHeightSources[] = {"mocap", "imu"};
inline bool IsHeightSource(const std::string& name) { return name == "mocap" || name == "imu"; }

// Where a trial's speed (mu) came from: the planar track of motion capture ("mocap", or the simulator's
// track), of the robot's own pose estimate ("odometry", nav_msgs/Odometry), or the distance an operator
// measured between floor marks at the settle time and at the end of the gait ("operator",
// TrialOutcome::operator_distance_m; the speed is that over duration - settle_s). "" on the wire is an
// agent from before speed sources: mocap.
inline constexpr const char* kSpeedSources[] = {"mocap", "odometry", "operator"};
inline bool IsSpeedSource(const std::string& name) {
  return name == "mocap" || name == "odometry" || name == "operator";
}

enum class OutcomeKind { kCompleted, kFailed, kAborted };

// "completed" / "failed" / "aborted": the outcome's name on the wire, in outboxes and in messages.
inline const char* OutcomeKindName(OutcomeKind kind) {
  switch (kind) {
    case OutcomeKind::kCompleted: return "completed";
    case OutcomeKind::kFailed: return "failed";
    case OutcomeKind::kAborted: return "aborted";
  }
  return "unknown";
}

// What a Body returns for one trial.
struct TrialOutcome {
  OutcomeKind kind = OutcomeKind::kFailed;
  std::string reason;                 // why it failed or was aborted; empty when completed
  Trace trace;
  std::optional<double> energy_j;     // electrical/mechanical energy used, where measurable
  double mass_kg = 0.0;               // robot mass, for specific resistance
  // Control-loop timing jitter where the agent measures it (RMS lateness of the loop's wake-ups after
  // their absolute deadlines), s; 0 when not measured (simulation). Sent as TrialResult.timing_jitter_s.
  double timing_jitter_s = 0.0;
  // What energy_j measures: kEnergySources, "" when there is none.
  std::string energy_source;
  // The share of the gait's control ticks at which the newest feedback was older than the robot config's
  // trace.max_feedback_lag_s (drivers or an emulator behind real time: states late or missing), [0, 1];
  // nullopt when not measured (simulation). A study marks a trial above its trial.max_late_feedback_fraction.
  std::optional<double> late_feedback_fraction;
  // kHeightSources: "imu" when the heights are absent (trace.z_m empty) and imu holds the acceleration.
  std::string height_source = "mocap";
  ImuTrace imu;  // empty unless height_source is "imu"
  // kSpeedSources. For "operator", operator_distance_m is the distance between the marks, m.
  std::string speed_source = "mocap";
  std::optional<double> operator_distance_m;
};

// energy_j's sources: the battery's electrical energy (sensor_msgs/BatteryState), the joints' mechanical
// |tau * omega| (a robot without a battery reading), and the simulator's motor model (electrical).
inline constexpr const char* kEnergySources[] = {"battery", "joint-mechanical", "model-electrical"};
inline bool IsEnergySource(const std::string& name) {
  for (const char* source : kEnergySources)
    if (name == source) return true;
  return false;
}

// One trial's result as an agent reports it and the server judges it: whose trial, under which lease, of
// which study, and what came of it. The wire message (wire::TrialResultMsg) and the scheduler's input
// are this one struct.
struct TrialResult {
  std::string agent_id;
  std::uint64_t trial_id = 0;
  std::uint64_t lease_token = 0;
  std::string study;
  TrialOutcome outcome;
};

}  // namespace gaitopt
