// The hardware emulator behind `gaitopt-sim emulate`: the planar QRHex model run in real
// time behind the ROS 2 topics a real robot's drivers serve, so that the robot agent is tested
// end to end without hardware:
//
//   IN   <controller>/commands   std_msgs/Float64MultiArray  one position per joint (rad), joint order below,
//                                                            as a ros2_control forward position controller
//   OUT  joint_states            sensor_msgs/JointState      name, position, velocity, effort of the 4 joints
//   OUT  vrpn_mocap/qrhex/pose   geometry_msgs/PoseStamped   the body pose motion capture would report
//   OUT  battery_state           sensor_msgs/BatteryState    the battery feeding the motors (model's power)
//   OUT  (imu_topic, off by "")  sensor_msgs/Imu             an on-board IMU's orientation, rate and
//                                                            specific force (sim-agent/imu_model.h noise)
//
// (all names configurable; on DDS they are "rt/" + the name, see idl/ros2_messages.h). The body pose goes
// out as the bridge of the lab's motion-capture system sends it (mocap_message): PoseStamped (vrpn_mocap);
// TransformStamped (vicon_bridge) from pose_frame_id to child_frame_id; a tf2_msgs/TFMessage of that
// transform and a fixed pose_frame_id -> "mocap_camera" one (what /tf carries, so a reader must pick its
// pair); nav_msgs/Odometry (child_frame_id, the twist of the body centre in the world frame, no
// covariance); mocap4r2_msgs/RigidBodies with a "table" body before the robot's rigid_body_name.
//
//   Result<std::unique_ptr<Emulator>> emulator = Emulator::Create(params, options, participant);
//   Result<EmulatorStats> stats = (*emulator)->Run(program::StopRequested());
//
// Timing: one thread sleeps to absolute deadlines (steady clock) of three schedules: the loop (take
// commands, bring the physics up to wall-clock time) and the joint-state and pose publications. Each
// message is sampled at its own deadline: the physics is advanced (whole model steps) to the deadline,
// the state read and stamped with that model instant on the wall clock (system clock at the start plus
// model time). A late wake-up thus delays the delivery, not the sample, and stamps lie on the
// publication grid, as frames of a hardware-triggered motion-capture system do. A schedule that falls
// more than one period behind skips the missed deadlines (counted as overruns), as a real driver would.
//
// Frames and conventions:
//  - Joints: joint_names[i] is model leg i (front-left, front-right, rear-left, rear-right), and the
//    command array and JointState list the joints in that order. On the wire a joint's position is
//    direction[i] * the model's angle (0 = leg straight down, positive = forward rotation), unwrapped
//    (multi-turn, as an absolute encoder reports it). Commands are absolute positions: a command that
//    jumps by 2*pi makes the leg turn a full revolution, as on a real position-controlled motor.
//  - Commands become the PD set-points of the model's motors (external mode) when the loop takes them;
//    velocity feed-forward is 0 or the finite difference of consecutive commands over their DDS source
//    timestamps. Until the first command, and after commands stop, the joints hold the last set-point
//    (with zero velocity once no command came for kCommandStaleS). A command with the wrong number of
//    values or a non-finite value is rejected and counted, as ros2_control rejects it.
//  - Pose: world frame x forward, y left, z up (right-handed), origin on the ground under the body centre
//    at the start; position = the body's geometric centre (x, pose_y_m, z); orientation = the pitch
//    rotation. Nose-up pitch turns the body's x axis towards +z, which about +y is a NEGATIVE rotation:
//    q = (0, -sin(pitch/2), 0, cos(pitch/2)).
//
// Errors are values: Create and Run return a Status reason. Not thread-safe: one thread creates and runs
// an emulator; the stop flag may be set from anywhere (a signal handler included).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "gait/buehler_clock.h"
#include "gait/status.h"
#include "idl/dds.h"
#include "idl/ros2_messages.h"
#include "sim-agent/imu_model.h"
#include "sim-agent/qrhex_model.h"

namespace gaitopt::sim {

enum class VelocityFeedForward { kZero, kFiniteDifference };

enum class MocapMessage { kPose, kTransform, kTf, kOdometry, kRigidBodies };
// "pose", "transform", "tf", "odometry", "rigid-bodies".
const char* MocapMessageName(MocapMessage message);

// After this long without a command the velocity feed-forward drops to 0 (the joints hold position).
inline constexpr double kCommandStaleS = 0.05;

struct EmulatorOptions {
  std::string controller = "forward_position_controller";  // commands on <controller>/commands
  std::array<std::string, kLegCount> joint_names = {"front_left_hip", "front_right_hip", "rear_left_hip",
                                                     "rear_right_hip"};
  std::array<double, kLegCount> joint_directions = {1.0, 1.0, 1.0, 1.0};  // each +1 or -1
  std::string joint_state_topic = "joint_states";
  std::string pose_topic = "vrpn_mocap/qrhex/pose";
  std::string pose_frame_id = "world";
  MocapMessage mocap_message = MocapMessage::kPose;
  std::string child_frame_id = "qrhex";   // transform, tf, odometry
  std::string rigid_body_name = "qrhex";  // rigid-bodies
  double joint_state_rate_hz = 200.0;  // [1, 2000]
  // The battery: the motors' electrical power P of the model (mean over each period) drawn from a pack of
  // open-circuit voltage battery_voltage_v behind battery_resistance_ohm: V = (V0 + sqrt(V0^2 - 4 R P)) / 2,
  // current -P / V (negative: discharging). Integrating -V * I over time gives the model's energy.
  std::string battery_topic = "battery_state";  // "" = no battery
  double battery_rate_hz = 50.0;                // [1, 1000]
  double battery_voltage_v = 16.8;              // [1, 100], a charged 4S LiPo
  double battery_resistance_ohm = 0.05;         // [0, 1]
  // The IMU: what an attitude filter on a consumer part would publish (imu/data of imu_filter_madgwick),
  // frame imu_frame_id at imu_mount from the body centre, axes the body's (x forward, z up when level). Its
  // acceleration is the change of its velocity over the last IMU period and its rate the change of the
  // pitch (the means over it, as an IMU's filters average); imu_noise on top, seeded by `seed`. The
  // covariances are the noise's per-sample variances on the diagonal.
  std::string imu_topic;               // "" = no IMU, e.g. "imu/data"
  std::string imu_frame_id = "imu_link";
  double imu_rate_hz = 500.0;          // [1, 2000]
  ImuMount imu_mount;                  // where the IMU sits, from the body centre (default: at it)
  ImuNoise imu_noise;
  double pose_rate_hz = 100.0;         // [1, 1000]
  double loop_rate_hz = 1000.0;        // commands taken and physics brought to wall-clock time, [50, 10000]
  double duration_s = 0.0;             // 0 = until the stop flag; else (0, 1e6]
  // Joint positions (wire convention, rad) the robot stands and settles at before real time starts.
  std::array<double, kLegCount> initial_angles_rad = {0.0, 0.0, 0.0, 0.0};
  VelocityFeedForward velocity_feedforward = VelocityFeedForward::kFiniteDifference;
  double pose_y_m = 0.0;      // lateral position of the planar robot in the world frame, [-100, 100]
  double pose_noise_m = 0.0;  // std dev of Gaussian noise added to the published position, [0, 0.05]
  // Added to the motion-capture stamps, as by a bridge on a computer whose clock is off, [-3600, 3600].
  double pose_stamp_offset_s = 0.0;
  // A host that stalls the emulator: every stall_every_s of the run, the loop sleeps stall_s on top of its
  // work (0 = never), so that it falls behind real time as on a loaded machine; for timing tests.
  double stall_every_s = 0.0;  // [0, 3600]
  double stall_s = 0.0;        // [0, 10]
  std::uint64_t seed = 1;     // of that noise
  // When set, the ground truth at each pose publication, CSV "t_s,x_m,z_m,pitch_rad": t_s the pose's
  // stamp in Unix seconds, x/z the body centre (noise-free), pitch nose-up positive.
  std::string record_path;

  // Ok when every field is in range and the topic names are valid ROS 2 names; otherwise the reason
  // names the field and the allowed range.
  Status Validate() const;
};

// What a run did, for the log and for tests.
struct EmulatorStats {
  double wall_s = 0.0;   // real time run
  double model_s = 0.0;  // model time reached (since the end of settling)
  std::int64_t joint_states_published = 0;
  std::int64_t poses_published = 0;
  std::int64_t imu_published = 0;
  std::int64_t commands_received = 0;
  std::int64_t commands_rejected = 0;  // wrong length or non-finite values
  std::int64_t write_failures = 0;     // dds_write errors (the run goes on)
  std::int64_t overruns = 0;           // deadlines skipped because a schedule fell a period behind
  // Lateness of the publication wake-ups after their deadlines (scheduling jitter), s.
  double mean_lateness_s = 0.0;
  double max_lateness_s = 0.0;
};

// The orientation of a body pitched nose-up by pitch_rad in the x-forward, y-left, z-up world frame.
wire::ros2::Quaternion QuaternionFromPitch(double pitch_rad);

class Emulator {
 public:
  // Validates options and params, stands the model up at the initial angles and lets it settle (as fast
  // as it computes), opens the record file and creates the topics, writer and reader on participant
  // (which must outlive the emulator). Fails with the reason; never throws.
  static Result<std::unique_ptr<Emulator>> Create(const ModelParams& params, const EmulatorOptions& options,
                                                  const wire::Participant& participant);
  ~Emulator();
  Emulator(const Emulator&) = delete;
  Emulator& operator=(const Emulator&) = delete;

  // Runs in real time until duration_s passes (if set) or stop becomes true. Fails if the model diverges
  // or the record file cannot be written; otherwise returns what it did. Call once.
  Result<EmulatorStats> Run(const std::atomic<bool>& stop);

  const EmulatorOptions& options() const { return options_; }
  // The DDS topic names in use ("rt/...").
  std::string command_dds_topic() const;
  std::string joint_state_dds_topic() const;
  std::string pose_dds_topic() const;

 private:
  struct Io;
  struct RunClock;  // the schedules and start instants of one Run (emulator.cc)
  Emulator(const ModelParams& params, const EmulatorOptions& options);
  Status AdvanceTo(double at_s, const RunClock& clock);  // physics to at_s of the run's clock
  Status ServePublications(double now_s, RunClock* clock, EmulatorStats* stats);
  void TakeCommands(double now_s, EmulatorStats* stats);
  // Warns, at most every few seconds, of deadlines skipped since the last warning.
  void WarnWhenBehind(double now_s, const EmulatorStats& stats, RunClock* clock) const;
  void PublishJointState(const wire::ros2::Time& stamp, EmulatorStats* stats);
  void PublishBattery(const wire::ros2::Time& stamp, EmulatorStats* stats);
  void PublishImu(const wire::ros2::Time& stamp, EmulatorStats* stats);
  Status PublishPose(const wire::ros2::Time& stamp, EmulatorStats* stats);

  EmulatorOptions options_;
  QrhexModel model_;
  std::unique_ptr<Io> io_;
  // The last accepted command, model convention, and its DDS source time (ns) and arrival (loop s).
  std::array<double, kLegCount> target_rad_{};
  std::array<double, kLegCount> target_velocity_radps_{};
  bool have_command_ = false;
  std::int64_t last_command_source_ns_ = 0;
  double last_command_arrival_s_ = 0.0;
};

}  // namespace gaitopt::sim
