#include "robot-agent/ros2_backends.h"

#include <spdlog/spdlog.h>

#include <cmath>

namespace gaitopt::robot {
namespace {

namespace ros2 = wire::ros2;

// Keep-last depth of the feedback readers: a few control ticks' worth at the drivers' rates.
constexpr int kFeedbackDepth = 64;

}  // namespace

Ros2ControlBus::Ros2ControlBus(const wire::Participant& participant, const MotorConfig& config)
    : config_(config),
      commands_(participant, config.controller + "/commands"),
      // Best effort matches best-effort and reliable drivers alike (ros2_messages.h).
      joint_states_(participant, config.joint_state_topic, ros2::Ros2QosProfile{false, kFeedbackDepth}) {}

Status Ros2ControlBus::Command(const LegAngles& angle_rad) {
  ros2::Float64MultiArray command;
  command.data.resize(kLegCount);
  for (int leg = 0; leg < kLegCount; ++leg) command.data[leg] = ToJointPosition(config_.joints[leg], angle_rad[leg]);
  return commands_.Write(command);
}

Result<std::vector<JointSample>> Ros2ControlBus::Poll() {
  Result<std::vector<ros2::JointState>> taken = joint_states_.Take(kFeedbackDepth);
  if (!taken.ok()) return taken.status();
  std::vector<JointSample> samples;
  for (const ros2::JointState& state : *taken) {
    ++seen_.messages;
    seen_.last_names = state.name;
    JointSample sample;
    sample.stamp_unix_s = ros2::ToSeconds(state.header.stamp);
    sample.has_velocity = state.velocity.size() == state.name.size();
    sample.has_effort = state.effort.size() == state.name.size();
    int found = 0;
    for (int leg = 0; leg < kLegCount; ++leg) {
      const JointConfig& joint = config_.joints[leg];
      for (std::size_t i = 0; i < state.name.size() && i < state.position.size(); ++i) {
        if (state.name[i] != joint.name) continue;
        sample.position_rad[leg] = ToLegAngle(joint, state.position[i]);
        if (sample.has_velocity) sample.velocity_rad_s[leg] = state.velocity[i] / joint.direction;
        if (sample.has_effort) sample.effort_nm[leg] = state.effort[i] / joint.direction;
        ++found;
        break;
      }
    }
    if (found == kLegCount) {
      samples.push_back(sample);
    } else if (!warned_names_) {
      warned_names_ = true;
      spdlog::warn("a joint state on {} lacks some of the configured joints; such states are ignored",
                   joint_states_.dds_topic());
    }
  }
  return samples;
}

LinkStatus Ros2ControlBus::CommandLink() const { return {commands_.dds_topic(), commands_.MatchedReaders()}; }
LinkStatus Ros2ControlBus::FeedbackLink() const { return {joint_states_.dds_topic(), joint_states_.MatchedWriters()}; }

std::string Ros2ControlBus::Describe() const {
  return "ros2-control: set-points on " + commands_.dds_topic() + ", feedback from " + joint_states_.dds_topic();
}

namespace {

std::string WithoutLeadingSlash(const std::string& frame) {
  return !frame.empty() && frame.front() == '/' ? frame.substr(1) : frame;
}

// Whether a message's frame matches the configured one ("" configured: any).
bool FrameMatches(const std::string& configured, const std::string& frame) {
  return configured.empty() || WithoutLeadingSlash(frame) == configured;
}

MocapSample Frame(const ros2::Time& stamp, std::int64_t source_timestamp_ns, const ros2::Point& position,
                  const ros2::Quaternion& orientation) {
  MocapSample frame;
  const std::int64_t stamp_ns = ros2::ToNanoseconds(stamp);
  frame.stamp_unix_s = 1e-9 * static_cast<double>(stamp_ns != 0 ? stamp_ns : source_timestamp_ns);
  frame.x_m = position.x;
  frame.y_m = position.y;
  frame.z_m = position.z;
  frame.qx = orientation.x;
  frame.qy = orientation.y;
  frame.qz = orientation.z;
  frame.qw = orientation.w;
  // Bridges publish NaN (or nothing) for an occluded body.
  frame.valid = std::isfinite(frame.x_m) && std::isfinite(frame.y_m) && std::isfinite(frame.z_m) &&
                std::isfinite(frame.qx) && std::isfinite(frame.qy) && std::isfinite(frame.qz) &&
                std::isfinite(frame.qw);
  return frame;
}

MocapSample Frame(const ros2::TransformStamped& t, std::int64_t source_timestamp_ns) {
  const ros2::Vector3& p = t.transform.translation;
  return Frame(t.header.stamp, source_timestamp_ns, {p.x, p.y, p.z}, t.transform.rotation);
}

// A reader of one message type whose samples FramesFrom turns into frames.
template <typename Msg>
class Ros2MocapSource : public MocapSource {
 public:
  Ros2MocapSource(const wire::Participant& participant, const MocapConfig& config)
      : config_(config),
        reader_(participant, config.topic, ros2::Ros2QosProfile{config.reliable, kFeedbackDepth}) {}
  void Restart(double) override {}
  Result<std::vector<MocapSample>> Poll(double) override {
    Result<std::vector<ros2::Timed<Msg>>> taken = reader_.TakeTimed(kFeedbackDepth);
    if (!taken.ok()) return taken.status();
    taken_ += static_cast<long>(taken->size());
    std::vector<MocapSample> frames;
    for (const auto& timed : *taken)
      for (const MocapSample& frame : FramesFrom(timed.msg, config_, timed.source_timestamp_ns)) frames.push_back(frame);
    return frames;
  }
  std::string Describe() const override {
    std::string what = std::string(MocapBackendName(config_.backend)) + ": frames from " + reader_.dds_topic();
    if (!config_.frame_id.empty() || !config_.child_frame_id.empty())
      what += " (" + (config_.frame_id.empty() ? std::string("*") : config_.frame_id) + " -> " +
              (config_.child_frame_id.empty() ? std::string("*") : config_.child_frame_id) + ")";
    if (!config_.rigid_body.empty()) what += " (rigid body \"" + config_.rigid_body + "\")";
    return what;
  }
  LinkStatus Link() const override { return {reader_.dds_topic(), reader_.MatchedWriters()}; }
  long MessagesTaken() const override { return taken_; }

 private:
  MocapConfig config_;
  ros2::Ros2Reader<Msg> reader_;
  long taken_ = 0;
};

}  // namespace

std::vector<MocapSample> FramesFrom(const ros2::PoseStamped& msg, const MocapConfig&, std::int64_t source_timestamp_ns) {
  return {Frame(msg.header.stamp, source_timestamp_ns, msg.pose.position, msg.pose.orientation)};
}

std::vector<MocapSample> FramesFrom(const ros2::TransformStamped& msg, const MocapConfig& config,
                                    std::int64_t source_timestamp_ns) {
  if (!FrameMatches(config.frame_id, msg.header.frame_id) || !FrameMatches(config.child_frame_id, msg.child_frame_id))
    return {};
  return {Frame(msg, source_timestamp_ns)};
}

std::vector<MocapSample> FramesFrom(const ros2::TFMessage& msg, const MocapConfig& config,
                                    std::int64_t source_timestamp_ns) {
  std::vector<MocapSample> frames;
  for (const ros2::TransformStamped& transform : msg.transforms)
    if (WithoutLeadingSlash(transform.header.frame_id) == config.frame_id &&
        WithoutLeadingSlash(transform.child_frame_id) == config.child_frame_id)
      frames.push_back(Frame(transform, source_timestamp_ns));
  return frames;
}

std::vector<MocapSample> FramesFrom(const ros2::Odometry& msg, const MocapConfig& config,
                                    std::int64_t source_timestamp_ns) {
  if (!FrameMatches(config.frame_id, msg.header.frame_id) || !FrameMatches(config.child_frame_id, msg.child_frame_id))
    return {};
  return {Frame(msg.header.stamp, source_timestamp_ns, msg.pose.pose.position, msg.pose.pose.orientation)};
}

std::vector<MocapSample> FramesFrom(const ros2::RigidBodies& msg, const MocapConfig& config,
                                    std::int64_t source_timestamp_ns) {
  for (const ros2::RigidBody& body : msg.rigidbodies)
    if (body.rigid_body_name == config.rigid_body)
      return {Frame(msg.header.stamp, source_timestamp_ns, body.pose.position, body.pose.orientation)};
  // The frame came but without the body: the drivers leave an untracked body out.
  MocapSample occluded = Frame(msg.header.stamp, source_timestamp_ns, {}, {});
  occluded.valid = false;
  return {occluded};
}

std::optional<PowerSample> PowerSampleFrom(const ros2::BatteryState& msg, std::int64_t source_timestamp_ns) {
  if (!std::isfinite(msg.voltage) || !std::isfinite(msg.current)) return std::nullopt;
  const std::int64_t stamp_ns = ros2::ToNanoseconds(msg.header.stamp);
  return PowerSample{1e-9 * static_cast<double>(stamp_ns != 0 ? stamp_ns : source_timestamp_ns), msg.voltage,
                     msg.current};
}

namespace {

class Ros2PowerSource : public PowerSource {
 public:
  Ros2PowerSource(const wire::Participant& participant, const EnergyConfig& config)
      : reader_(participant, config.topic, ros2::Ros2QosProfile{false, kFeedbackDepth}) {}
  Result<std::vector<PowerSample>> Poll() override {
    Result<std::vector<ros2::Timed<ros2::BatteryState>>> taken = reader_.TakeTimed(kFeedbackDepth);
    if (!taken.ok()) return taken.status();
    taken_ += static_cast<long>(taken->size());
    std::vector<PowerSample> readings;
    for (const auto& timed : *taken)
      if (std::optional<PowerSample> reading = PowerSampleFrom(timed.msg, timed.source_timestamp_ns)) readings.push_back(*reading);
    return readings;
  }
  std::string Describe() const override { return "ros2-battery: readings from " + reader_.dds_topic(); }
  LinkStatus Link() const override { return {reader_.dds_topic(), reader_.MatchedWriters()}; }
  long MessagesTaken() const override { return taken_; }

 private:
  ros2::Ros2Reader<ros2::BatteryState> reader_;
  long taken_ = 0;
};

}  // namespace

std::unique_ptr<PowerSource> MakeRos2PowerSource(const wire::Participant& participant, const EnergyConfig& config) {
  return std::make_unique<Ros2PowerSource>(participant, config);
}

std::optional<ImuReading> ImuReadingFrom(const ros2::Imu& msg, std::int64_t source_timestamp_ns) {
  if (msg.orientation_covariance[0] == -1.0 || msg.linear_acceleration_covariance[0] == -1.0) return std::nullopt;
  const ros2::Quaternion& q = msg.orientation;
  const ros2::Vector3& f = msg.linear_acceleration;
  for (double value : {q.x, q.y, q.z, q.w, f.x, f.y, f.z})
    if (!std::isfinite(value)) return std::nullopt;
  // Not a rotation: AttitudeOf would read it as level, and the attitude limits would pass it.
  if (!(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w > 1e-12)) return std::nullopt;
  const std::int64_t stamp_ns = ros2::ToNanoseconds(msg.header.stamp);
  ImuReading reading;
  reading.stamp_unix_s = 1e-9 * static_cast<double>(stamp_ns != 0 ? stamp_ns : source_timestamp_ns);
  reading.orientation = {q.w, q.x, q.y, q.z};
  reading.specific_force = {f.x, f.y, f.z};
  const ros2::Vector3& w = msg.angular_velocity;
  reading.has_angular_velocity =
      msg.angular_velocity_covariance[0] != -1.0 && std::isfinite(w.x) && std::isfinite(w.y) && std::isfinite(w.z);
  reading.angular_velocity = {w.x, w.y, w.z};
  return reading;
}

namespace {

// A second of readings at 500 Hz: the control loop takes them every tick, but a stalled tick must not
// lose any (a lost reading is a gap in the trial's acceleration).
constexpr int kImuDepth = 512;

class Ros2ImuSource : public ImuSource {
 public:
  Ros2ImuSource(const wire::Participant& participant, const ImuConfig& config)
      : reader_(participant, config.topic, ros2::Ros2QosProfile{config.reliable, kImuDepth}) {}
  Result<std::vector<ImuReading>> Poll() override {
    Result<std::vector<ros2::Timed<ros2::Imu>>> taken = reader_.TakeTimed(kImuDepth);
    if (!taken.ok()) return taken.status();
    taken_ += static_cast<long>(taken->size());
    std::vector<ImuReading> readings;
    readings.reserve(taken->size());
    for (const auto& timed : *taken) {
      if (std::optional<ImuReading> reading = ImuReadingFrom(timed.msg, timed.source_timestamp_ns)) readings.push_back(*reading);
      else ++unusable_;
    }
    return readings;
  }
  std::string Describe() const override {
    std::string what = "ros2-imu: readings from " + reader_.dds_topic();
    if (unusable_ > 0)
      what += " (" + std::to_string(unusable_) + " without an orientation or a finite acceleration dropped)";
    return what;
  }
  LinkStatus Link() const override { return {reader_.dds_topic(), reader_.MatchedWriters()}; }
  long MessagesTaken() const override { return taken_; }

 private:
  ros2::Ros2Reader<ros2::Imu> reader_;
  long taken_ = 0;
  long unusable_ = 0;
};

}  // namespace

std::unique_ptr<ImuSource> MakeRos2ImuSource(const wire::Participant& participant, const ImuConfig& config) {
  return std::make_unique<Ros2ImuSource>(participant, config);
}

std::unique_ptr<MocapSource> MakeRos2MocapSource(const wire::Participant& participant, const MocapConfig& config) {
  switch (config.backend) {
    case MocapBackend::kRos2Transform: return std::make_unique<Ros2MocapSource<ros2::TransformStamped>>(participant, config);
    case MocapBackend::kRos2Tf: return std::make_unique<Ros2MocapSource<ros2::TFMessage>>(participant, config);
    case MocapBackend::kRos2Odometry: return std::make_unique<Ros2MocapSource<ros2::Odometry>>(participant, config);
    case MocapBackend::kRos2RigidBodies: return std::make_unique<Ros2MocapSource<ros2::RigidBodies>>(participant, config);
    case MocapBackend::kRos2Pose:
    case MocapBackend::kCsv:
    case MocapBackend::kNone: break;
  }
  return std::make_unique<Ros2MocapSource<ros2::PoseStamped>>(participant, config);
}

}  // namespace gaitopt::robot
