#include "sim-agent/emulator.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <memory>
#include <random>
#include <set>
#include <thread>
#include <vector>

namespace gaitopt::sim {

namespace ros2 = wire::ros2;
using SteadyClock = std::chrono::steady_clock;

namespace {

// Below this spacing of two commands' source stamps their finite difference is noise, not a velocity.
constexpr double kMinCommandSpacingS = 1e-4;

Status CheckRange(double value, double lower, double upper, const std::string& field) {
  if (!std::isfinite(value) || value < lower || value > upper)
    return Status::InvalidArgument(field + " = " + std::to_string(value) + " is outside [" + std::to_string(lower) + ", " +
                         std::to_string(upper) + "]");
  return Status::Ok();
}

Status CheckTopic(const std::string& ros_topic, const std::string& field) {
  Result<std::string> name = ros2::DdsTopicName(ros_topic);
  return name.ok() ? Status::Ok() : Status::InvalidArgument(field + ": " + name.message());
}

// One periodic deadline stream (loop, joint states, poses) on the emulator's clock, seconds since start.
// Deadlines are k * period_s for whole k, so they do not drift.
struct Schedule {
  double period_s;
  std::int64_t index = 0;
  double next_s() const { return static_cast<double>(index) * period_s; }
  bool Due(double now_s) const { return now_s >= next_s(); }
  // Moves past the deadline just served. If the one after it has also passed by a whole period, jumps
  // to the latest passed deadline and counts the skipped ones.
  void Served(double now_s, std::int64_t* overruns) {
    ++index;
    if (now_s - next_s() >= period_s) {
      const auto latest = static_cast<std::int64_t>(std::floor(now_s / period_s));
      *overruns += latest - index;
      index = latest;
    }
  }
};

std::chrono::nanoseconds ToNanoseconds(double seconds) {
  return std::chrono::nanoseconds(std::llround(seconds * 1e9));
}

}  // namespace

Status EmulatorOptions::Validate() const {
  if (controller.empty()) return Status::InvalidArgument("controller: the name is empty");
  if (Status s = CheckTopic(controller + "/commands", "controller"); !s.ok()) return s;
  if (Status s = CheckTopic(joint_state_topic, "joint_state_topic"); !s.ok()) return s;
  if (Status s = CheckTopic(pose_topic, "pose_topic"); !s.ok()) return s;
  if (child_frame_id.empty()) return Status::InvalidArgument("child_frame_id: the name is empty");
  if (rigid_body_name.empty()) return Status::InvalidArgument("rigid_body_name: the name is empty");
  std::set<std::string> names;
  for (int leg = 0; leg < kLegCount; ++leg) {
    const std::string& name = joint_names[leg];
    if (name.empty()) return Status::InvalidArgument("joint_names: the name of joint " + std::to_string(leg) + " is empty");
    if (!names.insert(name).second) return Status::InvalidArgument("joint_names: \"" + name + "\" appears twice");
    if (joint_directions[leg] != 1.0 && joint_directions[leg] != -1.0)
      return Status::InvalidArgument("joint_directions: " + std::to_string(joint_directions[leg]) + " for " + name +
                           " must be +1 or -1");
    if (Status s = CheckRange(initial_angles_rad[leg], -100.0, 100.0, "initial_angles_rad of " + name); !s.ok())
      return s;
  }
  if (Status s = CheckRange(joint_state_rate_hz, 1.0, 2000.0, "joint_state_rate_hz"); !s.ok()) return s;
  if (!battery_topic.empty())
    if (Status s = CheckTopic(battery_topic, "battery_topic"); !s.ok()) return s;
  if (Status s = CheckRange(battery_rate_hz, 1.0, 1000.0, "battery_rate_hz"); !s.ok()) return s;
  if (Status s = CheckRange(battery_voltage_v, 1.0, 100.0, "battery_voltage_v"); !s.ok()) return s;
  if (Status s = CheckRange(battery_resistance_ohm, 0.0, 1.0, "battery_resistance_ohm"); !s.ok()) return s;
  if (Status s = CheckRange(pose_rate_hz, 1.0, 1000.0, "pose_rate_hz"); !s.ok()) return s;
  if (!imu_topic.empty()) {
    if (Status s = CheckTopic(imu_topic, "imu_topic"); !s.ok()) return s;
    if (imu_frame_id.empty()) return Status::InvalidArgument("imu_frame_id must not be empty");
  }
  if (Status s = CheckRange(imu_rate_hz, 1.0, 2000.0, "imu_rate_hz"); !s.ok()) return s;
  if (std::string why; !imu_noise.Valid(&why)) return Status::InvalidArgument("imu_noise: " + why);
  if (Status s = CheckRange(loop_rate_hz, 50.0, 10000.0, "loop_rate_hz"); !s.ok()) return s;
  if (duration_s != 0.0) {
    if (Status s = CheckRange(duration_s, 1e-3, 1e6, "duration_s (0 = until stopped)"); !s.ok()) return s;
  }
  if (Status s = CheckRange(pose_y_m, -100.0, 100.0, "pose_y_m"); !s.ok()) return s;
  if (Status s = CheckRange(pose_noise_m, 0.0, 0.05, "pose_noise_m"); !s.ok()) return s;
  if (Status s = CheckRange(pose_stamp_offset_s, -3600.0, 3600.0, "pose_stamp_offset_s"); !s.ok()) return s;
  if (Status s = CheckRange(stall_every_s, 0.0, 3600.0, "stall_every_s"); !s.ok()) return s;
  if (Status s = CheckRange(stall_s, 0.0, 10.0, "stall_s"); !s.ok()) return s;
  return Status::Ok();
}

const char* MocapMessageName(MocapMessage message) {
  switch (message) {
    case MocapMessage::kPose: return "pose";
    case MocapMessage::kTransform: return "transform";
    case MocapMessage::kTf: return "tf";
    case MocapMessage::kOdometry: return "odometry";
    case MocapMessage::kRigidBodies: return "rigid-bodies";
  }
  return "pose";
}

ros2::Quaternion QuaternionFromPitch(double pitch_rad) {
  // Rotation by -pitch about +y: nose-up pitch lifts the body's x axis towards +z (see the header).
  return {0.0, -std::sin(0.5 * pitch_rad), 0.0, std::cos(0.5 * pitch_rad)};
}

// The DDS side, the record file and the reused messages. Every topic uses ROS 2's default QoS
// (reliable, keep-last 10), as ros2_control's controllers and joint_state_broadcaster do: a reliable
// writer serves readers of any reliability, and the command reader, like the real controller's, only
// matches reliable publishers, so a robot agent that passes against the emulator matches the robot.
struct Emulator::Io {
  Io(const wire::Participant& participant, const EmulatorOptions& options)
      : commands(participant, options.controller + "/commands"),
        joint_states(participant, options.joint_state_topic),
        rng(options.seed) {
    if (!options.battery_topic.empty())
      battery = std::make_unique<ros2::Ros2Writer<ros2::BatteryState>>(participant, options.battery_topic);
    if (!options.imu_topic.empty()) {
      imu = std::make_unique<ros2::Ros2Writer<ros2::Imu>>(participant, options.imu_topic);
      // Its own seed stream, so the pose noise of a seed does not depend on whether an IMU is on.
      imu_sensor = std::make_unique<ImuSensor>(options.imu_noise, options.imu_rate_hz, options.seed ^ 0x1a2b3c4d5e6f7081ULL);
    }
    const std::string& topic = options.pose_topic;
    switch (options.mocap_message) {
      case MocapMessage::kPose: poses = std::make_unique<ros2::Ros2Writer<ros2::PoseStamped>>(participant, topic); break;
      case MocapMessage::kTransform:
        transforms = std::make_unique<ros2::Ros2Writer<ros2::TransformStamped>>(participant, topic);
        break;
      case MocapMessage::kTf: tf = std::make_unique<ros2::Ros2Writer<ros2::TFMessage>>(participant, topic); break;
      case MocapMessage::kOdometry: odometry = std::make_unique<ros2::Ros2Writer<ros2::Odometry>>(participant, topic); break;
      case MocapMessage::kRigidBodies:
        rigid_bodies = std::make_unique<ros2::Ros2Writer<ros2::RigidBodies>>(participant, topic);
        break;
    }
  }
  // Writes the body pose as the configured message.
  Status WritePose(const EmulatorOptions& options, const ros2::Header& header, const ros2::Pose& pose,
                   const ros2::Vector3& velocity, std::uint32_t frame_number);
  std::string pose_dds_topic() const {
    if (poses) return poses->dds_topic();
    if (transforms) return transforms->dds_topic();
    if (tf) return tf->dds_topic();
    if (odometry) return odometry->dds_topic();
    return rigid_bodies->dds_topic();
  }

  ros2::Ros2Reader<ros2::Float64MultiArray> commands;
  ros2::Ros2Writer<ros2::JointState> joint_states;
  // The one writer of options.mocap_message.
  std::unique_ptr<ros2::Ros2Writer<ros2::PoseStamped>> poses;
  std::unique_ptr<ros2::Ros2Writer<ros2::TransformStamped>> transforms;
  std::unique_ptr<ros2::Ros2Writer<ros2::TFMessage>> tf;
  std::unique_ptr<ros2::Ros2Writer<ros2::Odometry>> odometry;
  std::unique_ptr<ros2::Ros2Writer<ros2::RigidBodies>> rigid_bodies;
  std::unique_ptr<ros2::Ros2Writer<ros2::BatteryState>> battery;  // null without a battery topic
  double battery_energy_j = 0.0;  // the model's motor energy at the last battery publication ...
  double battery_at_s = -1.0;     // ... and its model time (-1: none yet)
  std::unique_ptr<ros2::Ros2Writer<ros2::Imu>> imu;  // null without an IMU topic
  std::unique_ptr<ImuSensor> imu_sensor;
  double imu_vx = 0.0, imu_vz = 0.0;  // the IMU's velocity at the last reading ...
  double imu_pitch = 0.0;             // ... the body's pitch then ...
  double imu_at_s = -1.0;             // ... and its model time (-1: none yet)
  std::ofstream record;
  std::mt19937_64 rng;
  std::normal_distribution<double> noise{0.0, 1.0};
  ros2::JointState joint_state;  // names filled once
};

Status Emulator::Io::WritePose(const EmulatorOptions& options, const ros2::Header& header, const ros2::Pose& pose,
                               const ros2::Vector3& velocity, std::uint32_t frame_number) {
  const auto transform_of = [&](const std::string& child, const ros2::Pose& p) {
    ros2::TransformStamped t;
    t.header = header;
    t.child_frame_id = child;
    t.transform.translation = {p.position.x, p.position.y, p.position.z};
    t.transform.rotation = p.orientation;
    return t;
  };
  switch (options.mocap_message) {
    case MocapMessage::kPose: return poses->Write({header, pose});
    case MocapMessage::kTransform: return transforms->Write(transform_of(options.child_frame_id, pose));
    case MocapMessage::kTf: {
      ros2::TFMessage msg;
      msg.transforms = {transform_of("mocap_camera", {{0.0, 0.0, 2.5}, {}}), transform_of(options.child_frame_id, pose)};
      return tf->Write(msg);
    }
    case MocapMessage::kOdometry: {
      ros2::Odometry msg;
      msg.header = header;
      msg.child_frame_id = options.child_frame_id;
      msg.pose.pose = pose;
      msg.twist.twist.linear = velocity;
      return odometry->Write(msg);
    }
    case MocapMessage::kRigidBodies: {
      ros2::RigidBodies msg;
      msg.header = header;
      msg.frame_number = frame_number;
      ros2::RigidBody table, body;
      table.rigid_body_name = "table";
      table.pose.position = {3.0, 2.0, 0.75};
      body.rigid_body_name = options.rigid_body_name;
      body.pose = pose;
      msg.rigidbodies = {table, body};
      return rigid_bodies->Write(msg);
    }
  }
  return Status::Ok();
}

Emulator::Emulator(const ModelParams& params, const EmulatorOptions& options) : options_(options), model_(params) {}

Emulator::~Emulator() = default;

Result<std::unique_ptr<Emulator>> Emulator::Create(const ModelParams& params, const EmulatorOptions& options,
                                                   const wire::Participant& participant) {
  if (Status s = options.Validate(); !s.ok()) return Status::InvalidArgument("emulator options: " + s.message());
  std::string why;
  if (!params.Valid(&why)) return Status::InvalidArgument("model parameters: " + why);
  std::unique_ptr<Emulator> emulator(new Emulator(params, options));
  std::array<double, kLegCount> model_angles{};
  for (int leg = 0; leg < kLegCount; ++leg)
    model_angles[leg] = options.joint_directions[leg] * options.initial_angles_rad[leg];
  if (Status s = emulator->model_.StartExternal(model_angles); !s.ok())
    return Status::InvalidArgument("standing the model up: " + s.message());
  emulator->target_rad_ = model_angles;
  try {
    emulator->io_ = std::make_unique<Io>(participant, options);
  } catch (const wire::DdsError& error) {
    return Status::Unavailable(error.what());
  }
  Io& io = *emulator->io_;
  io.joint_state.name.assign(options.joint_names.begin(), options.joint_names.end());
  io.joint_state.position.resize(kLegCount);
  io.joint_state.velocity.resize(kLegCount);
  io.joint_state.effort.resize(kLegCount);
  if (!options.record_path.empty()) {
    io.record.open(options.record_path, std::ios::out | std::ios::trunc);
    if (!io.record) return Status::InvalidArgument("cannot open the record file " + options.record_path);
    io.record << "t_s,x_m,z_m,pitch_rad,energy_j\n";
  }
  return emulator;
}

std::string Emulator::command_dds_topic() const { return io_->commands.dds_topic(); }
std::string Emulator::joint_state_dds_topic() const { return io_->joint_states.dds_topic(); }
std::string Emulator::pose_dds_topic() const { return io_->pose_dds_topic(); }

void Emulator::TakeCommands(double now_s, EmulatorStats* stats) {
  Result<std::vector<ros2::Timed<ros2::Float64MultiArray>>> taken = io_->commands.TakeTimed(256);
  if (!taken.ok()) {
    spdlog::warn("emulator: {}", taken.message());
    return;
  }
  bool changed = false;
  for (const ros2::Timed<ros2::Float64MultiArray>& sample : *taken) {
    ++stats->commands_received;
    const std::vector<double>& data = sample.msg.data;
    const bool finite = std::all_of(data.begin(), data.end(), [](double v) { return std::isfinite(v); });
    if (data.size() != static_cast<size_t>(kLegCount) || !finite) {
      if (stats->commands_rejected++ % 1000 == 0)
        spdlog::warn("emulator: rejected a command on {} with {} value(s){} (expected {} finite positions)",
                     io_->commands.dds_topic(), data.size(), finite ? "" : ", not all finite", kLegCount);
      continue;
    }
    std::array<double, kLegCount> angle{};
    for (int leg = 0; leg < kLegCount; ++leg) angle[leg] = options_.joint_directions[leg] * data[leg];
    const double spacing_s = 1e-9 * static_cast<double>(sample.source_timestamp_ns - last_command_source_ns_);
    if (options_.velocity_feedforward == VelocityFeedForward::kZero || !have_command_ || spacing_s > kCommandStaleS) {
      target_velocity_radps_.fill(0.0);
    } else if (spacing_s >= kMinCommandSpacingS) {
      for (int leg = 0; leg < kLegCount; ++leg)
        target_velocity_radps_[leg] = (angle[leg] - target_rad_[leg]) / spacing_s;
    }  // else: too close to the previous command to difference; keep the velocity
    target_rad_ = angle;
    last_command_source_ns_ = sample.source_timestamp_ns;
    last_command_arrival_s_ = now_s;
    have_command_ = true;
    changed = true;
  }
  const bool moving = std::any_of(target_velocity_radps_.begin(), target_velocity_radps_.end(),
                                  [](double v) { return v != 0.0; });
  if (!changed && moving && now_s - last_command_arrival_s_ > kCommandStaleS) {
    target_velocity_radps_.fill(0.0);  // the commands stopped: hold the last position
    changed = true;
  }
  if (changed) model_.SetJointTargets(target_rad_, target_velocity_radps_);
}

void Emulator::PublishBattery(const ros2::Time& stamp, EmulatorStats* stats) {
  Io& io = *io_;
  const double now_s = model_.time_s();
  const double energy_j = model_.motor_energy_j();
  const double dt = now_s - io.battery_at_s;
  // The mean power since the last publication; the model books no energy while it settles (0 then).
  const double power_w = io.battery_at_s >= 0.0 && dt > 0.0 ? std::max(0.0, (energy_j - io.battery_energy_j) / dt) : 0.0;
  io.battery_energy_j = energy_j;
  io.battery_at_s = now_s;
  const double v0 = options_.battery_voltage_v, r = options_.battery_resistance_ohm;
  // A demand beyond what the pack can deliver (4 R P > V0^2) is clipped to its maximum power.
  const double volts = 0.5 * (v0 + std::sqrt(std::max(0.0, v0 * v0 - 4.0 * r * power_w)));
  ros2::BatteryState msg;
  msg.header.stamp = stamp;
  msg.header.frame_id = "battery";
  msg.voltage = static_cast<float>(volts);
  msg.current = static_cast<float>(-power_w / volts);
  msg.temperature = std::numeric_limits<float>::quiet_NaN();
  msg.charge = msg.capacity = msg.design_capacity = msg.percentage = std::numeric_limits<float>::quiet_NaN();
  msg.power_supply_status = 2;      // POWER_SUPPLY_STATUS_DISCHARGING
  msg.power_supply_health = 1;      // POWER_SUPPLY_HEALTH_GOOD
  msg.power_supply_technology = 3;  // POWER_SUPPLY_TECHNOLOGY_LIPO
  msg.present = true;
  if (Status s = io.battery->Write(msg); !s.ok() && stats->write_failures++ % 1000 == 0)
    spdlog::warn("emulator: {}", s.message());
}

void Emulator::PublishImu(const ros2::Time& stamp, EmulatorStats* stats) {
  Io& io = *io_;
  const double now_s = model_.time_s();
  const auto [vx, vz] = model_.body_point_velocity_mps(options_.imu_mount.x_m, options_.imu_mount.z_m);
  const double dt = now_s - io.imu_at_s;
  // The mean acceleration and the mean pitch rate since the last reading (both sensors average over the
  // same period, as an IMU's filters do); the first reading follows settling, at rest.
  const bool have_last = io.imu_at_s >= 0.0 && dt > 0.0;
  const double ax = have_last ? (vx - io.imu_vx) / dt : 0.0, az = have_last ? (vz - io.imu_vz) / dt : 0.0;
  const double pitch_rate = have_last ? (model_.pitch_rad() - io.imu_pitch) / dt : model_.pitch_rate_radps();
  io.imu_vx = vx;
  io.imu_vz = vz;
  io.imu_pitch = model_.pitch_rad();
  io.imu_at_s = now_s;
  const ImuSample reading = io.imu_sensor->Read(now_s, ax, az, model_.pitch_rad(), pitch_rate);
  const ImuNoise& noise = options_.imu_noise;
  const double accel_var = std::pow(noise.accel_noise_density, 2) * options_.imu_rate_hz;
  const double gyro_var = std::pow(noise.gyro_noise_density, 2) * options_.imu_rate_hz;
  const double attitude_var = std::pow(noise.attitude_noise_sd_rad, 2) + std::pow(noise.attitude_offset_sd_rad, 2);
  ros2::Imu msg;
  msg.header.stamp = stamp;
  msg.header.frame_id = options_.imu_frame_id;
  msg.orientation = {reading.orientation.x, reading.orientation.y, reading.orientation.z, reading.orientation.w};
  msg.angular_velocity = {reading.angular_velocity.x, reading.angular_velocity.y, reading.angular_velocity.z};
  msg.linear_acceleration = {reading.specific_force.x, reading.specific_force.y, reading.specific_force.z};
  for (int axis = 0; axis < 3; ++axis) {
    msg.orientation_covariance[4 * axis] = attitude_var;
    msg.angular_velocity_covariance[4 * axis] = gyro_var;
    msg.linear_acceleration_covariance[4 * axis] = accel_var;
  }
  if (Status s = io.imu->Write(msg); !s.ok()) {
    if (stats->write_failures++ % 1000 == 0) spdlog::warn("emulator: {}", s.message());
    return;
  }
  ++stats->imu_published;
}

void Emulator::PublishJointState(const ros2::Time& stamp, EmulatorStats* stats) {
  ros2::JointState& msg = io_->joint_state;
  msg.header.stamp = stamp;
  for (int leg = 0; leg < kLegCount; ++leg) {
    const double direction = options_.joint_directions[leg];
    msg.position[leg] = direction * model_.joint_angle_rad(leg);
    msg.velocity[leg] = direction * model_.joint_velocity_radps(leg);
    msg.effort[leg] = direction * model_.joint_effort_nm(leg);
  }
  if (Status s = io_->joint_states.Write(msg); !s.ok()) {
    if (stats->write_failures++ % 1000 == 0) spdlog::warn("emulator: {}", s.message());
    return;
  }
  ++stats->joint_states_published;
}

Status Emulator::PublishPose(const ros2::Time& stamp, EmulatorStats* stats) {
  Io& io = *io_;
  const double x_m = model_.body_x_m();
  const double z_m = model_.body_z_m();
  const double pitch_rad = model_.pitch_rad();
  const ros2::Header header{
      ros2::TimeFromNanoseconds(ros2::ToNanoseconds(stamp) + std::llround(1e9 * options_.pose_stamp_offset_s)),
      options_.pose_frame_id};
  ros2::Pose pose;
  pose.position = {x_m, options_.pose_y_m, z_m};
  if (options_.pose_noise_m > 0.0) {
    pose.position.x += options_.pose_noise_m * io.noise(io.rng);
    pose.position.y += options_.pose_noise_m * io.noise(io.rng);
    pose.position.z += options_.pose_noise_m * io.noise(io.rng);
  }
  pose.orientation = QuaternionFromPitch(pitch_rad);
  const ros2::Vector3 velocity{model_.body_vx_mps(), 0.0, model_.body_vz_mps()};
  const auto frame_number = static_cast<std::uint32_t>(stats->poses_published + stats->write_failures);
  if (Status s = io.WritePose(options_, header, pose, velocity, frame_number); !s.ok()) {
    if (stats->write_failures++ % 1000 == 0) spdlog::warn("emulator: {}", s.message());
  } else {
    ++stats->poses_published;
  }
  if (io.record.is_open()) {
    char line[128];
    // The stamp printed exactly (sec.nanosec): a double of Unix seconds would lose the last digits.
    std::snprintf(line, sizeof line, "%d.%09u,%.6f,%.6f,%.6f,%.6f\n", static_cast<int>(stamp.sec),
                  static_cast<unsigned>(stamp.nanosec), x_m, z_m, pitch_rad, model_.motor_energy_j());
    io.record << line;
    if (!io.record) return Status::InvalidArgument("writing the record file " + options_.record_path + " failed");
  }
  return Status::Ok();
}

// The schedules and start instants of one Run.
struct Emulator::RunClock {
  explicit RunClock(const EmulatorOptions& options, double model_start)
      : loop{1.0 / options.loop_rate_hz},
        joint_states{1.0 / options.joint_state_rate_hz},
        poses{1.0 / options.pose_rate_hz},
        battery{1.0 / options.battery_rate_hz},
        imu{1.0 / options.imu_rate_hz},
        model_start_s(model_start) {}
  Schedule loop, joint_states, poses, battery, imu;
  double model_start_s;
  SteadyClock::time_point wall_start = SteadyClock::now();
  std::chrono::system_clock::time_point system_start = std::chrono::system_clock::now();
  double lateness_sum_s = 0.0;
  std::int64_t lateness_count = 0;
  double next_behind_report_s = 0.0;  // WarnWhenBehind: when it may speak next, and what it told so far
  std::int64_t overruns_reported = 0;
};

Status Emulator::AdvanceTo(double at_s, const RunClock& clock) {
  model_.Advance(clock.model_start_s + at_s);
  if (model_.diverged())
    return Status::InvalidArgument("the model diverged at t = " + std::to_string(model_.time_s() - clock.model_start_s) + " s");
  return Status::Ok();
}

Status Emulator::ServePublications(double now_s, RunClock* clock, EmulatorStats* stats) {
  // Deadlines at or past the end of a bounded run are not served, even when a late wake-up reaches them.
  const auto serve = [&](const Schedule& schedule) {
    return schedule.Due(now_s) && (options_.duration_s <= 0.0 || schedule.next_s() < options_.duration_s);
  };
  for (;;) {
    Schedule* due = serve(clock->joint_states) ? &clock->joint_states : nullptr;
    if (serve(clock->poses) && (due == nullptr || clock->poses.next_s() < due->next_s())) due = &clock->poses;
    if (io_->battery && serve(clock->battery) && (due == nullptr || clock->battery.next_s() < due->next_s()))
      due = &clock->battery;
    if (io_->imu && serve(clock->imu) && (due == nullptr || clock->imu.next_s() < due->next_s())) due = &clock->imu;
    if (due == nullptr) return Status::Ok();
    const double at_s = due->next_s();
    clock->lateness_sum_s += now_s - at_s;
    ++clock->lateness_count;
    stats->max_lateness_s = std::max(stats->max_lateness_s, now_s - at_s);
    if (Status s = AdvanceTo(at_s, *clock); !s.ok()) return s;
    const ros2::Time stamp = ros2::TimeFromSystemClock(
        clock->system_start + std::chrono::duration_cast<std::chrono::system_clock::duration>(
                                  ToNanoseconds(model_.time_s() - clock->model_start_s)));
    if (due == &clock->joint_states) {
      PublishJointState(stamp, stats);
    } else if (due == &clock->battery) {
      PublishBattery(stamp, stats);
    } else if (due == &clock->imu) {
      PublishImu(stamp, stats);
    } else if (Status s = PublishPose(stamp, stats); !s.ok()) {
      return s;
    }
    due->Served(now_s, &stats->overruns);
  }
}

void Emulator::WarnWhenBehind(double now_s, const EmulatorStats& stats, RunClock* clock) const {
  // Once per kBehindReportS at most, and only for the deadlines skipped since the last report: a loaded
  // host makes the robot agent's feedback late, and whoever runs the emulator should hear of it now.
  constexpr double kBehindReportS = 5.0;
  if (now_s < clock->next_behind_report_s) return;
  clock->next_behind_report_s = now_s + kBehindReportS;
  const std::int64_t skipped = stats.overruns - clock->overruns_reported;
  clock->overruns_reported = stats.overruns;
  if (skipped > 0)
    spdlog::warn("falling behind real time: {} deadlines skipped in the last {:.0f} s (worst wake-up so far {:.1f} ms late); "
                 "the host is too loaded for the emulated robot",
                 skipped, kBehindReportS, 1e3 * stats.max_lateness_s);
}

Result<EmulatorStats> Emulator::Run(const std::atomic<bool>& stop) {
  EmulatorStats stats;
  RunClock clock(options_, model_.time_s());
  double next_stall_s = options_.stall_every_s;
  while (!stop.load()) {
    double next_s = std::min({clock.loop.next_s(), clock.joint_states.next_s(), clock.poses.next_s()});
    if (io_->imu) next_s = std::min(next_s, clock.imu.next_s());
    if (options_.duration_s > 0.0 && next_s >= options_.duration_s) break;
    std::this_thread::sleep_until(clock.wall_start +
                                  std::chrono::duration_cast<SteadyClock::duration>(ToNanoseconds(next_s)));
    const double now_s = std::chrono::duration<double>(SteadyClock::now() - clock.wall_start).count();
    // Publications due, in deadline order, each sampled at its deadline with the set-points that held
    // then; then the physics up to now, and commands that arrived since the last tick take effect.
    if (Status s = ServePublications(now_s, &clock, &stats); !s.ok()) return s;
    if (Status s = AdvanceTo(now_s, clock); !s.ok()) return s;
    if (clock.loop.Due(now_s)) {
      TakeCommands(now_s, &stats);
      clock.loop.Served(now_s, &stats.overruns);
    }
    WarnWhenBehind(now_s, stats, &clock);
    if (options_.stall_every_s > 0.0 && options_.stall_s > 0.0 && now_s >= next_stall_s) {
      next_stall_s += options_.stall_every_s;
      std::this_thread::sleep_for(std::chrono::duration_cast<SteadyClock::duration>(ToNanoseconds(options_.stall_s)));
    }
  }
  if (io_->record.is_open()) {
    io_->record.flush();
    if (!io_->record) return Status::InvalidArgument("writing the record file " + options_.record_path + " failed");
  }
  stats.wall_s = std::chrono::duration<double>(SteadyClock::now() - clock.wall_start).count();
  stats.model_s = model_.time_s() - clock.model_start_s;
  stats.mean_lateness_s =
      clock.lateness_count > 0 ? clock.lateness_sum_s / static_cast<double>(clock.lateness_count) : 0.0;
  return stats;
}

}  // namespace gaitopt::sim
