// Safety stops: each limit trips on the frame or state that breaks it, names the limit, and stays quiet
// inside it.
#include "robot-agent/safety.h"

#include <gtest/gtest.h>

#include <cmath>

namespace gaitopt::robot {
namespace {

// A tracked frame at (x, y) pitched nose-down by pitch_rad about +y and rolled by roll_rad about +x.
MocapSample Frame(double x, double y, double pitch_rad = 0.0, double roll_rad = 0.0) {
  MocapSample s;
  s.valid = true;
  s.x_m = x;
  s.y_m = y;
  s.z_m = 0.15;
  // q = q_pitch(y) * q_roll(x)
  const double cp = std::cos(pitch_rad / 2), sp = std::sin(pitch_rad / 2);
  const double cr = std::cos(roll_rad / 2), sr = std::sin(roll_rad / 2);
  s.qw = cp * cr;
  s.qx = cp * sr;
  s.qy = sp * cr;
  s.qz = -sp * sr;
  return s;
}

bool Mentions(const std::optional<std::string>& reason, const std::string& what) {
  return reason && reason->find(what) != std::string::npos;
}

TEST(SafetyMonitor, AttitudeOfAFrameRecoversPitchAndRoll) {
  const Attitude a = AttitudeOf(Frame(0, 0, 0.3, -0.2));
  EXPECT_NEAR(a.pitch_rad, 0.3, 1e-9);
  EXPECT_NEAR(a.roll_rad, -0.2, 1e-9);
  EXPECT_NEAR(a.yaw_rad, 0.0, 1e-9);
}

TEST(SafetyMonitor, CorridorBoundsStopTheTrial) {
  SafetyConfig limits;
  limits.corridor = {-0.5, 3.0, -0.4, 0.4};
  SafetyMonitor monitor(limits);
  EXPECT_FALSE(monitor.CheckPose(Frame(2.9, 0.39)));
  EXPECT_TRUE(Mentions(monitor.CheckPose(Frame(3.01, 0.0)), "x = 3.010 m left the corridor"));
  EXPECT_TRUE(Mentions(monitor.CheckPose(Frame(1.0, -0.45)), "y = -0.450 m left the corridor"));
  MocapSample untracked = Frame(99.0, 99.0);
  untracked.valid = false;
  EXPECT_FALSE(monitor.CheckPose(untracked));
}

TEST(SafetyMonitor, PitchAndRollAreJudgedFromTheStandingAttitude) {
  SafetyConfig limits;
  limits.max_pitch_rad = 0.5;
  limits.max_roll_rad = 0.3;
  SafetyMonitor monitor(limits);
  EXPECT_FALSE(monitor.CheckPose(Frame(0, 0, 0.9))) << "no attitude limit before the standing pose is known";
  // The marker body sits 0.2 rad pitched on the robot: a frame at 0.65 is only 0.45 from standing.
  monitor.SetStandingAttitude(AttitudeOf(Frame(0, 0, 0.2)));
  EXPECT_FALSE(monitor.CheckPose(Frame(0, 0, 0.65)));
  EXPECT_TRUE(Mentions(monitor.CheckPose(Frame(0, 0, 0.75)), "safety.max_pitch_rad 0.5"));
  EXPECT_TRUE(Mentions(monitor.CheckPose(Frame(0, 0, -0.35)), "pitch -0.550 rad"));
  EXPECT_TRUE(Mentions(monitor.CheckPose(Frame(0, 0, 0.2, 0.35)), "safety.max_roll_rad 0.3"));
  // An attitude without a position (an IMU's): the same limits, no corridor.
  EXPECT_FALSE(monitor.CheckAttitude(AttitudeOf(Frame(50, 50, 0.65))));
  EXPECT_TRUE(Mentions(monitor.CheckAttitude(AttitudeOf(Frame(0, 0, 0.75))), "safety.max_pitch_rad 0.5"));
}

TEST(SafetyMonitor, MotionCaptureAndJointFeedbackLostAfterTheirTimeouts) {
  SafetyConfig limits;
  limits.mocap_timeout_s = 0.1;
  limits.joint_timeout_s = 0.05;
  const SafetyMonitor monitor(limits);
  EXPECT_FALSE(monitor.CheckMocapFresh(1.0, 0.95));
  EXPECT_TRUE(Mentions(monitor.CheckMocapFresh(1.2, 1.05), "motion capture lost: no tracked frame for 0.150 s"));
  EXPECT_TRUE(Mentions(monitor.CheckMocapFresh(1.0, -1.0), "motion capture lost"));
  EXPECT_FALSE(monitor.CheckJointsFresh(1.0, 0.96));
  EXPECT_TRUE(Mentions(monitor.CheckJointsFresh(1.0, 0.9), "joint feedback lost"));
  EXPECT_FALSE(monitor.CheckImuFresh(1.0, 0.95));
  EXPECT_TRUE(Mentions(monitor.CheckImuFresh(1.2, 1.05), "IMU lost: no reading for 0.150 s (safety.mocap_timeout_s 0.1)"));
  EXPECT_TRUE(Mentions(monitor.CheckImuFresh(1.0, -1.0), "IMU lost: no reading yet"));
}

TEST(SafetyMonitor, FollowingErrorMustPersistBeforeItStops) {
  SafetyConfig limits;
  limits.max_following_error_rad = 0.5;
  limits.following_error_time_s = 0.1;
  SafetyMonitor monitor(limits);
  const LegAngles commanded = {1.0, 1.0, 1.0, 1.0};
  const LegAngles lagging = {1.0, 1.0, 0.3, 1.0};  // rear-left 0.7 rad behind
  EXPECT_FALSE(monitor.CheckFollowing(0.00, commanded, lagging));
  EXPECT_FALSE(monitor.CheckFollowing(0.05, commanded, lagging));
  EXPECT_FALSE(monitor.CheckFollowing(0.08, commanded, commanded)) << "a recovery resets the timer";
  EXPECT_FALSE(monitor.CheckFollowing(0.10, commanded, lagging));
  const auto reason = monitor.CheckFollowing(0.21, commanded, lagging);
  EXPECT_TRUE(Mentions(reason, "rear_left joint following error 0.700 rad")) << reason.value_or("(none)");
}

}  // namespace
}  // namespace gaitopt::robot
