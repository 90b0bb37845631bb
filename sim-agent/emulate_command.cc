// `gaitopt-sim emulate`: the planar QRHex model in real time behind the ROS 2 topics of a real robot's
// drivers (see sim-agent/emulator.h for the topics, frames and timing).
#include <spdlog/spdlog.h>

#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "idl/dds.h"
#include "sim-agent/commands.h"
#include "sim-agent/emulator.h"
#include "sim-agent/model_file.h"

namespace gaitopt::sim {

namespace {

// What the command line fills in; lives as long as the command line (CLI11 keeps pointers into it).
struct EmulateConfig {
  EmulatorOptions options;
  std::vector<std::string> joint_names;
  std::vector<double> joint_directions;
  std::vector<double> initial_angles_rad;
  std::string velocity_feedforward = "finite-difference";
  std::string mocap_message = "pose";
  std::string model_path;               // empty: the compiled defaults (= deploy/models/qrhex.json)
  std::optional<double> physics_dt_s;   // set: overrides the model's dt_s
};

template <typename T>
std::vector<T> ToVector(const std::array<T, kLegCount>& values) {
  return std::vector<T>(values.begin(), values.end());
}

// Copies a 4-value list option into its array (CLI11 has checked the count).
template <typename T>
void ToArray(const std::vector<T>& values, std::array<T, kLegCount>* out) {
  for (int leg = 0; leg < kLegCount && leg < static_cast<int>(values.size()); ++leg) (*out)[leg] = values[leg];
}

void AddOptions(CLI::App* sub, EmulateConfig* config) {
  EmulatorOptions& o = config->options;
  sub->add_option("--controller", o.controller, "ros2_control controller whose <controller>/commands carry the joint positions")
      ->capture_default_str();
  sub->add_option("--joint-names", config->joint_names,
                  "the 4 joint names, in the order of the model's legs (front-left, front-right, rear-left, "
                  "rear-right) and of the command array")
      ->expected(kLegCount)->delimiter(',')->capture_default_str();
  sub->add_option("--joint-directions", config->joint_directions,
                  "per joint +1 or -1: its position on the wire is direction * the model's angle (forward positive)")
      ->expected(kLegCount)->delimiter(',')->capture_default_str();
  sub->add_option("--initial-angles", config->initial_angles_rad,
                  "joint positions (rad, wire convention) the robot stands at before the first command")
      ->expected(kLegCount)->delimiter(',')->capture_default_str();
  sub->add_option("--joint-state-topic", o.joint_state_topic, "sensor_msgs/JointState topic")->capture_default_str();
  sub->add_option("--pose-topic", o.pose_topic, "topic of the body's pose (motion capture), in the --mocap-message kind")
      ->capture_default_str();
  sub->add_option("--mocap-message", config->mocap_message,
                  "how the pose goes out: pose (geometry_msgs/PoseStamped, vrpn_mocap), transform "
                  "(geometry_msgs/TransformStamped, vicon_bridge), tf (tf2_msgs/TFMessage, as on /tf), odometry "
                  "(nav_msgs/Odometry) or rigid-bodies (mocap4r2_msgs/RigidBodies, MOCAP4ROS2)")
      ->check(CLI::IsMember({"pose", "transform", "tf", "odometry", "rigid-bodies"}))->capture_default_str();
  sub->add_option("--child-frame-id", o.child_frame_id, "the body's frame (transform, tf, odometry)")->capture_default_str();
  sub->add_option("--rigid-body-name", o.rigid_body_name, "the body's rigid_body_name (rigid-bodies)")
      ->capture_default_str();
  sub->add_option("--pose-frame-id", o.pose_frame_id, "frame_id of the published poses (the parent frame)")
      ->capture_default_str();
  sub->add_option("--battery-topic", o.battery_topic,
                  "sensor_msgs/BatteryState topic of the battery feeding the motors (\"\" = none)")
      ->capture_default_str();
  sub->add_option("--battery-rate-hz", o.battery_rate_hz, "BatteryState publication rate")
      ->check(CLI::Range(1.0, 1000.0))->capture_default_str();
  sub->add_option("--imu-topic", o.imu_topic,
                  "sensor_msgs/Imu topic of an on-board IMU with a consumer part's noise, e.g. imu/data (\"\" = none)")
      ->capture_default_str();
  sub->add_option("--imu-rate-hz", o.imu_rate_hz, "IMU publication rate")->check(CLI::Range(1.0, 2000.0))->capture_default_str();
  sub->add_option("--imu-frame-id", o.imu_frame_id, "frame_id of the IMU messages")->capture_default_str();
  sub->add_option_function<std::vector<double>>(
         "--imu-position",
         [&o](const std::vector<double>& at) { o.imu_mount = {at[0], at[1]}; },
         "where the IMU sits: X,Z m from the body centre, body frame (x forward, z up); default 0,0")
      ->expected(2)->delimiter(',')->check(CLI::Range(-0.5, 0.5));
  sub->add_flag_callback("--imu-noise-free", [&o] { o.imu_noise = ImuNoise{0, 0, 0, 0, 0, 0, 0, 0}; },
                         "publish the IMU's true readings (no noise, bias or attitude error)");
  sub->add_option("--joint-state-rate-hz", o.joint_state_rate_hz, "JointState publication rate")
      ->check(CLI::Range(1.0, 2000.0))->capture_default_str();
  sub->add_option("--pose-rate-hz", o.pose_rate_hz, "PoseStamped publication rate")
      ->check(CLI::Range(1.0, 1000.0))->capture_default_str();
  sub->add_option("--loop-rate-hz", o.loop_rate_hz, "rate at which commands are taken and the physics caught up")
      ->check(CLI::Range(50.0, 10000.0))->capture_default_str();
  sub->add_option("--model", config->model_path,
                  "model JSON file (sim-agent/model_file.h; default: deploy/models/qrhex.json's values)")
      ->check(CLI::ExistingFile);
  sub->add_option("--physics-dt-s", config->physics_dt_s, "the model's integration step (default: the model's dt_s)")
      ->check(CLI::Range(1e-5, 2e-3));
  sub->add_option("--velocity-feedforward", config->velocity_feedforward,
                  "velocity set-point of the joint PD: zero, or the finite difference of consecutive commands")
      ->check(CLI::IsMember({"zero", "finite-difference"}))->capture_default_str();
  sub->add_option("--duration-s", o.duration_s, "stop after this long (0 = until SIGINT/SIGTERM)")
      ->check(CLI::Range(0.0, 1e6))->capture_default_str();
  sub->add_option("--pose-y-m", o.pose_y_m, "lateral position of the planar robot in the world frame")
      ->check(CLI::Range(-100.0, 100.0))->capture_default_str();
  sub->add_option("--pose-noise-m", o.pose_noise_m, "std dev of Gaussian noise on the published position")
      ->check(CLI::Range(0.0, 0.05))->capture_default_str();
  sub->add_option("--pose-stamp-offset-s", o.pose_stamp_offset_s,
                  "added to the motion-capture stamps (a bridge whose computer's clock is off)")
      ->check(CLI::Range(-3600.0, 3600.0))->capture_default_str();
  sub->add_option("--stall-every-s", o.stall_every_s,
                  "stall the loop this often (0 = never), as a loaded host would: for timing tests")
      ->check(CLI::Range(0.0, 3600.0))->capture_default_str();
  sub->add_option("--stall-s", o.stall_s, "how long each stall lasts")->check(CLI::Range(0.0, 10.0))->capture_default_str();
  sub->add_option("--seed", o.seed, "seed of the pose noise")->capture_default_str();
  sub->add_option("--record", o.record_path,
                  "write the ground truth at each pose publication to this CSV (t_s,x_m,z_m,pitch_rad; t_s = the "
                  "pose's stamp, Unix seconds)");
}

int RunEmulate(EmulateConfig& config, const program::ProgramOptions& program) {
  EmulatorOptions options = config.options;
  ToArray(config.joint_names, &options.joint_names);
  ToArray(config.joint_directions, &options.joint_directions);
  ToArray(config.initial_angles_rad, &options.initial_angles_rad);
  for (MocapMessage message : {MocapMessage::kPose, MocapMessage::kTransform, MocapMessage::kTf,
                               MocapMessage::kOdometry, MocapMessage::kRigidBodies})
    if (config.mocap_message == MocapMessageName(message)) options.mocap_message = message;
  options.velocity_feedforward = config.velocity_feedforward == "zero" ? VelocityFeedForward::kZero
                                                                        : VelocityFeedForward::kFiniteDifference;
  ModelParams params;
  if (!config.model_path.empty()) {
    Result<ModelParams> loaded = LoadModelFile(config.model_path);
    if (!loaded.ok()) {
      std::cerr << "gaitopt-sim emulate: " << loaded.message() << "\n";
      return 1;
    }
    params = *loaded;
  }
  if (config.physics_dt_s) params.dt_s = *config.physics_dt_s;
  if (std::string why; !params.Valid(&why)) {
    std::cerr << "gaitopt-sim emulate: model parameters: " << why << "\n";
    return 1;
  }
  program::InstallStopSignals();
  try {
    wire::Participant participant(program.domain_id, program.dds_config);
    Result<std::unique_ptr<Emulator>> emulator = Emulator::Create(params, options, participant);
    if (!emulator.ok()) {
      std::cerr << "gaitopt-sim emulate: " << emulator.message() << "\n";
      return 1;
    }
    spdlog::info("emulating QRHex on domain {}: commands in on {}, joint states out on {} at {} Hz, poses out on {} "
                 "at {} Hz{}",
                 program.domain_id, (*emulator)->command_dds_topic(), (*emulator)->joint_state_dds_topic(),
                 options.joint_state_rate_hz, (*emulator)->pose_dds_topic(), options.pose_rate_hz,
                 options.record_path.empty() ? "" : "; ground truth to " + options.record_path);
    Result<EmulatorStats> stats = (*emulator)->Run(program::StopRequested());
    if (!stats.ok()) {
      std::cerr << "gaitopt-sim emulate: " << stats.message() << "\n";
      return 1;
    }
    spdlog::info("emulated {:.1f} s: {} joint states, {} poses, {} commands ({} rejected), {} write failures, "
                 "{} overruns, wake-up lateness mean {:.3f} ms, max {:.3f} ms",
                 stats->wall_s, stats->joint_states_published, stats->poses_published, stats->commands_received,
                 stats->commands_rejected, stats->write_failures, stats->overruns, 1e3 * stats->mean_lateness_s,
                 1e3 * stats->max_lateness_s);
    return 0;
  } catch (const wire::DdsError& error) {
    std::cerr << "gaitopt-sim emulate: " << error.what() << "\n";
    return 1;
  }
}

}  // namespace

Subcommand AddEmulateCommand(CLI::App& app, const program::ProgramOptions& program) {
  auto config = std::make_shared<EmulateConfig>();
  config->joint_names = ToVector(config->options.joint_names);
  config->joint_directions = ToVector(config->options.joint_directions);
  config->initial_angles_rad = ToVector(config->options.initial_angles_rad);
  CLI::App* sub = app.add_subcommand(
      "emulate", "run the QRHex model in real time behind the ROS 2 topics of a real robot's drivers "
                 "(joint commands in, joint states and the motion-capture pose out)");
  AddOptions(sub, config.get());
  return {sub, [config, &program] { return RunEmulate(*config, program); }};
}

}  // namespace gaitopt::sim
