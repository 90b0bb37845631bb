// The ROS 2 motion-capture back ends without DDS: each robot config selects its back end, topic and
// frames (or is refused with a message naming the field), and each message kind gives the body's frames
// the config selects, stamped as the bridge stamped them, with occluded bodies marked invalid.
#include "robot-agent/ros2_backends.h"
#include "robot-agent/robot_config.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

namespace gaitopt::robot {
namespace {

namespace ros2 = wire::ros2;

constexpr const char* kJoints =
    R"("motors": {"joints": [{"name": "a"}, {"name": "b"}, {"name": "c"}, {"name": "d"}]})";

Result<MocapConfig> MocapOf(const std::string& mocap) {
  Result<RobotConfig> config = ParseRobotConfig(std::string("{") + kJoints + ", \"mocap\": " + mocap + "}");
  if (!config.ok()) return config.status();
  return config->mocap;
}

std::string ErrorOf(const std::string& mocap) {
  Result<MocapConfig> config = MocapOf(mocap);
  return config.ok() ? "(parsed)" : config.message();
}

TEST(Ros2MocapConfig, EachBackendTakesItsBridgesUsualTopic) {
  const struct {
    const char* json;
    MocapBackend backend;
    const char* topic;
  } cases[] = {
      {R"({"backend": "ros2-pose"})", MocapBackend::kRos2Pose, "vrpn_mocap/qrhex/pose"},
      {R"({"backend": "ros2-transform"})", MocapBackend::kRos2Transform, "vicon/qrhex/qrhex"},
      {R"({"backend": "ros2-tf", "frame_id": "world", "child_frame_id": "qrhex"})", MocapBackend::kRos2Tf, "tf"},
      {R"({"backend": "ros2-odometry"})", MocapBackend::kRos2Odometry, "odom"},
      {R"({"backend": "ros2-rigid-bodies", "rigid_body": "qrhex"})", MocapBackend::kRos2RigidBodies, "rigid_bodies"},
      {R"({"backend": "ros2-rigid-bodies", "rigid_body": "qrhex", "topic": "mocap/rigid_bodies"})",
       MocapBackend::kRos2RigidBodies, "mocap/rigid_bodies"},
  };
  for (const auto& c : cases) {
    Result<MocapConfig> config = MocapOf(c.json);
    ASSERT_TRUE(config.ok()) << c.json << ": " << config.message();
    EXPECT_EQ(config->backend, c.backend) << c.json;
    EXPECT_EQ(config->topic, c.topic) << c.json;
  }
}

TEST(Ros2MocapConfig, FramesLoseTheirLeadingSlash) {
  Result<MocapConfig> config = MocapOf(R"({"backend": "ros2-tf", "frame_id": "/world", "child_frame_id": "/qrhex"})");
  ASSERT_TRUE(config.ok()) << config.message();
  EXPECT_EQ(config->frame_id, "world");
  EXPECT_EQ(config->child_frame_id, "qrhex");
}

TEST(Ros2MocapConfig, MissingFramesBodiesAndUnknownBackendsAreNamed) {
  EXPECT_NE(ErrorOf(R"({"backend": "ros2-tf", "frame_id": "world"})").find("mocap.frame_id and mocap.child_frame_id are required"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"backend": "ros2-rigid-bodies"})").find("mocap.rigid_body is required"), std::string::npos);
  const std::string unknown = ErrorOf(R"({"backend": "optitrack"})");
  EXPECT_NE(unknown.find("mocap.backend must be one of"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("\"ros2-rigid-bodies\""), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("got \"optitrack\""), std::string::npos) << unknown;
  EXPECT_NE(ErrorOf(R"({"backend": "ros2-odometry", "topic": ""})").find("mocap.topic must not be empty"), std::string::npos);
  EXPECT_NE(ErrorOf(R"({"backend": "ros2-pose", "rigid_body": 3})").find("mocap.rigid_body must be a string"),
            std::string::npos);
}

ros2::TransformStamped Transform(const std::string& parent, const std::string& child, double x) {
  ros2::TransformStamped t;
  t.header = {{100, 5}, parent};
  t.child_frame_id = child;
  t.transform.translation = {x, 0.5, 0.15};
  t.transform.rotation = {0.0, -0.0998334166, 0.0, 0.9950041653};  // 0.2 rad nose up
  return t;
}

MocapConfig Tf(const std::string& parent, const std::string& child) {
  MocapConfig config;
  config.backend = MocapBackend::kRos2Tf;
  config.frame_id = parent;
  config.child_frame_id = child;
  return config;
}

TEST(Ros2MocapFrames, TfGivesTheConfiguredFramePairOnly) {
  ros2::TFMessage msg;
  msg.transforms = {Transform("world", "camera", 9.0), Transform("/world", "/qrhex", 1.25),
                    Transform("qrhex", "world", 7.0), Transform("map", "qrhex", 8.0)};
  const std::vector<MocapSample> frames = FramesFrom(msg, Tf("world", "qrhex"), 0);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_TRUE(frames[0].valid);
  EXPECT_EQ(frames[0].x_m, 1.25);
  EXPECT_EQ(frames[0].y_m, 0.5);
  EXPECT_EQ(frames[0].z_m, 0.15);
  EXPECT_DOUBLE_EQ(frames[0].stamp_unix_s, 100.000000005);
  EXPECT_NEAR(AttitudeOf(frames[0]).pitch_rad, -0.2, 1e-9);  // about +y, as ZYX angles report it
  EXPECT_TRUE(FramesFrom(msg, Tf("world", "other"), 0).empty());
}

TEST(Ros2MocapFrames, ZeroStampsTakeTheDdsSourceTime) {
  ros2::TransformStamped t = Transform("world", "qrhex", 1.0);
  t.header.stamp = {0, 0};
  MocapConfig config;
  config.backend = MocapBackend::kRos2Transform;
  const std::vector<MocapSample> frames = FramesFrom(t, config, 1'797'480'000'250'000'000LL);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_DOUBLE_EQ(frames[0].stamp_unix_s, 1797480000.25);
}

TEST(Ros2MocapFrames, TransformAndOdometryFilterByTheFramesConfigured) {
  MocapConfig any;
  any.backend = MocapBackend::kRos2Transform;
  EXPECT_EQ(FramesFrom(Transform("vicon/world", "qrhex", 1.0), any, 0).size(), 1u);
  MocapConfig child = any;
  child.child_frame_id = "qrhex";
  EXPECT_EQ(FramesFrom(Transform("vicon/world", "/qrhex", 1.0), child, 0).size(), 1u);
  EXPECT_TRUE(FramesFrom(Transform("vicon/world", "table", 1.0), child, 0).empty());

  ros2::Odometry odometry;
  odometry.header = {{200, 0}, "odom"};
  odometry.child_frame_id = "base_link";
  odometry.pose.pose = {{2.0, -0.25, 0.14}, {0.0, 0.0, 0.0, 1.0}};
  odometry.twist.twist.linear.x = 0.8;
  MocapConfig odom;
  odom.backend = MocapBackend::kRos2Odometry;
  const std::vector<MocapSample> frames = FramesFrom(odometry, odom, 0);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].x_m, 2.0);
  EXPECT_EQ(frames[0].y_m, -0.25);
  EXPECT_EQ(frames[0].z_m, 0.14);
  EXPECT_EQ(frames[0].stamp_unix_s, 200.0);
  odom.frame_id = "map";
  EXPECT_TRUE(FramesFrom(odometry, odom, 0).empty());
}

TEST(Ros2MocapFrames, RigidBodiesPickTheBodyByNameAndMarkAMissingOneOccluded) {
  ros2::RigidBodies msg;
  msg.header = {{300, 0}, "world"};
  ros2::RigidBody table, robot;
  table.rigid_body_name = "table";
  table.pose.position = {5.0, 5.0, 0.7};
  robot.rigid_body_name = "qrhex";
  robot.pose.position = {1.0, 0.0, 0.145};
  msg.rigidbodies = {table, robot};
  MocapConfig config;
  config.backend = MocapBackend::kRos2RigidBodies;
  config.rigid_body = "qrhex";
  std::vector<MocapSample> frames = FramesFrom(msg, config, 0);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_TRUE(frames[0].valid);
  EXPECT_EQ(frames[0].x_m, 1.0);
  EXPECT_EQ(frames[0].z_m, 0.145);

  msg.rigidbodies = {table};
  frames = FramesFrom(msg, config, 0);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_FALSE(frames[0].valid);
  EXPECT_EQ(frames[0].stamp_unix_s, 300.0);

  robot.pose.position.z = std::numeric_limits<double>::quiet_NaN();
  msg.rigidbodies = {robot};
  frames = FramesFrom(msg, config, 0);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_FALSE(frames[0].valid);
}

TEST(Ros2MocapFrames, AnOrientationThatIsNotFiniteIsOccluded) {
  ros2::PoseStamped pose;
  pose.pose.orientation.x = std::numeric_limits<double>::quiet_NaN();
  const std::vector<MocapSample> frames = FramesFrom(pose, MocapConfig{}, 0);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_FALSE(frames[0].valid);
}

TEST(Ros2Battery, ReadingsCarryTheStampVoltageAndCurrentAndUnmeasuredOnesAreDropped) {
  wire::ros2::BatteryState msg;
  msg.header.stamp = {1797480003, 500000000};
  msg.voltage = 16.25f;
  msg.current = -3.5f;
  std::optional<PowerSample> reading = PowerSampleFrom(msg, 7);
  ASSERT_TRUE(reading.has_value());
  EXPECT_DOUBLE_EQ(reading->stamp_unix_s, 1797480003.5);
  EXPECT_DOUBLE_EQ(reading->drawn_w(), 16.25 * 3.5);
  msg.header.stamp = {0, 0};
  EXPECT_DOUBLE_EQ(PowerSampleFrom(msg, 2'500'000'000)->stamp_unix_s, 2.5);  // the DDS source time
  msg.current = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(PowerSampleFrom(msg, 7).has_value());
}

TEST(Ros2Imu, ReadingsCarryTheOrientationAndSpecificForceOfOrientedMessages) {
  wire::ros2::Imu msg;
  msg.header.stamp = {1797480003, 250000000};
  msg.orientation = {0.1, -0.2, 0.3, 0.9};  // x, y, z, w
  msg.linear_acceleration = {0.5, -0.25, 9.9};
  std::optional<ImuReading> reading = ImuReadingFrom(msg, 7);
  ASSERT_TRUE(reading.has_value());
  EXPECT_DOUBLE_EQ(reading->stamp_unix_s, 1797480003.25);
  EXPECT_EQ(reading->orientation.w, 0.9);
  EXPECT_EQ(reading->orientation.x, 0.1);
  EXPECT_EQ(reading->orientation.z, 0.3);
  EXPECT_EQ(reading->specific_force.y, -0.25);
  EXPECT_EQ(reading->specific_force.z, 9.9);
  msg.angular_velocity = {0.01, -2.5, 0.3};
  reading = ImuReadingFrom(msg, 7);
  EXPECT_TRUE(reading->has_angular_velocity);
  EXPECT_EQ(reading->angular_velocity.y, -2.5);
  EXPECT_EQ(reading->angular_velocity.z, 0.3);
  wire::ros2::Imu no_gyro = msg;  // a driver without a gyroscope marks its rate unknown
  no_gyro.angular_velocity_covariance[0] = -1.0;
  EXPECT_FALSE(ImuReadingFrom(no_gyro, 7)->has_angular_velocity);
  no_gyro = msg;  // a rate that is not a number is no rate, though the reading keeps its acceleration
  no_gyro.angular_velocity.x = std::numeric_limits<double>::quiet_NaN();
  ASSERT_TRUE(ImuReadingFrom(no_gyro, 7).has_value());
  EXPECT_FALSE(ImuReadingFrom(no_gyro, 7)->has_angular_velocity);
  msg.header.stamp = {0, 0};
  EXPECT_DOUBLE_EQ(ImuReadingFrom(msg, 2'500'000'000)->stamp_unix_s, 2.5);  // the DDS source time
  // A raw driver marks the orientation it does not estimate; an acceleration may be missing too.
  wire::ros2::Imu raw = msg;
  raw.orientation_covariance[0] = -1.0;
  EXPECT_FALSE(ImuReadingFrom(raw, 7).has_value());
  raw = msg;
  raw.linear_acceleration_covariance[0] = -1.0;
  EXPECT_FALSE(ImuReadingFrom(raw, 7).has_value());
  raw = msg;
  raw.linear_acceleration.z = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(ImuReadingFrom(raw, 7).has_value());
  raw = msg;
  raw.orientation = {0.0, 0.0, 0.0, 0.0};  // not a rotation: it would read as level
  EXPECT_FALSE(ImuReadingFrom(raw, 7).has_value());
}

}  // namespace
}  // namespace gaitopt::robot
