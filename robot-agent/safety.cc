#include "robot-agent/safety.h"

#include <cmath>
#include <cstdio>
#include <numbers>

namespace gaitopt::robot {
namespace {

std::string Format(const char* format, double a, double b) {
  char text[200];
  std::snprintf(text, sizeof text, format, a, b);
  return text;
}

}  // namespace

double WrapAngle(double angle_rad) {
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  double wrapped = std::fmod(angle_rad, kTwoPi);
  if (wrapped > std::numbers::pi) wrapped -= kTwoPi;
  if (wrapped <= -std::numbers::pi) wrapped += kTwoPi;
  return wrapped;
}

std::optional<std::string> SafetyMonitor::CheckPose(const MocapSample& frame) const {
  if (!frame.valid) return std::nullopt;
  const CorridorConfig& box = limits_.corridor;
  if (frame.x_m < box.x_min_m || frame.x_m > box.x_max_m)
    return Format("body at x = %.3f m left the corridor (safety.corridor x in [%g, ", frame.x_m, box.x_min_m) +
           Format("%g] m)", box.x_max_m, 0);
  if (frame.y_m < box.y_min_m || frame.y_m > box.y_max_m)
    return Format("body at y = %.3f m left the corridor (safety.corridor y in [%g, ", frame.y_m, box.y_min_m) +
           Format("%g] m)", box.y_max_m, 0);
  return CheckAttitude(AttitudeOf(frame));
}

std::optional<std::string> SafetyMonitor::CheckAttitude(const Attitude& now) const {
  if (!standing_) return std::nullopt;
  const double pitch = WrapAngle(now.pitch_rad - standing_->pitch_rad);
  const double roll = WrapAngle(now.roll_rad - standing_->roll_rad);
  if (std::abs(pitch) > limits_.max_pitch_rad)
    return Format("pitch %.3f rad from standing exceeds safety.max_pitch_rad %g", pitch, limits_.max_pitch_rad);
  if (std::abs(roll) > limits_.max_roll_rad)
    return Format("roll %.3f rad from standing exceeds safety.max_roll_rad %g", roll, limits_.max_roll_rad);
  return std::nullopt;
}

std::optional<std::string> SafetyMonitor::CheckMocapFresh(double now_s, double last_valid_s) const {
  if (last_valid_s >= 0.0 && now_s - last_valid_s <= limits_.mocap_timeout_s) return std::nullopt;
  if (last_valid_s < 0.0) return std::string("motion capture lost: no tracked frame of the body yet");
  return Format("motion capture lost: no tracked frame for %.3f s (safety.mocap_timeout_s %g)", now_s - last_valid_s,
                limits_.mocap_timeout_s);
}

std::optional<std::string> SafetyMonitor::CheckImuFresh(double now_s, double last_reading_s) const {
  if (last_reading_s >= 0.0 && now_s - last_reading_s <= limits_.mocap_timeout_s) return std::nullopt;
  if (last_reading_s < 0.0) return std::string("IMU lost: no reading yet");
  return Format("IMU lost: no reading for %.3f s (safety.mocap_timeout_s %g)", now_s - last_reading_s,
                limits_.mocap_timeout_s);
}

std::optional<std::string> SafetyMonitor::CheckJointsFresh(double now_s, double last_joint_s) const {
  if (last_joint_s >= 0.0 && now_s - last_joint_s <= limits_.joint_timeout_s) return std::nullopt;
  return Format("joint feedback lost: no joint state for %.3f s (safety.joint_timeout_s %g)",
                last_joint_s < 0.0 ? now_s : now_s - last_joint_s, limits_.joint_timeout_s);
}

std::optional<std::string> SafetyMonitor::CheckFollowing(double now_s, const LegAngles& commanded_rad,
                                                         const LegAngles& measured_rad) {
  for (int leg = 0; leg < kLegCount; ++leg) {
    const double error = commanded_rad[leg] - measured_rad[leg];
    if (std::abs(error) <= limits_.max_following_error_rad) {
      over_since_s_[leg] = -1.0;
      continue;
    }
    if (over_since_s_[leg] < 0.0) over_since_s_[leg] = now_s;
    if (now_s - over_since_s_[leg] >= limits_.following_error_time_s)
      return std::string(kLegNames[leg]) +
             Format(" joint following error %.3f rad for %.3f s", error, now_s - over_since_s_[leg]) +
             Format(" (safety.max_following_error_rad %g for following_error_time_s %g)",
                    limits_.max_following_error_rad, limits_.following_error_time_s);
  }
  return std::nullopt;
}

}  // namespace gaitopt::robot
