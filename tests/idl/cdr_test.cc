// Tests of one sample as bytes: what EncodeSample writes decodes back to the same message, in either byte
// order, and bytes that are not a valid sample are refused with a reason rather than read past their end;
// ROS 2 messages give the bytes tests/golden/make_ros2_cdr_golden.py writes from their .msg definitions.
#include "idl/cdr.h"
#include "idl/messages.h"
#include "idl/ros2_messages.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <limits>
#include <string>

namespace gaitopt::wire {
namespace {

TrialResultMsg SomeResult() {
  TrialResultMsg result;
  result.agent_id = "sim-1";
  result.trial_id = 42;
  result.lease_token = 0x1234567890abcdefULL;
  result.study = "qrhex";
  result.outcome.kind = OutcomeKind::kCompleted;
  result.outcome.trace = Trace{100.0, {0.0, 0.01, 0.02}, {0.1, 0.11, 0.12}, {0.0, 0.001, 0.002}, {0.0, 0.0, 0.0}};
  result.outcome.energy_j = 12.5;
  result.outcome.mass_kg = 7.0;
  return result;
}

TEST(CdrSample, TrialResultRoundTrips) {
  const TrialResultMsg sent = SomeResult();
  const std::string bytes = EncodeSample(sent);
  ASSERT_GE(bytes.size(), 4u);
  EXPECT_EQ(bytes.substr(0, 4), std::string("\x00\x01\x00\x00", 4));  // little-endian plain CDR
  Result<TrialResultMsg> got = DecodeSample<TrialResultMsg>(bytes);
  ASSERT_TRUE(got.ok()) << got.message();
  EXPECT_EQ(got->agent_id, sent.agent_id);
  EXPECT_EQ(got->trial_id, sent.trial_id);
  EXPECT_EQ(got->lease_token, sent.lease_token);
  EXPECT_EQ(got->study, sent.study);
  EXPECT_EQ(got->outcome.trace.t_s, sent.outcome.trace.t_s);
  EXPECT_EQ(got->outcome.trace.z_m, sent.outcome.trace.z_m);
  EXPECT_EQ(got->outcome.energy_j, sent.outcome.energy_j);
}

// A big-endian writer's sample: the same bytes with each value swapped and identifier CDR_BE.
TEST(CdrSample, BigEndianSampleDecodes) {
  const WorkRequestMsg sent{"robot-7", "study-a", 9, AgentKind::kRobot};
  std::string bytes = EncodeSample(sent);
  // agent_id: uint32 length 8 then "robot-7\0"; make it big-endian by hand for this one struct.
  std::string big = std::string("\x00\x00\x00\x00", 4);
  const auto u32 = [](std::uint32_t v) {
    return std::string{static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8), static_cast<char>(v)};
  };
  big += u32(8) + std::string("robot-7\0", 8) + u32(8) + std::string("study-a\0", 8);
  big += u32(0) + u32(9) + u32(static_cast<std::uint32_t>(AgentKind::kRobot));  // uint64 9, then the enum
  Result<WorkRequestMsg> got = DecodeSample<WorkRequestMsg>(big);
  ASSERT_TRUE(got.ok()) << got.message();
  EXPECT_EQ(got->agent_id, "robot-7");
  EXPECT_EQ(got->study, "study-a");
  EXPECT_EQ(got->request_seq, 9u);
  EXPECT_EQ(got->kind, AgentKind::kRobot);
  EXPECT_EQ(DecodeSample<WorkRequestMsg>(bytes)->agent_id, "robot-7");
}

TEST(CdrSample, TruncatedAndForeignBytesAreRefused) {
  const std::string bytes = EncodeSample(SomeResult());
  for (std::size_t cut : {0u, 3u, 4u, 10u}) {
    Result<TrialResultMsg> got = DecodeSample<TrialResultMsg>(bytes.substr(0, cut));
    EXPECT_FALSE(got.ok()) << cut;
  }
  EXPECT_FALSE(DecodeSample<TrialResultMsg>(bytes.substr(0, bytes.size() - 9)).ok());
  EXPECT_EQ(DecodeSample<TrialResultMsg>(std::string("\x00\x02\x00\x00xxxx", 8)).message(),
            "sample has encapsulation identifier 2, not plain CDR or XCDR2");
  // A sequence length far beyond the bytes that follow.
  std::string lying = bytes;
  lying[4] = '\xff';
  lying[5] = '\xff';
  lying[6] = '\xff';
  lying[7] = '\x7f';
  Result<TrialResultMsg> got = DecodeSample<TrialResultMsg>(lying);
  ASSERT_FALSE(got.ok());
  EXPECT_EQ(got.message(), "sample is not a valid gaitopt::wire::TrialResult in CDR");
}

TEST(CdrSample, Ros2PoseStampedRoundTrips) {
  ros2::PoseStamped sent;
  sent.header.frame_id = "world";
  sent.header.stamp = {12, 500};
  sent.pose.position = {1.0, 2.0, 0.3};
  Result<ros2::PoseStamped> got = ros2::DecodeSample<ros2::PoseStamped>(ros2::EncodeSample(sent));
  ASSERT_TRUE(got.ok()) << got.message();
  EXPECT_EQ(got->header.frame_id, "world");
  EXPECT_EQ(got->header.stamp.sec, 12);
  EXPECT_EQ(got->pose.position.z, 0.3);
}


// The golden file's hex (tests/golden/make_ros2_cdr_golden.py), as bytes.
std::string GoldenSample(const std::string& key) {
  std::ifstream in(std::string(GAITOPT_GOLDEN_DIR) + "/ros2_cdr_golden.json");
  const nlohmann::json golden = in ? nlohmann::json::parse(in, nullptr, false) : nlohmann::json();
  if (!golden.is_object() || !golden.contains(key)) return "";
  const std::string hex = golden[key].get<std::string>();
  std::string bytes;
  for (std::size_t i = 0; i + 1 < hex.size(); i += 2) bytes.push_back(static_cast<char>(std::stoi(hex.substr(i, 2), nullptr, 16)));
  return bytes;
}

ros2::TransformStamped GoldenTransform() {  // TRANSFORM of the golden script
  ros2::TransformStamped t;
  t.header = {{1797480000, 250000000}, "vicon/world"};
  t.child_frame_id = "qrhex";
  t.transform.translation = {1.25, -0.5, 0.1444};
  t.transform.rotation = {0.0, -0.0998334166, 0.0, 0.9950041653};
  return t;
}

void ExpectTransform(const ros2::TransformStamped& got, const ros2::TransformStamped& want) {
  EXPECT_EQ(got.header.stamp.sec, want.header.stamp.sec);
  EXPECT_EQ(got.header.stamp.nanosec, want.header.stamp.nanosec);
  EXPECT_EQ(got.header.frame_id, want.header.frame_id);
  EXPECT_EQ(got.child_frame_id, want.child_frame_id);
  EXPECT_EQ(got.transform.translation.y, want.transform.translation.y);
  EXPECT_EQ(got.transform.rotation.y, want.transform.rotation.y);
  EXPECT_EQ(got.transform.rotation.w, want.transform.rotation.w);
}

TEST(CdrSample, Ros2TransformStampedHasRosWireBytes) {
  const std::string golden = GoldenSample("transform_stamped");
  ASSERT_FALSE(golden.empty()) << "cannot read ros2_cdr_golden.json";
  EXPECT_EQ(ros2::EncodeSample(GoldenTransform()), golden);
  Result<ros2::TransformStamped> got = ros2::DecodeSample<ros2::TransformStamped>(golden);
  ASSERT_TRUE(got.ok()) << got.message();
  ExpectTransform(*got, GoldenTransform());
}

TEST(CdrSample, Ros2TfMessageHasRosWireBytes) {
  ros2::TFMessage sent;
  ros2::TransformStamped other;
  other.header = {{1797480000, 250000000}, "map"};
  other.child_frame_id = "odom";
  sent.transforms = {other, GoldenTransform()};
  const std::string golden = GoldenSample("tf_message");
  ASSERT_FALSE(golden.empty());
  EXPECT_EQ(ros2::EncodeSample(sent), golden);
  Result<ros2::TFMessage> got = ros2::DecodeSample<ros2::TFMessage>(golden);
  ASSERT_TRUE(got.ok()) << got.message();
  ASSERT_EQ(got->transforms.size(), 2u);
  ExpectTransform(got->transforms[0], other);
  ExpectTransform(got->transforms[1], GoldenTransform());
}

TEST(CdrSample, Ros2OdometryHasRosWireBytes) {
  ros2::Odometry sent;
  sent.header = {{1797480001, 5}, "odom"};
  sent.child_frame_id = "base_link";
  sent.pose.pose = {{2.0, 0.25, 0.15}, {0.0, 0.0, 0.38268343236, 0.92387953251}};
  for (int k = 0; k < 36; ++k) {
    sent.pose.covariance[static_cast<std::size_t>(k)] = 0.01 * k;
    sent.twist.covariance[static_cast<std::size_t>(k)] = -0.5 * k;
  }
  sent.twist.twist = {{0.8, 0.0, -0.01}, {0.0, 0.1, 0.0}};
  const std::string golden = GoldenSample("odometry");
  ASSERT_FALSE(golden.empty());
  EXPECT_EQ(ros2::EncodeSample(sent), golden);
  Result<ros2::Odometry> got = ros2::DecodeSample<ros2::Odometry>(golden);
  ASSERT_TRUE(got.ok()) << got.message();
  EXPECT_EQ(got->child_frame_id, "base_link");
  EXPECT_EQ(got->pose.pose.orientation.z, 0.38268343236);
  EXPECT_EQ(got->pose.covariance[35], 0.01 * 35);
  EXPECT_EQ(got->twist.twist.linear.x, 0.8);
  EXPECT_EQ(got->twist.twist.angular.y, 0.1);
  EXPECT_EQ(got->twist.covariance[1], -0.5);
}

TEST(CdrSample, Ros2RigidBodiesHasRosWireBytes) {
  ros2::RigidBodies sent;
  sent.header = {{1797480002, 999999999}, "world"};
  sent.frame_number = 41;
  ros2::RigidBody table;
  table.rigid_body_name = "table";
  table.pose = {{3.0, 3.0, 0.7}, {}};
  ros2::RigidBody body;
  body.rigid_body_name = "qrhex";
  body.markers = {{0, 0, "nose", {1.5, 0.0, 0.2}}, {1, 7, "", {1.0, 0.1, 0.2}}};
  body.pose = {{1.25, 0.0, 0.1444}, {0.0, -0.0998334166, 0.0, 0.9950041653}};
  sent.rigidbodies = {table, body};
  const std::string golden = GoldenSample("rigid_bodies");
  ASSERT_FALSE(golden.empty());
  EXPECT_EQ(ros2::EncodeSample(sent), golden);
  Result<ros2::RigidBodies> got = ros2::DecodeSample<ros2::RigidBodies>(golden);
  ASSERT_TRUE(got.ok()) << got.message();
  EXPECT_EQ(got->frame_number, 41u);
  ASSERT_EQ(got->rigidbodies.size(), 2u);
  EXPECT_EQ(got->rigidbodies[0].rigid_body_name, "table");
  EXPECT_TRUE(got->rigidbodies[0].markers.empty());
  EXPECT_EQ(got->rigidbodies[1].rigid_body_name, "qrhex");
  ASSERT_EQ(got->rigidbodies[1].markers.size(), 2u);
  EXPECT_EQ(got->rigidbodies[1].markers[0].marker_name, "nose");
  EXPECT_EQ(got->rigidbodies[1].markers[1].id_type, 1);
  EXPECT_EQ(got->rigidbodies[1].markers[1].marker_index, 7);
  EXPECT_EQ(got->rigidbodies[1].pose.position.z, 0.1444);
}

TEST(CdrSample, Ros2BatteryStateHasRosWireBytes) {
  ros2::BatteryState sent;
  sent.header = {{1797480003, 125000000}, "battery"};
  sent.voltage = 16.25f;
  sent.temperature = std::numeric_limits<float>::quiet_NaN();  // unmeasured
  sent.current = -3.5f;
  sent.charge = 4.75f;
  sent.capacity = 5.0f;
  sent.design_capacity = 5.2f;
  sent.percentage = 0.875f;
  sent.power_supply_status = 2;
  sent.power_supply_health = 1;
  sent.power_supply_technology = 3;
  sent.present = true;
  sent.cell_voltage = {4.0625f, 4.0625f, 4.0625f, 4.0625f};
  sent.location = "body";
  sent.serial_number = "QRHEX-4S-0042";
  const std::string golden = GoldenSample("battery_state");
  ASSERT_FALSE(golden.empty());
  EXPECT_EQ(ros2::EncodeSample(sent), golden);
  Result<ros2::BatteryState> got = ros2::DecodeSample<ros2::BatteryState>(golden);
  ASSERT_TRUE(got.ok()) << got.message();
  EXPECT_EQ(got->voltage, 16.25f);
  EXPECT_TRUE(std::isnan(got->temperature));
  EXPECT_EQ(got->current, -3.5f);
  EXPECT_EQ(got->design_capacity, 5.2f);
  EXPECT_EQ(got->power_supply_technology, 3);
  EXPECT_TRUE(got->present);
  EXPECT_EQ(got->cell_voltage, (std::vector<float>{4.0625f, 4.0625f, 4.0625f, 4.0625f}));
  EXPECT_TRUE(got->cell_temperature.empty());
  EXPECT_EQ(got->serial_number, "QRHEX-4S-0042");
  EXPECT_STREQ(ros2::DdsTypeName<ros2::BatteryState>(), "sensor_msgs::msg::dds_::BatteryState_");
}

TEST(CdrSample, Ros2ImuHasRosWireBytes) {
  ros2::Imu sent;
  sent.header = {{1797480004, 2500000}, "imu_link"};
  sent.orientation = {0.0087265, -0.0261769, 0.0, 0.9996192};
  sent.orientation_covariance = {1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 1e-4};
  sent.angular_velocity = {0.01, -0.25, 0.002};
  sent.angular_velocity_covariance = {-1.0, 0, 0, 0, 0, 0, 0, 0, 0};
  sent.linear_acceleration = {0.51, -0.03, 9.91};
  for (std::size_t k = 0; k < 9; ++k) sent.linear_acceleration_covariance[k] = 2.5e-3 * static_cast<double>(k + 1);
  const std::string golden = GoldenSample("imu");
  ASSERT_FALSE(golden.empty());
  EXPECT_EQ(ros2::EncodeSample(sent), golden);
  Result<ros2::Imu> got = ros2::DecodeSample<ros2::Imu>(golden);
  ASSERT_TRUE(got.ok()) << got.message();
  EXPECT_EQ(got->header.frame_id, "imu_link");
  EXPECT_EQ(got->orientation.y, -0.0261769);
  EXPECT_EQ(got->orientation.w, 0.9996192);
  EXPECT_EQ(got->orientation_covariance[4], 1e-4);
  EXPECT_EQ(got->angular_velocity.y, -0.25);
  EXPECT_EQ(got->angular_velocity_covariance[0], -1.0);
  EXPECT_EQ(got->linear_acceleration.z, 9.91);
  EXPECT_EQ(got->linear_acceleration_covariance[8], 2.5e-3 * 9);
  EXPECT_STREQ(ros2::DdsTypeName<ros2::Imu>(), "sensor_msgs::msg::dds_::Imu_");
}

TEST(CdrSample, Ros2MessagesCarryRosTypeNames) {
  EXPECT_STREQ(ros2::DdsTypeName<ros2::TransformStamped>(), "geometry_msgs::msg::dds_::TransformStamped_");
  EXPECT_STREQ(ros2::DdsTypeName<ros2::TFMessage>(), "tf2_msgs::msg::dds_::TFMessage_");
  EXPECT_STREQ(ros2::DdsTypeName<ros2::Odometry>(), "nav_msgs::msg::dds_::Odometry_");
  EXPECT_STREQ(ros2::DdsTypeName<ros2::RigidBodies>(), "mocap4r2_msgs::msg::dds_::RigidBodies_");
}

TEST(CdrSample, Ros2RigidBodiesCutShortIsRefused) {
  const std::string golden = GoldenSample("rigid_bodies");
  ASSERT_FALSE(golden.empty());
  EXPECT_FALSE(ros2::DecodeSample<ros2::RigidBodies>(golden.substr(0, golden.size() - 9)).ok());
}

}  // namespace
}  // namespace gaitopt::wire
