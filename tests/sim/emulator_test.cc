// Tests of the ROS 2 interop layer (idl/ros2_messages.h) and of the hardware emulator
// (sim-agent/emulator.h), over DDS on loopback in one process. Every DDS test has its own domain id
// (150-159) so that tests run in parallel do not hear each other.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <numbers>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "gait/buehler_clock.h"
#include "idl/dds.h"
#include "idl/ros2_messages.h"
#include "gait/imu.h"
#include "sim-agent/emulator.h"

namespace gaitopt::sim {
namespace {

namespace ros2 = wire::ros2;
using std::chrono::milliseconds;
using SteadyClock = std::chrono::steady_clock;

// Loopback-only Cyclone configuration: set before the first participant of a domain exists.
void UseLoopbackDds() {
  const std::string uri = std::string("file://") + GAITOPT_SOURCE_DIR + "/deploy/dds/loopback.xml";
  ASSERT_EQ(setenv("CYCLONEDDS_URI", uri.c_str(), 1), 0);
}

// The type name and topic name DDS registered for the topic of a reader or writer.
std::string RegisteredTypeName(dds_entity_t endpoint) {
  char name[256] = {};
  if (dds_get_type_name(dds_get_topic(endpoint), name, sizeof name) < 0) return "<error>";
  return name;
}
std::string RegisteredTopicName(dds_entity_t endpoint) {
  char name[256] = {};
  if (dds_get_name(dds_get_topic(endpoint), name, sizeof name) < 0) return "<error>";
  return name;
}

// Waits for the first sample on reader (up to 5 s).
template <typename Msg>
std::optional<Msg> TakeOne(const wire::Participant& participant, ros2::Ros2Reader<Msg>& reader) {
  wire::WaitSet waitset(participant);
  waitset.Attach(reader.condition());
  const auto deadline = SteadyClock::now() + std::chrono::seconds(5);
  while (SteadyClock::now() < deadline) {
    waitset.Wait(milliseconds(100));
    Result<std::vector<Msg>> taken = reader.Take();
    if (taken.ok() && !taken->empty()) return taken->front();
  }
  return std::nullopt;
}

// Waits until the writer and reader have discovered each other.
template <typename W, typename R>
bool WaitForMatch(const W& writer, const R& reader) {
  const auto deadline = SteadyClock::now() + std::chrono::seconds(5);
  while (writer.MatchedReaders() < 1 || reader.MatchedWriters() < 1) {
    if (SteadyClock::now() > deadline) return false;
    std::this_thread::sleep_for(milliseconds(10));
  }
  return true;
}

// ---------------------------------------------------------------------------------------------------
// Names and time

TEST(Ros2TopicName, IsRtPrefixedAndDropsTheLeadingSlash) {
  EXPECT_EQ(*ros2::DdsTopicName("joint_states"), "rt/joint_states");
  EXPECT_EQ(*ros2::DdsTopicName("/joint_states"), "rt/joint_states");
  EXPECT_EQ(*ros2::DdsTopicName("/vrpn_mocap/qrhex/pose"), "rt/vrpn_mocap/qrhex/pose");
  EXPECT_EQ(*ros2::DdsTopicName("forward_position_controller/commands"), "rt/forward_position_controller/commands");
}

TEST(Ros2TopicName, RejectsNamesRos2WouldReject) {
  for (const char* bad : {"", "/", "joint states", "a//b", "a/", "1abc", "a/2b", "~/x", "{node}/x", "a-b"})
    EXPECT_FALSE(ros2::DdsTopicName(bad).ok()) << '"' << bad << '"';
}

TEST(Ros2Time, SplitsNanosecondsWithNanosecInRangeEvenBeforeTheEpoch) {
  const ros2::Time later = ros2::TimeFromNanoseconds(1'700'000'000'123'456'789LL);
  EXPECT_EQ(later.sec, 1'700'000'000);
  EXPECT_EQ(later.nanosec, 123'456'789u);
  const ros2::Time before = ros2::TimeFromNanoseconds(-1'500'000'000LL);  // -1.5 s
  EXPECT_EQ(before.sec, -2);
  EXPECT_EQ(before.nanosec, 500'000'000u);
  EXPECT_EQ(ros2::ToNanoseconds(before), -1'500'000'000LL);
  EXPECT_DOUBLE_EQ(ros2::ToSeconds(before), -1.5);
}

// ---------------------------------------------------------------------------------------------------
// Round trips through DDS, with ROS 2's type and topic names

TEST(Ros2Messages, Float64MultiArrayRoundTripsUnderRos2TypeAndTopicNames) {
  UseLoopbackDds();
  wire::Participant publisher_side(150, ""), subscriber_side(150, "");
  ros2::Ros2Writer<ros2::Float64MultiArray> writer(publisher_side, "/forward_position_controller/commands");
  ros2::Ros2Reader<ros2::Float64MultiArray> reader(subscriber_side, "forward_position_controller/commands");
  for (dds_entity_t endpoint : {writer.get(), reader.get()}) {
    EXPECT_EQ(RegisteredTypeName(endpoint), "std_msgs::msg::dds_::Float64MultiArray_");
    EXPECT_EQ(RegisteredTopicName(endpoint), "rt/forward_position_controller/commands");
  }
  EXPECT_STREQ(ros2::DdsTypeName<ros2::Float64MultiArray>(), "std_msgs::msg::dds_::Float64MultiArray_");
  ASSERT_TRUE(WaitForMatch(writer, reader));

  ros2::Float64MultiArray sent;
  sent.layout.dim = {{"joints", 4, 4}, {"", 0, 0}};
  sent.layout.data_offset = 3;
  sent.data = {0.125, -2.5, 6.283185307179586, 1e-300};
  ASSERT_TRUE(writer.Write(sent).ok());
  const std::optional<ros2::Float64MultiArray> got = TakeOne(subscriber_side, reader);
  ASSERT_TRUE(got.has_value());
  ASSERT_EQ(got->layout.dim.size(), 2u);
  EXPECT_EQ(got->layout.dim[0].label, "joints");
  EXPECT_EQ(got->layout.dim[0].size, 4u);
  EXPECT_EQ(got->layout.dim[0].stride, 4u);
  EXPECT_EQ(got->layout.dim[1].label, "");
  EXPECT_EQ(got->layout.data_offset, 3u);
  EXPECT_EQ(got->data, sent.data);
}

TEST(Ros2Messages, JointStateRoundTripsUnderRos2TypeAndTopicNames) {
  UseLoopbackDds();
  wire::Participant publisher_side(151, ""), subscriber_side(151, "");
  ros2::Ros2Writer<ros2::JointState> writer(publisher_side, "joint_states");
  ros2::Ros2Reader<ros2::JointState> reader(subscriber_side, "/joint_states");
  for (dds_entity_t endpoint : {writer.get(), reader.get()}) {
    EXPECT_EQ(RegisteredTypeName(endpoint), "sensor_msgs::msg::dds_::JointState_");
    EXPECT_EQ(RegisteredTopicName(endpoint), "rt/joint_states");
  }
  ASSERT_TRUE(WaitForMatch(writer, reader));

  ros2::JointState sent;
  sent.header.stamp = {1'700'000'123, 999'999'999};
  sent.header.frame_id = "base_link";
  sent.name = {"front_left_hip", "front_right_hip", "rear_left_hip", "rear_right_hip"};
  sent.position = {0.1, -0.2, 12.566, 0.0};
  sent.velocity = {1.5, -1.5, 40.0, 0.0};
  sent.effort = {};  // a driver that does not measure effort sends none
  ASSERT_TRUE(writer.Write(sent).ok());
  const std::optional<ros2::JointState> got = TakeOne(subscriber_side, reader);
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->header.stamp.sec, sent.header.stamp.sec);
  EXPECT_EQ(got->header.stamp.nanosec, sent.header.stamp.nanosec);
  EXPECT_EQ(got->header.frame_id, "base_link");
  EXPECT_EQ(got->name, sent.name);
  EXPECT_EQ(got->position, sent.position);
  EXPECT_EQ(got->velocity, sent.velocity);
  EXPECT_TRUE(got->effort.empty());
}

TEST(Ros2Messages, PoseStampedRoundTripsUnderRos2TypeAndTopicNames) {
  UseLoopbackDds();
  wire::Participant publisher_side(152, ""), subscriber_side(152, "");
  ros2::Ros2Writer<ros2::PoseStamped> writer(publisher_side, "vrpn_mocap/qrhex/pose");
  ros2::Ros2Reader<ros2::PoseStamped> reader(subscriber_side, "vrpn_mocap/qrhex/pose",
                                             ros2::Ros2QosProfile::SensorData());
  for (dds_entity_t endpoint : {writer.get(), reader.get()}) {
    EXPECT_EQ(RegisteredTypeName(endpoint), "geometry_msgs::msg::dds_::PoseStamped_");
    EXPECT_EQ(RegisteredTopicName(endpoint), "rt/vrpn_mocap/qrhex/pose");
  }
  ASSERT_TRUE(WaitForMatch(writer, reader)) << "a reliable writer must serve a best-effort reader";

  ros2::PoseStamped sent;
  sent.header.stamp = {-3, 7};
  sent.header.frame_id = "world";
  sent.pose.position = {1.25, -0.5, 0.1375};
  sent.pose.orientation = {0.0, -0.0998334166, 0.0, 0.9950041653};
  ASSERT_TRUE(writer.Write(sent).ok());
  const std::optional<ros2::PoseStamped> got = TakeOne(subscriber_side, reader);
  ASSERT_TRUE(got.has_value());
  EXPECT_EQ(got->header.stamp.sec, -3);
  EXPECT_EQ(got->header.stamp.nanosec, 7u);
  EXPECT_EQ(got->header.frame_id, "world");
  EXPECT_EQ(got->pose.position.x, 1.25);
  EXPECT_EQ(got->pose.position.y, -0.5);
  EXPECT_EQ(got->pose.position.z, 0.1375);
  EXPECT_EQ(got->pose.orientation.x, 0.0);
  EXPECT_EQ(got->pose.orientation.y, -0.0998334166);
  EXPECT_EQ(got->pose.orientation.z, 0.0);
  EXPECT_EQ(got->pose.orientation.w, 0.9950041653);
}

// ---------------------------------------------------------------------------------------------------
// Emulator: options and frames

TEST(EmulatorOptions, DefaultsAreValidAndBadFieldsAreNamed) {
  EXPECT_TRUE(EmulatorOptions{}.Validate().ok()) << EmulatorOptions{}.Validate().message();
  EmulatorOptions options;
  options.joint_directions[2] = 0.5;
  EXPECT_NE(options.Validate().message().find("joint_directions"), std::string::npos);
  options = EmulatorOptions{};
  options.joint_names[3] = options.joint_names[0];
  EXPECT_NE(options.Validate().message().find("joint_names"), std::string::npos);
  options = EmulatorOptions{};
  options.pose_rate_hz = 0.0;
  EXPECT_NE(options.Validate().message().find("pose_rate_hz"), std::string::npos);
  options = EmulatorOptions{};
  options.joint_state_topic = "joint states";
  EXPECT_NE(options.Validate().message().find("joint_state_topic"), std::string::npos);
  options = EmulatorOptions{};
  options.duration_s = -1.0;
  EXPECT_NE(options.Validate().message().find("duration_s"), std::string::npos);
  options = EmulatorOptions{};
  options.imu_topic = "imu data";
  EXPECT_NE(options.Validate().message().find("imu_topic"), std::string::npos);
  options = EmulatorOptions{};
  options.imu_rate_hz = 5000.0;
  EXPECT_NE(options.Validate().message().find("imu_rate_hz"), std::string::npos);
  options = EmulatorOptions{};
  options.imu_noise.gyro_bias_walk = -1.0;
  EXPECT_NE(options.Validate().message().find("gyro_bias_walk"), std::string::npos);
}

// Rotates v by the unit quaternion q: v' = v + 2w (u x v) + 2 u x (u x v), u = (x, y, z).
std::array<double, 3> Rotate(const ros2::Quaternion& q, const std::array<double, 3>& v) {
  const auto cross = [](const std::array<double, 3>& a, const std::array<double, 3>& b) {
    return std::array<double, 3>{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  };
  const std::array<double, 3> u = {q.x, q.y, q.z};
  const std::array<double, 3> uv = cross(u, v);
  const std::array<double, 3> uuv = cross(u, uv);
  return {v[0] + 2 * q.w * uv[0] + 2 * uuv[0], v[1] + 2 * q.w * uv[1] + 2 * uuv[1],
          v[2] + 2 * q.w * uv[2] + 2 * uuv[2]};
}

TEST(EmulatorFrames, NoseUpPitchTurnsTheBodyForwardAxisUpInAZUpWorld) {
  const double pitch = 0.3;  // nose up
  const ros2::Quaternion q = QuaternionFromPitch(pitch);
  EXPECT_NEAR(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w, 1.0, 1e-12);
  EXPECT_LT(q.y, 0.0) << "nose-up pitch is a negative rotation about +y (x forward, y left, z up)";
  const std::array<double, 3> forward = Rotate(q, {1.0, 0.0, 0.0});
  EXPECT_NEAR(forward[0], std::cos(pitch), 1e-12);
  EXPECT_NEAR(forward[1], 0.0, 1e-12);
  EXPECT_NEAR(forward[2], std::sin(pitch), 1e-12) << "the nose must point up";
  const std::array<double, 3> left = Rotate(q, {0.0, 1.0, 0.0});
  EXPECT_NEAR(left[1], 1.0, 1e-12) << "pitch leaves the lateral axis alone";
}

// ---------------------------------------------------------------------------------------------------
// Emulator over DDS

// The emulator running on its own participant and thread, stopped and joined on destruction.
class RunningEmulator {
 public:
  RunningEmulator(int domain_id, const EmulatorOptions& options) : participant_(domain_id, "") {
    Result<std::unique_ptr<Emulator>> created = Emulator::Create(ModelParams{}, options, participant_);
    if (!created.ok()) {
      ADD_FAILURE() << created.message();
      return;
    }
    emulator_ = std::move(created).value();
    thread_ = std::thread([this] { result_.emplace(emulator_->Run(stop_)); });
  }
  ~RunningEmulator() { (void)Stop(); }
  bool ok() const { return emulator_ != nullptr; }
  // Stops (if still running) and returns what the run did.
  Result<EmulatorStats> Stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (!result_) return Status::InvalidArgument("the emulator did not run");
    return *result_;
  }

 private:
  wire::Participant participant_;
  std::unique_ptr<Emulator> emulator_;
  std::atomic<bool> stop_{false};
  std::optional<Result<EmulatorStats>> result_;
  std::thread thread_;
};

template <typename Msg>
void TakeInto(ros2::Ros2Reader<Msg>& reader, std::vector<Msg>* out) {
  Result<std::vector<Msg>> taken = reader.Take(256);
  ASSERT_TRUE(taken.ok()) << taken.message();
  out->insert(out->end(), taken->begin(), taken->end());
}

double PitchFromQuaternion(const ros2::Quaternion& q) { return -2.0 * std::atan2(q.y, q.w); }

TEST(Emulator, JointStatePositionsConvergeToAFixedCommandedAngle) {
  UseLoopbackDds();
  EmulatorOptions options;
  options.controller = "test_controller";
  options.joint_names = {"fl", "fr", "rl", "rr"};
  options.joint_directions = {1.0, -1.0, 1.0, -1.0};  // right-side motors mounted mirrored
  options.duration_s = 10.0;
  RunningEmulator emulator(153, options);
  ASSERT_TRUE(emulator.ok());
  wire::Participant robot_side(153, "");
  ros2::Ros2Writer<ros2::Float64MultiArray> commands(robot_side, "test_controller/commands");
  ros2::Ros2Reader<ros2::JointState> joint_states(robot_side, "joint_states");
  ASSERT_TRUE(commands.WaitForReaders(1, std::chrono::seconds(5)));

  // Standing at the initial angles (0) before any command.
  const std::optional<ros2::JointState> first = TakeOne(robot_side, joint_states);
  ASSERT_TRUE(first.has_value());

  // Wire positions; with the directions the model's legs go to 0.4, 0.3, 0.2, 0.1 rad (all forward).
  const std::vector<double> target = {0.4, -0.3, 0.2, -0.1};
  std::vector<ros2::JointState> received;
  for (int i = 0; i < 125; ++i) {  // 2.5 s at 50 Hz, as a slow position controller would
    ASSERT_TRUE(commands.Write({{}, target}).ok());
    std::this_thread::sleep_for(milliseconds(20));
    TakeInto(joint_states, &received);
  }
  const Result<EmulatorStats> stats = emulator.Stop();
  ASSERT_TRUE(stats.ok()) << stats.message();
  EXPECT_EQ(stats->commands_rejected, 0);
  ASSERT_GT(received.size(), 100u);
  const ros2::JointState& last = received.back();
  EXPECT_EQ(last.name, (std::vector<std::string>{"fl", "fr", "rl", "rr"}));
  ASSERT_EQ(last.position.size(), 4u);
  ASSERT_EQ(last.velocity.size(), 4u);
  ASSERT_EQ(last.effort.size(), 4u);
  // The joints are position-controlled by a PD of finite stiffness under the robot's weight: at rest
  // they sit off the set-point by effort / kp, and position + effort / kp is the set-point itself.
  const double kp = ModelParams{}.kp_nm_per_rad;
  for (int leg = 0; leg < 4; ++leg) {
    EXPECT_NEAR(first->position[leg], 0.0, 0.02) << "joint " << leg << " did not start standing at 0";
    EXPECT_NEAR(last.position[leg], target[leg], 0.1) << "joint " << leg;
    EXPECT_NEAR(last.position[leg] + last.effort[leg] / kp, target[leg], 0.01) << "joint " << leg;
    EXPECT_NEAR(last.velocity[leg], 0.0, 0.05) << "joint " << leg << " is still moving";
  }
}

TEST(Emulator, BoundClockCommandedOverDdsMovesThePoseForwardAtAPlausibleHeight) {
  UseLoopbackDds();
  const BuehlerClock clock(BoundGait(2.0, 0.5, 1.0, -0.5));  // the paper's bound at 2 Hz
  EmulatorOptions options;
  for (int leg = 0; leg < kLegCount; ++leg) options.initial_angles_rad[leg] = clock.LegAngle(leg, 0.0);
  options.duration_s = 20.0;
  RunningEmulator emulator(154, options);
  ASSERT_TRUE(emulator.ok());
  wire::Participant robot_side(154, "");
  ros2::Ros2Writer<ros2::Float64MultiArray> commands(robot_side, "forward_position_controller/commands");
  ros2::Ros2Reader<ros2::PoseStamped> poses(robot_side, "vrpn_mocap/qrhex/pose");
  ASSERT_TRUE(commands.WaitForReaders(1, std::chrono::seconds(5)));

  // The robot agent's side: the clock at 500 Hz with absolute deadlines, for 4 s.
  constexpr double kRateHz = 500.0, kRunS = 4.0;
  std::vector<ros2::PoseStamped> received;
  const SteadyClock::time_point start = SteadyClock::now();
  int sent = 0;
  for (; sent < static_cast<int>(kRunS * kRateHz); ++sent) {
    const double t_s = sent / kRateHz;
    std::this_thread::sleep_until(start + std::chrono::microseconds(static_cast<long long>(t_s * 1e6)));
    ros2::Float64MultiArray command;
    for (int leg = 0; leg < kLegCount; ++leg) command.data.push_back(clock.LegAngle(leg, t_s));
    ASSERT_TRUE(commands.Write(command).ok());
    if (sent % 10 == 0) TakeInto(poses, &received);
  }
  std::this_thread::sleep_for(milliseconds(50));
  TakeInto(poses, &received);
  const Result<EmulatorStats> stats = emulator.Stop();
  ASSERT_TRUE(stats.ok()) << stats.message();
  EXPECT_GE(stats->commands_received, sent * 95 / 100);

  ASSERT_GT(received.size(), 300u);
  double z_min = 1e9, z_max = -1e9, pitch_max = 0.0;
  for (const ros2::PoseStamped& pose : received) {
    z_min = std::min(z_min, pose.pose.position.z);
    z_max = std::max(z_max, pose.pose.position.z);
    pitch_max = std::max(pitch_max, std::abs(PitchFromQuaternion(pose.pose.orientation)));
    EXPECT_EQ(pose.pose.position.y, 0.0);
    EXPECT_EQ(pose.pose.orientation.x, 0.0);
    EXPECT_EQ(pose.pose.orientation.z, 0.0);
    EXPECT_EQ(pose.header.frame_id, "world");
  }
  const double advance_m = received.back().pose.position.x - received.front().pose.position.x;
  const double elapsed_s = ros2::ToSeconds(received.back().header.stamp) - ros2::ToSeconds(received.front().header.stamp);
  std::cout << "bound over DDS: " << advance_m << " m in " << elapsed_s << " s (" << advance_m / elapsed_s
            << " m/s), z in [" << z_min << ", " << z_max << "] m, |pitch| <= " << pitch_max << " rad\n";
  EXPECT_GT(advance_m / elapsed_s, 0.1) << "the bound must carry the robot forward (+x)";
  EXPECT_LT(advance_m / elapsed_s, 2.0);
  EXPECT_GT(z_min, 0.02);
  EXPECT_LT(z_max, 0.4);
  // Flipped is past vertical. The bound's pitch stays within 0.5-0.7 rad on a quiet host (release and
  // debug); 1.36 rad was seen in a debug (ASan) run beside other tests, where the commands, sent in real
  // time by this thread, arrive with more jitter.
  EXPECT_LT(pitch_max, std::numbers::pi / 2) << "it must not flip";
}

// Arrival times (s since the first message) of one topic over a window.
struct Arrivals {
  std::vector<double> t_s;
  double Rate(double from_s, double to_s) const {
    const auto n = std::count_if(t_s.begin(), t_s.end(), [&](double t) { return t >= from_s && t < to_s; });
    return static_cast<double>(n) / (to_s - from_s);
  }
  // Standard deviation and maximum of the intervals between consecutive arrivals.
  std::pair<double, double> IntervalJitter() const {
    std::vector<double> dt;
    for (size_t i = 1; i < t_s.size(); ++i) dt.push_back(t_s[i] - t_s[i - 1]);
    double mean = 0.0, var = 0.0, max = 0.0;
    for (double d : dt) mean += d / static_cast<double>(dt.size());
    for (double d : dt) {
      var += (d - mean) * (d - mean) / static_cast<double>(dt.size());
      max = std::max(max, d);
    }
    return {std::sqrt(var), max};
  }
};

TEST(Emulator, PublishesJointStatesAndPosesAtTheConfiguredRates) {
  UseLoopbackDds();
  EmulatorOptions options;
  options.joint_state_rate_hz = 250.0;
  options.pose_rate_hz = 80.0;  // not a divisor of the loop rate: its own deadlines
  options.joint_state_topic = "qrhex/joint_states";
  options.pose_topic = "/mocap/qrhex/pose";
  options.duration_s = 20.0;
  RunningEmulator emulator(155, options);
  ASSERT_TRUE(emulator.ok());
  wire::Participant robot_side(155, "");
  // Deep histories, so that a test thread descheduled for a while loses nothing it should count.
  const ros2::Ros2QosProfile deep{true, 1000};
  ros2::Ros2Reader<ros2::JointState> joint_states(robot_side, "qrhex/joint_states", deep);
  ros2::Ros2Reader<ros2::PoseStamped> poses(robot_side, "mocap/qrhex/pose", deep);
  const auto match_deadline = SteadyClock::now() + std::chrono::seconds(5);
  while (joint_states.MatchedWriters() < 1 || poses.MatchedWriters() < 1) {
    ASSERT_LT(SteadyClock::now(), match_deadline) << "the emulator's writers were not discovered";
    std::this_thread::sleep_for(milliseconds(10));
  }

  wire::WaitSet waitset(robot_side);
  waitset.Attach(joint_states.condition());
  waitset.Attach(poses.condition());
  Arrivals joint_arrivals, pose_arrivals;
  std::vector<double> pose_stamps_s;
  const SteadyClock::time_point start = SteadyClock::now();
  const auto since_start = [&] { return std::chrono::duration<double>(SteadyClock::now() - start).count(); };
  while (since_start() < 2.6) {
    waitset.Wait(milliseconds(5));
    const double now_s = since_start();
    Result<std::vector<ros2::JointState>> js = joint_states.Take(256);
    Result<std::vector<ros2::PoseStamped>> ps = poses.Take(256);
    ASSERT_TRUE(js.ok() && ps.ok());
    for (size_t i = 0; i < js->size(); ++i) joint_arrivals.t_s.push_back(now_s);
    for (const ros2::PoseStamped& pose : *ps) {
      pose_arrivals.t_s.push_back(now_s);
      pose_stamps_s.push_back(ros2::ToSeconds(pose.header.stamp));
    }
  }
  const Result<EmulatorStats> stats = emulator.Stop();
  ASSERT_TRUE(stats.ok()) << stats.message();

  // A 2 s window after 0.3 s of warm-up.
  const double joint_rate = joint_arrivals.Rate(0.3, 2.3);
  const double pose_rate = pose_arrivals.Rate(0.3, 2.3);
  const auto [joint_jitter, joint_max_gap] = joint_arrivals.IntervalJitter();
  const auto [pose_jitter, pose_max_gap] = pose_arrivals.IntervalJitter();
  double stamp_step_min = 1e9, stamp_step_max = 0.0;
  for (size_t i = 1; i < pose_stamps_s.size(); ++i) {
    stamp_step_min = std::min(stamp_step_min, pose_stamps_s[i] - pose_stamps_s[i - 1]);
    stamp_step_max = std::max(stamp_step_max, pose_stamps_s[i] - pose_stamps_s[i - 1]);
  }
  std::cout << "joint_states: " << joint_rate << " Hz (configured 250), arrival interval std "
            << 1e3 * joint_jitter << " ms, max " << 1e3 * joint_max_gap << " ms\n"
            << "pose: " << pose_rate << " Hz (configured 80), arrival interval std " << 1e3 * pose_jitter
            << " ms, max " << 1e3 * pose_max_gap << " ms; stamp steps " << 1e3 * stamp_step_min << ".."
            << 1e3 * stamp_step_max << " ms\n"
            << "emulator wake-up lateness mean " << 1e3 * stats->mean_lateness_s << " ms, max "
            << 1e3 * stats->max_lateness_s << " ms, overruns " << stats->overruns << "\n";
  EXPECT_NEAR(joint_rate, 250.0, 25.0);
  EXPECT_NEAR(pose_rate, 80.0, 8.0);
  EXPECT_EQ(stats->write_failures, 0);
}

TEST(Emulator, RecordsTheNoiseFreeGroundTruthOfEveryPublishedPose) {
  UseLoopbackDds();
  EmulatorOptions options;
  options.duration_s = 1.5;
  options.pose_noise_m = 0.002;
  options.pose_y_m = 0.75;
  options.record_path = testing::TempDir() + "emulator_record_test.csv";
  RunningEmulator emulator(156, options);
  ASSERT_TRUE(emulator.ok());
  wire::Participant robot_side(156, "");
  ros2::Ros2Reader<ros2::PoseStamped> poses(robot_side, "vrpn_mocap/qrhex/pose", ros2::Ros2QosProfile{true, 1000});
  std::vector<ros2::PoseStamped> received;
  const SteadyClock::time_point start = SteadyClock::now();
  while (SteadyClock::now() - start < std::chrono::milliseconds(1800)) {
    std::this_thread::sleep_for(milliseconds(20));
    TakeInto(poses, &received);
  }
  const Result<EmulatorStats> stats = emulator.Stop();
  ASSERT_TRUE(stats.ok()) << stats.message();
  EXPECT_EQ(stats->poses_published, 150);  // 1.5 s at 100 Hz, deadlines 0, 10 ms, ..., 1490 ms

  std::ifstream file(options.record_path);
  std::string line;
  ASSERT_TRUE(std::getline(file, line));
  EXPECT_EQ(line, "t_s,x_m,z_m,pitch_rad,energy_j");
  std::map<long long, double> z_by_stamp_us;
  while (std::getline(file, line)) {
    std::istringstream row(line);
    double t_s = 0, x_m = 0, z_m = 0, pitch_rad = 0;
    char comma = 0;
    ASSERT_TRUE(row >> t_s >> comma >> x_m >> comma >> z_m >> comma >> pitch_rad) << line;
    z_by_stamp_us[std::llround(t_s * 1e6)] = z_m;
  }
  EXPECT_EQ(static_cast<std::int64_t>(z_by_stamp_us.size()), stats->poses_published);

  // Every received pose has its row (same stamp); they differ by the 2 mm noise only.
  ASSERT_GT(received.size(), 100u);
  double sum_sq = 0.0;
  for (const ros2::PoseStamped& pose : received) {
    const auto row = z_by_stamp_us.find(std::llround(ros2::ToSeconds(pose.header.stamp) * 1e6));
    ASSERT_NE(row, z_by_stamp_us.end()) << "no record row for a published pose";
    const double diff = pose.pose.position.z - row->second;
    EXPECT_LT(std::abs(diff), 0.012);
    sum_sq += diff * diff;
    EXPECT_NEAR(pose.pose.position.y, 0.75, 0.012);
  }
  const double rms = std::sqrt(sum_sq / static_cast<double>(received.size()));
  EXPECT_GT(rms, 0.001);
  EXPECT_LT(rms, 0.003);
  std::remove(options.record_path.c_str());
}

// The IMU: at rest it reads gravity up the body's z axis; when every leg is commanded forward the body
// sinks, and the world-vertical acceleration the messages give, integrated twice, is the height change
// the noise-free record shows. Noise-free, so the check is of the physics and frames, not of the noise.
TEST(Emulator, PublishesAnImuWhoseVerticalAccelerationIntegratesToTheRecordedHeightChange) {
  UseLoopbackDds();
  EmulatorOptions options;
  options.duration_s = 3.0;
  options.imu_topic = "imu/data";
  options.imu_rate_hz = 500.0;
  options.imu_noise = ImuNoise{0, 0, 0, 0, 0, 0, 0, 0};
  options.record_path = testing::TempDir() + "emulator_imu_record_test.csv";
  RunningEmulator emulator(161, options);
  ASSERT_TRUE(emulator.ok());
  wire::Participant robot_side(161, "");
  ros2::Ros2Writer<ros2::Float64MultiArray> commands(robot_side, "forward_position_controller/commands");
  ros2::Ros2Reader<ros2::Imu> imu(robot_side, "imu/data", ros2::Ros2QosProfile{true, 2000});
  EXPECT_EQ(RegisteredTypeName(imu.get()), "sensor_msgs::msg::dds_::Imu_");
  ASSERT_TRUE(commands.WaitForReaders(1, std::chrono::seconds(5)));
  std::vector<ros2::Imu> received;
  const SteadyClock::time_point start = SteadyClock::now();
  while (SteadyClock::now() - start < std::chrono::milliseconds(3300)) {
    if (SteadyClock::now() - start > std::chrono::milliseconds(800)) {
      ASSERT_TRUE(commands.Write({{}, {0.6, 0.6, 0.6, 0.6}}).ok());
    }
    std::this_thread::sleep_for(milliseconds(20));
    TakeInto(imu, &received);
  }
  const Result<EmulatorStats> stats = emulator.Stop();
  ASSERT_TRUE(stats.ok()) << stats.message();
  // 3 s at 500 Hz; a loaded host may skip a deadline (an overrun), as a real driver would.
  EXPECT_LE(stats->imu_published, 1500);
  EXPECT_GE(stats->imu_published + stats->overruns, 1500);
  EXPECT_GT(stats->imu_published, 1350);
  ASSERT_GT(received.size(), 1000u);

  // The ground truth height at each recorded pose stamp.
  std::ifstream file(options.record_path);
  std::string line;
  ASSERT_TRUE(std::getline(file, line));
  std::map<long long, double> z_by_stamp_us;
  while (std::getline(file, line)) {
    std::istringstream row(line);
    double t_s = 0, x_m = 0, z_m = 0;
    char comma = 0;
    ASSERT_TRUE(row >> t_s >> comma >> x_m >> comma >> z_m) << line;
    z_by_stamp_us[std::llround(t_s * 1e6)] = z_m;
  }
  std::remove(options.record_path.c_str());

  // Standing (the first reading received, before the legs move): gravity along the body's z, turned by
  // the pitch it stands at, up to the settled model's residual sway.
  const ros2::Imu& first = received.front();
  EXPECT_EQ(first.header.frame_id, "imu_link");
  EXPECT_NEAR(std::hypot(first.linear_acceleration.x, first.linear_acceleration.z), kStandardGravity, 0.1);
  EXPECT_EQ(first.linear_acceleration.y, 0.0);
  EXPECT_NEAR(first.angular_velocity.y, 0.0, 0.05);

  // Integrate the world-vertical acceleration from the first reading on the pose grid (its velocity from
  // the record's neighbouring rows) and compare with the record's height change at every later row.
  const auto us_of = [](const ros2::Imu& m) { return std::llround(ros2::ToSeconds(m.header.stamp) * 1e6); };
  // (The first reading with record rows at it and 10 ms either side: a loaded host may skip a deadline.)
  const auto has_rows = [&](long long us) {
    return z_by_stamp_us.count(us) && z_by_stamp_us.count(us - 10000) && z_by_stamp_us.count(us + 10000);
  };
  std::size_t begin = 0;
  while (begin < received.size() && !has_rows(us_of(received[begin]))) ++begin;
  ASSERT_LT(begin + 1000, received.size()) << "no IMU stamp on the pose grid";
  const long long first_us = us_of(received[begin]);
  double v = (z_by_stamp_us.at(first_us + 10000) - z_by_stamp_us.at(first_us - 10000)) / 0.02;
  double dz = 0.0, z_change = 0.0, sunk = 0.0;
  int compared = 0;
  for (std::size_t k = begin + 1; k < received.size(); ++k) {
    const double dt = ros2::ToSeconds(received[k].header.stamp) - ros2::ToSeconds(received[k - 1].header.stamp);
    const double periods = std::round(dt / 0.002);
    ASSERT_GE(periods, 1.0);
    ASSERT_NEAR(dt, 0.002 * periods, 1e-6) << "IMU stamps are on a 2 ms grid";
    const ros2::Imu& m = received[k];
    Result<double> a = VerticalAcceleration({m.orientation.w, m.orientation.x, m.orientation.y, m.orientation.z},
                                            {m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z});
    ASSERT_TRUE(a.ok()) << a.message();
    v += *a * dt;   // exact: the emulator's acceleration is the velocity change over the period
    dz += v * dt;   // the height from the velocities at the end of each period
    if (const auto row = z_by_stamp_us.find(us_of(m)); row != z_by_stamp_us.end()) {
      z_change = row->second - z_by_stamp_us.at(first_us);
      EXPECT_NEAR(dz, z_change, 2e-3 + 0.02 * std::abs(z_change)) << "at " << us_of(m) * 1e-6 << " s";
      sunk = std::min(sunk, z_change);
      ++compared;
    }
  }
  EXPECT_GT(compared, 200);
  std::cout << "IMU: " << received.size() << " readings; the body sank " << -sunk << " m; at the end the double integral "
            << dz << " m against the record's " << z_change << " m\n";
  EXPECT_LT(sunk, -0.005) << "the legs moving forward must lower the body";
}

TEST(Emulator, RejectsCommandsWithTheWrongNumberOfJointsOrNonFiniteValues) {
  UseLoopbackDds();
  EmulatorOptions options;
  options.duration_s = 10.0;
  RunningEmulator emulator(157, options);
  ASSERT_TRUE(emulator.ok());
  wire::Participant robot_side(157, "");
  ros2::Ros2Writer<ros2::Float64MultiArray> commands(robot_side, "forward_position_controller/commands");
  ros2::Ros2Reader<ros2::JointState> joint_states(robot_side, "joint_states");
  ASSERT_TRUE(commands.WaitForReaders(1, std::chrono::seconds(5)));
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(commands.Write({{}, {1.0, 1.0, 1.0}}).ok());
    ASSERT_TRUE(commands.Write({{}, {1.0, 1.0, 1.0, std::nan("")}}).ok());
    std::this_thread::sleep_for(milliseconds(25));
  }
  std::vector<ros2::JointState> received;
  TakeInto(joint_states, &received);
  const Result<EmulatorStats> stats = emulator.Stop();
  ASSERT_TRUE(stats.ok()) << stats.message();
  EXPECT_EQ(stats->commands_received, 40);
  EXPECT_EQ(stats->commands_rejected, 40);
  ASSERT_FALSE(received.empty());
  for (int leg = 0; leg < kLegCount; ++leg)
    EXPECT_NEAR(received.back().position[leg], 0.0, 0.03) << "joint " << leg << " followed a rejected command";
}

}  // namespace
}  // namespace gaitopt::sim
