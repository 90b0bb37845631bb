// The drivers' health check without DDS: each check of an observation passes or fails by name with the
// reason a lab needs, and the socket-buffer request is read from Cyclone configs in each form
// CYCLONEDDS_URI takes.
#include "robot-agent/health_check.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

namespace gaitopt::robot {
namespace {

RobotConfig Config() {
  RobotConfig config;
  const char* names[] = {"fl", "fr", "rl", "rr"};
  for (int leg = 0; leg < kLegCount; ++leg) config.motors.joints[leg].name = names[leg];
  config.motors.joint_state_rate_hz = 200.0;
  config.mocap.rate_hz = 100.0;
  return config;
}

// A healthy second of drivers: 200 joint states and 100 tracked frames, 2 ms old.
DriverObservation Healthy() {
  DriverObservation seen;
  seen.window_s = 1.0;
  seen.commands = {"rt/c/commands", 1};
  seen.joint_states = {"rt/joint_states", 1};
  seen.joints_seen = {250, {"fl", "fr", "rl", "rr", "extra"}};
  seen.joint_samples = 200;
  seen.joint_ages_s.assign(200, 0.002);
  seen.mocap = {"rt/pose", 1};
  seen.mocap_messages = 120;
  seen.mocap_frames = 100;
  seen.mocap_tracked = 100;
  seen.mocap_ages_s.assign(100, 0.002);
  return seen;
}

const CheckResult& Find(const HealthReport& report, const std::string& name) {
  for (const CheckResult& c : report.checks)
    if (c.name == name) return c;
  static const CheckResult missing{"(missing)", false, ""};
  ADD_FAILURE() << "no check " << name;
  return missing;
}

TEST(HealthCheck, HealthyDriversPassEveryCheck) {
  HealthReport report = EvaluateDrivers(Healthy(), Config());
  EXPECT_TRUE(report.ok()) << report.Format();
  EXPECT_EQ(report.checks.size(), 9u);
  EXPECT_EQ(report.Failures(), "");
}

TEST(HealthCheck, MissingTopicsFailByName) {
  DriverObservation seen = Healthy();
  seen.mocap = {"rt/pose", 0};
  seen.mocap_messages = seen.mocap_frames = seen.mocap_tracked = 0;
  seen.mocap_ages_s.clear();
  HealthReport report = EvaluateDrivers(seen, Config());
  EXPECT_FALSE(Find(report, "mocap.topic").ok);
  EXPECT_NE(Find(report, "mocap.topic").detail.find("rt/pose: no publisher matched"), std::string::npos);
  EXPECT_TRUE(Find(report, "motors.joint_states").ok);

  seen = Healthy();
  seen.commands.matched = 0;
  report = EvaluateDrivers(seen, Config());
  EXPECT_EQ(report.Failures(), "motors.commands");
  EXPECT_NE(Find(report, "motors.commands").detail.find("forward_position_controller"), std::string::npos);
}

TEST(HealthCheck, MatchedButSilentTopicFails) {
  DriverObservation seen = Healthy();
  seen.joints_seen = {};
  seen.joint_samples = 0;
  seen.joint_ages_s.clear();
  HealthReport report = EvaluateDrivers(seen, Config());
  EXPECT_FALSE(Find(report, "motors.joint_states").ok);
  EXPECT_NE(Find(report, "motors.joint_states").detail.find("nothing arrived"), std::string::npos);
  EXPECT_FALSE(Find(report, "motors.joint_names").ok);
}

TEST(HealthCheck, WrongJointNameIsNamedWithWhatTheDriverPublishes) {
  DriverObservation seen = Healthy();
  seen.joints_seen.last_names = {"fl", "fr", "rear_left", "rr"};
  seen.joint_samples = 0;  // the bus drops incomplete states
  seen.joint_ages_s.clear();
  const CheckResult names = Find(EvaluateDrivers(seen, Config()), "motors.joint_names");
  EXPECT_FALSE(names.ok);
  EXPECT_EQ(names.detail, "the joint states lack \"rl\"; they name \"fl\", \"fr\", \"rear_left\", \"rr\"");
}

TEST(HealthCheck, RateBelowTheFractionFails) {
  DriverObservation seen = Healthy();
  seen.mocap_tracked = 79;  // 79 Hz < 0.8 x 100 Hz
  EXPECT_FALSE(Find(EvaluateDrivers(seen, Config()), "mocap.rate").ok);
  seen.mocap_tracked = 80;
  EXPECT_TRUE(Find(EvaluateDrivers(seen, Config()), "mocap.rate").ok);
  seen.joint_samples = 100;  // 100 Hz of an expected 200 Hz
  EXPECT_FALSE(Find(EvaluateDrivers(seen, Config()), "motors.joint_state_rate").ok);
}

TEST(HealthCheck, StaleOrFutureStampsFailAndTheMedianIgnoresAFewOutliers) {
  DriverObservation seen = Healthy();
  seen.mocap_ages_s.assign(100, 0.5);
  const CheckResult stale = Find(EvaluateDrivers(seen, Config()), "mocap.stamps");
  EXPECT_FALSE(stale.ok);
  EXPECT_NE(stale.detail.find("stale: stamps 0.500 s behind"), std::string::npos) << stale.detail;
  seen.mocap_ages_s.assign(100, -0.3);
  const CheckResult ahead = Find(EvaluateDrivers(seen, Config()), "mocap.stamps");
  EXPECT_FALSE(ahead.ok);
  EXPECT_NE(ahead.detail.find("ahead"), std::string::npos);
  seen.mocap_ages_s.assign(100, 0.003);
  for (int i = 0; i < 10; ++i) seen.mocap_ages_s[i] = 2.0;  // a stall of the host
  EXPECT_TRUE(Find(EvaluateDrivers(seen, Config()), "mocap.stamps").ok);
}

TEST(HealthCheck, UnstampedJointStatesPassWithANote) {
  DriverObservation seen = Healthy();
  seen.joint_ages_s.clear();
  const CheckResult stamps = Find(EvaluateDrivers(seen, Config()), "motors.joint_state_stamps");
  EXPECT_TRUE(stamps.ok);
  EXPECT_NE(stamps.detail.find("unstamped"), std::string::npos);
}

TEST(HealthCheck, BodyMissingFromTheMessagesOrUntrackedFails) {
  RobotConfig config = Config();
  config.mocap.backend = MocapBackend::kRos2Tf;
  config.mocap.frame_id = "world";
  config.mocap.child_frame_id = "qrhex";
  DriverObservation seen = Healthy();
  seen.mocap_frames = seen.mocap_tracked = 0;
  seen.mocap_ages_s.clear();
  const CheckResult body = Find(EvaluateDrivers(seen, config), "mocap.body");
  EXPECT_FALSE(body.ok);
  EXPECT_NE(body.detail.find("world -> qrhex"), std::string::npos) << body.detail;
  seen.mocap_frames = 100;  // the body is there, never tracked
  EXPECT_NE(Find(EvaluateDrivers(seen, config), "mocap.body").detail.find("not tracked"), std::string::npos);
}

TEST(HealthCheck, AConfiguredBatteryMustPublishReadingsAtItsRate) {
  RobotConfig config = Config();
  config.energy.backend = EnergyBackend::kRos2Battery;
  config.energy.rate_hz = 50.0;
  DriverObservation seen = Healthy();
  seen.battery_configured = true;
  seen.battery = {"rt/battery_state", 1};
  seen.battery_messages = 60;
  seen.battery_readings = 50;
  HealthReport report = EvaluateDrivers(seen, config);
  EXPECT_TRUE(report.ok()) << report.Format();
  EXPECT_EQ(report.checks.size(), 11u);
  seen.battery_readings = 0;  // NaN voltage or current only
  EXPECT_EQ(EvaluateDrivers(seen, config).Failures(), "battery.rate");
  seen.battery = {"rt/battery_state", 0};
  seen.battery_messages = 0;
  report = EvaluateDrivers(seen, config);
  EXPECT_EQ(report.Failures(), "battery.topic, battery.rate");
  EXPECT_NE(Find(report, "battery.topic").detail.find("rt/battery_state: no publisher matched"), std::string::npos);
}

// A ros2-imu back end at 500 Hz, and a second of healthy readings from it.
void WithImu(RobotConfig* config, DriverObservation* seen) {
  config->imu.backend = ImuBackend::kRos2Imu;
  config->imu.rate_hz = 500.0;
  seen->imu_configured = true;
  seen->imu = {"rt/imu/data", 1};
  seen->imu_messages = 600;
  seen->imu_readings = 500;
  seen->imu_ages_s.assign(500, 0.002);
}

TEST(HealthCheck, AConfiguredImuMustPublishOrientedReadingsAtItsRate) {
  RobotConfig config = Config();
  DriverObservation seen = Healthy();
  WithImu(&config, &seen);
  HealthReport report = EvaluateDrivers(seen, config);
  EXPECT_TRUE(report.ok()) << report.Format();
  // A raw driver: messages arrive, none with an orientation.
  seen.imu_readings = 0;
  seen.imu_ages_s.clear();
  report = EvaluateDrivers(seen, config);
  EXPECT_EQ(report.Failures(), "imu.orientation, imu.rate, imu.stamps");
  EXPECT_NE(Find(report, "imu.orientation").detail.find("imu_filter_madgwick"), std::string::npos);
  // Oriented readings at half the rate, and stale.
  seen.imu_readings = 250;
  seen.imu_ages_s.assign(250, 0.5);
  EXPECT_EQ(EvaluateDrivers(seen, config).Failures(), "imu.rate, imu.stamps");
  seen.imu = {"rt/imu/data", 0};
  seen.imu_messages = seen.imu_readings = 0;
  report = EvaluateDrivers(seen, config);
  EXPECT_NE(Find(report, "imu.topic").detail.find("rt/imu/data: no publisher matched"), std::string::npos);
}

TEST(HealthCheck, ALeverArmNeedsTheGyroscopesRate) {
  RobotConfig config = Config();
  DriverObservation seen = Healthy();
  WithImu(&config, &seen);
  // At the centre the gyroscope is not needed, and not checked.
  EXPECT_EQ(EvaluateDrivers(seen, config).Failures(), "");
  config.imu.lever_arm_m = {-0.12, 0.0, -0.03};
  seen.imu_gyro_readings = 500;
  HealthReport report = EvaluateDrivers(seen, config);
  EXPECT_TRUE(report.ok()) << report.Format();
  EXPECT_TRUE(Find(report, "imu.angular_velocity").ok);
  seen.imu_gyro_readings = 0;  // angular_velocity_covariance[0] = -1
  report = EvaluateDrivers(seen, config);
  EXPECT_EQ(report.Failures(), "imu.angular_velocity");
  EXPECT_NE(Find(report, "imu.angular_velocity").detail.find("500 of 500 reading(s) without an angular velocity"),
            std::string::npos) << Find(report, "imu.angular_velocity").detail;
}

TEST(HealthCheck, WithoutMotionCaptureThereIsNoPoseToCheck) {
  RobotConfig config = Config();
  config.mocap.backend = MocapBackend::kNone;
  DriverObservation seen = Healthy();
  seen.mocap_replay = true;  // CheckDrivers' reading without a MocapSource
  seen.mocap = {};
  seen.mocap_messages = seen.mocap_frames = seen.mocap_tracked = 0;
  HealthReport report = EvaluateDrivers(seen, config);
  EXPECT_TRUE(report.ok()) << report.Format();
  EXPECT_NE(Find(report, "mocap.topic").detail.find("safety.corridor is not enforced"), std::string::npos);
}

TEST(HealthCheck, CsvReplayHasNoLiveMocapToCheck) {
  RobotConfig config = Config();
  config.mocap.backend = MocapBackend::kCsv;
  DriverObservation seen = Healthy();
  seen.mocap_replay = true;
  seen.mocap = {};
  seen.mocap_messages = seen.mocap_frames = seen.mocap_tracked = 0;
  HealthReport report = EvaluateDrivers(seen, config);
  EXPECT_TRUE(report.ok()) << report.Format();
  EXPECT_NE(Find(report, "mocap.topic").detail.find("csv replay"), std::string::npos);
}

TEST(HealthCheck, FormatNamesEachCheck) {
  DriverObservation seen = Healthy();
  seen.commands.matched = 0;
  const std::string text = EvaluateDrivers(seen, Config()).Format();
  EXPECT_EQ(text.rfind("check motors.commands FAILED: rt/c/commands: no subscriber", 0), 0u) << text;
  EXPECT_NE(text.find("\ncheck mocap.stamps ok: "), std::string::npos);
}

std::string TempFile(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

TEST(SocketBuffer, ReadsCycloneSizesInEveryUriForm) {
  const std::string xml = "<CycloneDDS><Domain><Internal><SocketReceiveBufferSize min=\"4MB\"/>"
                          "</Internal></Domain></CycloneDDS>";
  EXPECT_EQ(*RequestedReceiveBufferBytes(xml), 4LL << 20);
  const std::string path = TempFile("buffer.xml", xml);
  EXPECT_EQ(*RequestedReceiveBufferBytes(path), 4LL << 20);
  EXPECT_EQ(*RequestedReceiveBufferBytes("file://" + path), 4LL << 20);
  const std::string other =
      TempFile("other.xml", "<CycloneDDS><Domain><Internal><SocketReceiveBufferSize max='512 KiB' min=\"default\"/>"
                            "</Internal></Domain></CycloneDDS>");
  EXPECT_EQ(*RequestedReceiveBufferBytes("file://" + path + ",file://" + other), 512LL << 10);  // the last wins
  EXPECT_EQ(*RequestedReceiveBufferBytes("<CycloneDDS><Domain/></CycloneDDS>"), std::nullopt);
  EXPECT_EQ(*RequestedReceiveBufferBytes(""), std::nullopt);
  EXPECT_EQ(*RequestedReceiveBufferBytes("<X><SocketReceiveBufferSize min=\"1.5kB\"/></X>"), 1536);
  EXPECT_EQ(*RequestedReceiveBufferBytes("<X><SocketReceiveBufferSize min=\"3000\"/></X>"), 3000);
}

TEST(SocketBuffer, ShippedConfigsAreRead) {
  const std::string dir = std::string(GAITOPT_SOURCE_DIR) + "/deploy/dds/";
  EXPECT_EQ(*RequestedReceiveBufferBytes(dir + "loopback.xml"), 2LL << 20);
  EXPECT_EQ(*RequestedReceiveBufferBytes(dir + "lab-network.xml"), 4LL << 20);
}

TEST(SocketBuffer, MalformedOrUnreadableConfigsAreErrors) {
  Result<std::optional<long long>> bad = RequestedReceiveBufferBytes("<X><SocketReceiveBufferSize min=\"lots\"/></X>");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("\"lots\" is not a size"), std::string::npos) << bad.message();
  EXPECT_FALSE(RequestedReceiveBufferBytes("<X><SocketReceiveBufferSize min=\"4 parsecs\"/></X>").ok());
  Result<std::optional<long long>> missing = RequestedReceiveBufferBytes("file:///nonexistent/dds.xml");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.message().find("/nonexistent/dds.xml"), std::string::npos);
}

TEST(SocketBuffer, CheckFailsAboveRmemMax) {
  EXPECT_TRUE(CheckSocketBuffer(std::nullopt, 212992).ok);
  EXPECT_TRUE(CheckSocketBuffer(4194304, 4194304).ok);
  const CheckResult small = CheckSocketBuffer(4194304, 212992);
  EXPECT_FALSE(small.ok);
  EXPECT_EQ(small.name, "dds.socket_buffer");
  EXPECT_NE(small.detail.find("net.core.rmem_max = 212992 B"), std::string::npos);
  EXPECT_NE(small.detail.find("sysctl"), std::string::npos);
  EXPECT_FALSE(ReadRmemMax("/nonexistent/rmem_max").ok());
  EXPECT_EQ(*ReadRmemMax(TempFile("rmem_max", "212992\n")), 212992);
}

}  // namespace
}  // namespace gaitopt::robot
