// Robot config files: the example for QRHex parses, and each kind of mistake is refused with a message
// that names the field.
#include "robot-agent/robot_config.h"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

namespace gaitopt::robot {
namespace {

constexpr const char* kMinimal = R"({
  "motors": {"joints": [{"name": "a"}, {"name": "b", "direction": -1}, {"name": "c"}, {"name": "d"}]}
})";

std::string ErrorOf(const std::string& text) {
  Result<RobotConfig> config = ParseRobotConfig(text);
  return config.ok() ? "(parsed)" : config.message();
}

// kMinimal with `insert` added as the last top-level member.
std::string With(const std::string& insert) {
  std::string text = kMinimal;
  return text.substr(0, text.rfind('}')) + ", " + insert + "}";
}

TEST(RobotConfig, ExampleWithoutMotionCaptureReadsTheImuAndOdometry) {
  Result<RobotConfig> config = LoadRobotConfig(std::string(GAITOPT_SOURCE_DIR) + "/deploy/robots/qrhex-imu.json");
  ASSERT_TRUE(config.ok()) << config.message();
  EXPECT_EQ(config->imu.backend, ImuBackend::kRos2Imu);
  EXPECT_EQ(config->imu.topic, "imu/data");
  EXPECT_EQ(config->imu.rate_hz, 500.0);  // the emulator's default
  EXPECT_EQ(config->mocap.backend, MocapBackend::kRos2Odometry);
  EXPECT_EQ(config->mocap.topic, "odom");
}

TEST(RobotConfig, ExampleForQrhexParsesAndMatchesTheEmulatorsDefaults) {
  Result<RobotConfig> config = LoadRobotConfig(std::string(GAITOPT_SOURCE_DIR) + "/deploy/robots/qrhex.json");
  ASSERT_TRUE(config.ok()) << config.message();
  EXPECT_EQ(config->name, "qrhex");
  EXPECT_EQ(config->control_rate_hz, 1000.0);
  EXPECT_EQ(config->motors.controller, "forward_position_controller");
  EXPECT_EQ(config->motors.joints[0].name, "front_left_hip");
  EXPECT_EQ(config->motors.joints[3].name, "rear_right_hip");
  EXPECT_EQ(config->mocap.backend, MocapBackend::kRos2Pose);
  EXPECT_EQ(config->mocap.topic, "vrpn_mocap/qrhex/pose");
  // The emulator's publication rates, which the health check expects.
  EXPECT_EQ(config->motors.joint_state_rate_hz, 200.0);
  EXPECT_EQ(config->mocap.rate_hz, 100.0);
}

TEST(RobotConfig, HealthCheckSettingsAndExpectedRates) {
  Result<RobotConfig> config = ParseRobotConfig(kMinimal);
  ASSERT_TRUE(config.ok()) << config.message();
  EXPECT_EQ(config->check.discovery_s, 5.0);
  EXPECT_EQ(config->check.window_s, 1.0);
  EXPECT_EQ(config->check.min_rate_fraction, 0.8);
  EXPECT_EQ(config->check.max_stamp_age_s, 0.1);
  config = ParseRobotConfig(With(R"("check": {"window_s": 2, "max_stamp_age_s": 0.05}, "mocap": {"rate_hz": 250})"));
  ASSERT_TRUE(config.ok()) << config.message();
  EXPECT_EQ(config->check.window_s, 2.0);
  EXPECT_EQ(config->check.max_stamp_age_s, 0.05);
  EXPECT_EQ(config->mocap.rate_hz, 250.0);
  EXPECT_NE(ErrorOf(With(R"("check": {"window": 2})")).find("unknown field check.window"), std::string::npos);
  EXPECT_NE(ErrorOf(With(R"("check": {"min_rate_fraction": 1.5})")).find("check.min_rate_fraction must be in [0, 1]"),
            std::string::npos);
  EXPECT_NE(ErrorOf(With(R"("mocap": {"rate_hz": 0})")).find("mocap.rate_hz must be in [1, 10000]"), std::string::npos);
}

TEST(RobotConfig, EnergyIsMechanicalUnlessABatteryTopicIsConfigured) {
  Result<RobotConfig> config = ParseRobotConfig(kMinimal);
  ASSERT_TRUE(config.ok());
  EXPECT_EQ(config->energy.backend, EnergyBackend::kMechanical);
  config = ParseRobotConfig(With(R"("energy": {"backend": "ros2-battery", "topic": "power/battery", "rate_hz": 20})"));
  ASSERT_TRUE(config.ok()) << config.message();
  EXPECT_EQ(config->energy.backend, EnergyBackend::kRos2Battery);
  EXPECT_EQ(config->energy.topic, "power/battery");
  EXPECT_EQ(config->energy.rate_hz, 20.0);
  EXPECT_NE(ErrorOf(With(R"("energy": {"backend": "coulomb"})")).find("energy.backend must be \"mechanical\" or "
                                                                         "\"ros2-battery\", got \"coulomb\""),
            std::string::npos);
  EXPECT_NE(ErrorOf(With(R"("energy": {"backend": "ros2-battery", "topic": ""})")).find("energy.topic must not be empty"),
            std::string::npos);
  EXPECT_NE(ErrorOf(With(R"("energy": {"topik": "x"})")).find("unknown field energy.topik"), std::string::npos);
  EXPECT_FALSE(ParseRobotConfig(kMinimal)->trace.operator_speed);
  EXPECT_TRUE(ParseRobotConfig(With(R"("trace": {"speed_source": "operator"})"))->trace.operator_speed);
  EXPECT_NE(ErrorOf(With(R"("trace": {"speed_source": "tape"})")).find("trace.speed_source must be \"track\" or \"operator\""),
            std::string::npos);
  // No pose at all: only with the IMU for the heights and the operator for the speed.
  EXPECT_NE(ErrorOf(With(R"("mocap": {"backend": "none"})")).find("mocap.backend \"none\" needs imu.backend \"ros2-imu\""),
            std::string::npos);
  EXPECT_NE(ErrorOf(With(R"("mocap": {"backend": "none"}, "imu": {"backend": "ros2-imu"})")).find("trace.speed_source \"operator\""),
            std::string::npos);
  Result<RobotConfig> blind = ParseRobotConfig(
      With(R"("mocap": {"backend": "none"}, "imu": {"backend": "ros2-imu"}, "trace": {"speed_source": "operator"})"));
  ASSERT_TRUE(blind.ok()) << blind.message();
  EXPECT_EQ(blind->mocap.backend, MocapBackend::kNone);
  EXPECT_EQ(blind->mocap.topic, "");
  // The IMU: none by default; ros2-imu reads sensor_msgs/Imu at the rate the server accepts.
  EXPECT_EQ(ParseRobotConfig(kMinimal)->imu.backend, ImuBackend::kNone);
  Result<RobotConfig> with_imu =
      ParseRobotConfig(With(R"("imu": {"backend": "ros2-imu", "topic": "imu/filtered", "rate_hz": 400, "max_gap_s": 0.01})"));
  ASSERT_TRUE(with_imu.ok()) << with_imu.message();
  EXPECT_EQ(with_imu->imu.backend, ImuBackend::kRos2Imu);
  EXPECT_EQ(with_imu->imu.topic, "imu/filtered");
  EXPECT_EQ(with_imu->imu.rate_hz, 400.0);
  EXPECT_EQ(with_imu->imu.max_gap_s, 0.01);
  EXPECT_NE(ErrorOf(With(R"("imu": {"backend": "mpu6050"})")).find("imu.backend must be \"none\" or \"ros2-imu\""),
            std::string::npos);
  EXPECT_NE(ErrorOf(With(R"("imu": {"backend": "ros2-imu", "rate_hz": 20})")).find("imu.rate_hz must be in [50, 4000]"),
            std::string::npos);
  EXPECT_NE(ErrorOf(With(R"("imu": {"backend": "ros2-imu", "topic": ""})")).find("imu.topic must not be empty"),
            std::string::npos);
  // The lever arm from the IMU to the body centre, in the IMU's frame: none by default.
  EXPECT_FALSE(with_imu->imu.HasLeverArm());
  Result<RobotConfig> offset = ParseRobotConfig(With(R"("imu": {"backend": "ros2-imu", "lever_arm_m": [-0.12, 0.0, -0.03]})"));
  ASSERT_TRUE(offset.ok()) << offset.message();
  EXPECT_TRUE(offset->imu.HasLeverArm());
  EXPECT_EQ(offset->imu.lever_arm_m.x, -0.12);
  EXPECT_EQ(offset->imu.lever_arm_m.z, -0.03);
  for (const char* bad : {R"([0.1, 0.2])", R"([0.1, "a", 0])", R"([0, 0, 3])", R"(0.1)"})
    EXPECT_NE(ErrorOf(With(std::string(R"("imu": {"backend": "ros2-imu", "lever_arm_m": )") + bad + "}"))
                  .find("imu.lever_arm_m must be [x, y, z], each a number in [-2, 2] m"),
              std::string::npos)
        << bad;
}

TEST(RobotConfig, MinimalConfigTakesDefaultsAndDirections) {
  Result<RobotConfig> config = ParseRobotConfig(kMinimal);
  ASSERT_TRUE(config.ok()) << config.message();
  EXPECT_EQ(config->motors.joints[1].direction, -1.0);
  EXPECT_EQ(config->control_rate_hz, 1000.0);
  EXPECT_EQ(config->mocap.backend, MocapBackend::kRos2Pose);
}

TEST(RobotConfig, JointPositionsMapThroughDirectionAndZeroOffset) {
  JointConfig joint{"j", -1.0, 0.25, 40.0};
  EXPECT_DOUBLE_EQ(ToJointPosition(joint, 1.0), -0.75);
  EXPECT_DOUBLE_EQ(ToLegAngle(joint, ToJointPosition(joint, 2.5)), 2.5);
}

TEST(RobotConfig, ErrorsNameTheField) {
  EXPECT_NE(ErrorOf("{").find("not valid JSON"), std::string::npos);
  EXPECT_NE(ErrorOf("{}").find("motors is required"), std::string::npos);
  EXPECT_NE(ErrorOf(R"({"motors": {"joints": [{"name": "a"}]}})").find("motors.joints must be an array of 4"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"motors": {"joints": [{"name": "a"}, {"name": "b"}, {"name": "c", "direction": 0},
                       {"name": "d"}]}})")
                .find("motors.joints[2].direction must be +1 or -1"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"motors": {"joints": [{"name": "a"}, {"name": "a"}, {"name": "c"}, {"name": "d"}]}})")
                .find("motors.joints[1].name \"a\" is used twice"),
            std::string::npos);
  EXPECT_NE(ErrorOf(R"({"motors": {"joints": [{"name": "a"}, {}, {"name": "c"}, {"name": "d"}]}})")
                .find("motors.joints[1].name is required"),
            std::string::npos);
  EXPECT_NE(ErrorOf(With(R"("control_rate_hz": 5)")).find("control_rate_hz must be in [10, 10000], got 5"),
            std::string::npos);
  EXPECT_NE(ErrorOf(With(R"("safety": {"max_pich_rad": 0.5})")).find("unknown field safety.max_pich_rad"),
            std::string::npos);
  EXPECT_NE(ErrorOf(With(R"("safety": {"corridor": {"x_min_m": 2, "x_max_m": 1}})"))
                .find("safety.corridor.x_min_m must be below x_max_m"),
            std::string::npos);
  EXPECT_NE(ErrorOf(With(R"("mocap": {"backend": "csv"})")).find("mocap.csv_path is required"), std::string::npos);
  EXPECT_NE(ErrorOf(With(R"("mocap": {"backend": "optitrack"})")).find("mocap.backend must be"), std::string::npos);
  EXPECT_NE(ErrorOf(With(R"("stand": {"angles_rad": [0, 0, "x", 0]})")).find("stand.angles_rad[2]"),
            std::string::npos);
  EXPECT_NE(ErrorOf(With(R"("stand": {"ramp_s": "slow"})")).find("stand.ramp_s must be a number"), std::string::npos);
  EXPECT_NE(ErrorOf(With(R"("trace": {"max_gap_s": -1})")).find("trace.max_gap_s must be in [0, 5]"),
            std::string::npos);
  EXPECT_NE(ErrorOf(With(R"("ros_dds_config": "file:///etc/ros.xml")")).find("ros_dds_config needs a ros_domain_id"),
            std::string::npos);
  EXPECT_NE(ErrorOf(With(R"("ros_dds_config": 7)")).find("ros_dds_config must be a string"), std::string::npos);
}

TEST(RobotConfig, DriversMayHaveADomainAndConfigOfTheirOwn) {
  Result<RobotConfig> config = ParseRobotConfig(With(R"("ros_domain_id": 42, "ros_dds_config": "file:///etc/ros.xml")"));
  ASSERT_TRUE(config.ok()) << config.message();
  EXPECT_EQ(config->ros_domain_id, 42);
  EXPECT_EQ(config->ros_dds_config, "file:///etc/ros.xml");
}

TEST(RobotConfig, RelativeCsvPathIsTakenFromTheConfigsFolder) {
  Result<RobotConfig> config = ParseRobotConfig(With(R"("mocap": {"backend": "csv", "csv_path": "cap.csv"})"), "/lab/robots");
  ASSERT_TRUE(config.ok()) << config.message();
  EXPECT_EQ(config->mocap.csv_path, "/lab/robots/cap.csv");
}

TEST(RobotConfig, MissingFileIsNamed) {
  Result<RobotConfig> config = LoadRobotConfig("/nonexistent/robot.json");
  ASSERT_FALSE(config.ok());
  EXPECT_NE(config.message().find("/nonexistent/robot.json"), std::string::npos);
}

}  // namespace
}  // namespace gaitopt::robot
