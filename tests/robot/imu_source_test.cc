// A gait's IMU readings into the trial's vertical acceleration: a body that bobs, surges and pitches on a
// yawed heading, whose IMU reports specific force in its own frame at jittered stamps, gives back the
// world-vertical acceleration of the motion on the trial's uniform grid; gaps are refused by name.
#include "robot-agent/imu_source.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

namespace gaitopt::robot {
namespace {

constexpr double kStart = 1797480000.0;  // the gait's start, Unix s
constexpr double kAmplitude = 0.01, kOmega = 2.0 * std::numbers::pi * 3.0;  // z = A sin(w t)

Quaternion Multiply(const Quaternion& a, const Quaternion& b) {
  return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
          a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

// v rotated by the conjugate of the unit quaternion q: a world vector in the body frame (q* v q).
Vector3 IntoBody(const Quaternion& q, const Vector3& v) {
  const Quaternion conj{q.w, -q.x, -q.y, -q.z};
  const Quaternion r = Multiply(Multiply(conj, {0.0, v.x, v.y, v.z}), q);
  return {r.x, r.y, r.z};
}

Quaternion About(double angle, double x, double y, double z) {
  const double s = std::sin(angle / 2.0);
  return {std::cos(angle / 2.0), s * x, s * y, s * z};
}

double TrueAccelZ(double t) { return -kAmplitude * kOmega * kOmega * std::sin(kOmega * t); }

// What the IMU reads at trace time t: yaw 0.7 rad, pitch 0.2 sin(w t + 0.3), roll 0.05 (ZYX), forward
// surge 1.5 cos(w t) m/s^2 along the heading; orientation scaled by 3 (drivers need not normalise).
ImuReading ReadingAt(double t) {
  const double yaw = 0.7, pitch = 0.2 * std::sin(kOmega * t + 0.3), roll = 0.05;
  const Quaternion q = Multiply(Multiply(About(yaw, 0, 0, 1), About(pitch, 0, 1, 0)), About(roll, 1, 0, 0));
  const double surge = 1.5 * std::cos(kOmega * t);
  const Vector3 world{surge * std::cos(yaw), surge * std::sin(yaw), TrueAccelZ(t) + kStandardGravity};
  return {kStart + t, {3.0 * q.w, 3.0 * q.x, 3.0 * q.y, 3.0 * q.z}, IntoBody(q, world), false, {}};
}

// Readings at 500 Hz from 0.1 s before the gait to after it, stamps jittered by up to 0.3 ms, shuffled.
std::vector<ImuReading> Readings(double duration_s) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> jitter(-3e-4, 3e-4);
  std::vector<ImuReading> readings;
  for (double t = -0.1; t < duration_s + 0.1; t += 0.002) readings.push_back(ReadingAt(t + jitter(rng)));
  std::shuffle(readings.begin(), readings.end(), rng);
  return readings;
}

TEST(BuildImuTrace, GivesTheWorldVerticalAccelerationOnTheTrialsGrid) {
  Result<ImuTrace> imu = BuildImuTrace(Readings(2.0), {kStart, 2.0, 500.0, 0.02, {}});
  ASSERT_TRUE(imu.ok()) << imu.message();
  ASSERT_EQ(imu->t_s.size(), 1000u);
  ASSERT_EQ(imu->accel_z_mps2.size(), 1000u);
  EXPECT_EQ(imu->sample_rate_hz, 500.0);
  double worst = 0.0;
  for (std::size_t k = 0; k < imu->t_s.size(); ++k) {
    EXPECT_DOUBLE_EQ(imu->t_s[k], static_cast<double>(k) / 500.0);
    worst = std::max(worst, std::abs(imu->accel_z_mps2[k] - TrueAccelZ(imu->t_s[k])));
  }
  // Linear interpolation between readings at most 2.6 ms apart: A w^4 h^2 / 8 = 1.1e-3 m/s^2; the
  // surge (1.5 m/s^2) and gravity, rotated by the 0.2 rad pitch, are gone.
  EXPECT_LT(worst, 1.2e-3);
  // Another rate: the grid follows it.
  imu = BuildImuTrace(Readings(2.0), {kStart, 2.0, 200.0, 0.02, {}});
  ASSERT_TRUE(imu.ok()) << imu.message();
  EXPECT_EQ(imu->t_s.size(), 400u);
  EXPECT_NEAR(imu->accel_z_mps2[123], TrueAccelZ(123 / 200.0), 1.2e-3);
}

TEST(BuildImuTrace, UnusableReadingsAreMissingAndGapsFailByName) {
  std::vector<ImuReading> readings = Readings(2.0);
  std::sort(readings.begin(), readings.end(),
            [](const ImuReading& a, const ImuReading& b) { return a.stamp_unix_s < b.stamp_unix_s; });
  // One reading with a NaN force and one with a zero orientation: two short gaps, bridged.
  readings[300].specific_force.z = std::numeric_limits<double>::quiet_NaN();
  readings[400].orientation = {0.0, 0.0, 0.0, 0.0};
  Result<ImuTrace> imu = BuildImuTrace(readings, {kStart, 2.0, 500.0, 0.02, {}});
  ASSERT_TRUE(imu.ok()) << imu.message();
  for (double value : imu->accel_z_mps2) EXPECT_TRUE(std::isfinite(value));
  // 30 lost readings in the middle of the gait (60 ms).
  std::vector<ImuReading> lost = readings;
  lost.erase(lost.begin() + 600, lost.begin() + 630);
  imu = BuildImuTrace(lost, {kStart, 2.0, 500.0, 0.02, {}});
  ASSERT_FALSE(imu.ok());
  EXPECT_NE(imu.message().find("IMU gap of 0.06"), std::string::npos) << imu.message();
  EXPECT_NE(imu.message().find("at t = 1.09"), std::string::npos) << imu.message();
  EXPECT_NE(imu.message().find("imu.max_gap_s 0.02"), std::string::npos) << imu.message();
  // Readings that stop before the gait ends.
  std::vector<ImuReading> early(readings.begin(), readings.begin() + 900);
  imu = BuildImuTrace(early, {kStart, 2.0, 500.0, 0.02, {}});
  ASSERT_FALSE(imu.ok());
  EXPECT_NE(imu.message().find("IMU gap"), std::string::npos) << imu.message();
  // None in the gait at all.
  std::vector<ImuReading> before(readings.begin(), readings.begin() + 40);
  imu = BuildImuTrace(before, {kStart, 2.0, 500.0, 0.02, {}});
  ASSERT_FALSE(imu.ok());
  EXPECT_NE(imu.message().find("the IMU sent no reading during the 2 s gait"), std::string::npos) << imu.message();
}

// The same body with the IMU 12 cm ahead of, 3 cm beside and 5 cm above the centre. Its readings come from
// differentiating the IMU's own world position numerically (not from the lever-arm formula); its gyroscope
// reads the body's rate, pitch' (0, cos roll, -sin roll) in the body frame.
ImuReading OffCentreReadingAt(double t, const Vector3& mount) {
  const double yaw = 0.7, roll = 0.05;
  const auto orientation = [&](double s) {
    return Multiply(Multiply(About(yaw, 0, 0, 1), About(0.2 * std::sin(kOmega * s + 0.3), 0, 1, 0)), About(roll, 1, 0, 0));
  };
  const auto position = [&](double s) {
    const Quaternion q = orientation(s), conj{q.w, -q.x, -q.y, -q.z};
    const Vector3 offset = IntoBody(conj, mount);  // q m q*: the mount in the world
    const double surge = -1.5 / (kOmega * kOmega) * std::cos(kOmega * s);
    return Vector3{surge * std::cos(yaw) + offset.x, surge * std::sin(yaw) + offset.y,
                   kAmplitude * std::sin(kOmega * s) + offset.z};
  };
  // 4th-order central second difference, h = 1 ms (truncation near 1e-6 m/s^2 here).
  const double h = 1e-3;
  const Vector3 a = position(t - 2 * h), b = position(t - h), c = position(t), d = position(t + h), e = position(t + 2 * h);
  const auto second = [&](double va, double vb, double vc, double vd, double ve) {
    return (-va + 16 * vb - 30 * vc + 16 * vd - ve) / (12 * h * h);
  };
  const Vector3 accel{second(a.x, b.x, c.x, d.x, e.x), second(a.y, b.y, c.y, d.y, e.y),
                      second(a.z, b.z, c.z, d.z, e.z) + kStandardGravity};
  const Quaternion q = orientation(t);
  const double pitch_rate = 0.2 * kOmega * std::cos(kOmega * t + 0.3);
  return {kStart + t, q, IntoBody(q, accel), true, {0.0, pitch_rate * std::cos(roll), -pitch_rate * std::sin(roll)}};
}

TEST(BuildImuTrace, MovesAnOffCentreImusAccelerationToTheBodyCentreWithTheLeverArm) {
  const Vector3 mount{0.12, 0.03, 0.05};
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> jitter(-3e-4, 3e-4);
  std::vector<ImuReading> readings;
  for (double t = -0.1; t < 2.1; t += 0.002) readings.push_back(OffCentreReadingAt(t + jitter(rng), mount));
  std::shuffle(readings.begin(), readings.end(), rng);
  const auto worst_error = [](const ImuTrace& imu) {
    double worst = 0.0;
    for (std::size_t k = 0; k < imu.t_s.size(); ++k)
      worst = std::max(worst, std::abs(imu.accel_z_mps2[k] - TrueAccelZ(imu.t_s[k])));
    return worst;
  };
  Result<ImuTrace> raw = BuildImuTrace(readings, {kStart, 2.0, 500.0, 0.02, {}});
  Result<ImuTrace> centre = BuildImuTrace(readings, {kStart, 2.0, 500.0, 0.02, {-mount.x, -mount.y, -mount.z}});
  ASSERT_TRUE(raw.ok() && centre.ok()) << raw.message() << centre.message();
  ASSERT_EQ(centre->accel_z_mps2.size(), 1000u);
  // The pitch's angular acceleration (up to 71 rad/s^2) over the 12 cm arm: 9.1 m/s^2 at worst, against a
  // 3.6 m/s^2 signal.
  EXPECT_GT(worst_error(*raw), 5.0);
  // What remains is the angular acceleration's error, a central difference of gyroscope readings 2-4 ms
  // apart at jittered stamps (0.067 m/s^2 at worst, 2 % of the signal).
  EXPECT_LT(worst_error(*centre), 0.1);
  // A reading without the gyroscope's rate (before the gait, or a NaN one inside it) is missing: the gap
  // check judges the gait.
  std::sort(readings.begin(), readings.end(),
            [](const ImuReading& a, const ImuReading& b) { return a.stamp_unix_s < b.stamp_unix_s; });
  readings[10].has_angular_velocity = false;  // 80 ms before the gait
  readings[500].angular_velocity.y = std::numeric_limits<double>::quiet_NaN();
  Result<ImuTrace> patchy = BuildImuTrace(readings, {kStart, 2.0, 500.0, 0.02, {-mount.x, -mount.y, -mount.z}});
  ASSERT_TRUE(patchy.ok()) << patchy.message();
  EXPECT_LT(worst_error(*patchy), 0.1);
  for (std::size_t k = 480; k < 520; ++k) readings[k].has_angular_velocity = false;  // 80 ms without a rate
  Result<ImuTrace> gap = BuildImuTrace(readings, {kStart, 2.0, 500.0, 0.02, {-mount.x, -mount.y, -mount.z}});
  ASSERT_FALSE(gap.ok());
  EXPECT_NE(gap.message().find("IMU gap"), std::string::npos) << gap.message();
  // Without the gyroscope at all the lever arm cannot be applied, and the trial says why.
  for (ImuReading& reading : readings) reading.has_angular_velocity = false;
  Result<ImuTrace> blind = BuildImuTrace(readings, {kStart, 2.0, 500.0, 0.02, {-mount.x, -mount.y, -mount.z}});
  ASSERT_FALSE(blind.ok());
  EXPECT_NE(blind.message().find("imu.lever_arm_m is set but none of the IMU's " + std::to_string(readings.size()) +
                                 " reading(s) carries an angular velocity"),
            std::string::npos)
      << blind.message();
}

TEST(MeanAttitude, AveragesTheStandingReadingsAndFailsWithoutAny) {
  std::vector<ImuReading> readings = Readings(2.0);  // pitch 0.2 sin(w t + 0.3), roll 0.05, yaw 0.7
  Result<Attitude> standing = MeanAttitude(readings, kStart, kStart + 1.0);  // three whole periods
  ASSERT_TRUE(standing.ok()) << standing.message();
  EXPECT_NEAR(standing->pitch_rad, 0.0, 2e-3);
  EXPECT_NEAR(standing->roll_rad, 0.05, 2e-3);
  EXPECT_NEAR(standing->yaw_rad, 0.7, 2e-3);
  // An IMU mounted upside down reads roll near +-pi: the mean stays there instead of averaging to level.
  std::vector<ImuReading> flipped;
  for (double roll : {3.13, -3.13, 3.12, -3.12})
    flipped.push_back({kStart, About(roll, 1, 0, 0), {0.0, 0.0, -kStandardGravity}, false, {}});
  Result<Attitude> upside_down = MeanAttitude(flipped, kStart - 1.0, kStart + 1.0);
  ASSERT_TRUE(upside_down.ok());
  EXPECT_NEAR(std::abs(upside_down->roll_rad), std::numbers::pi, 1e-9);
  Result<Attitude> none = MeanAttitude(readings, kStart + 10.0, kStart + 10.5);
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.message().find("the IMU sent no reading while the robot stood (0.500 s before the gait)"),
            std::string::npos) << none.message();
}

}  // namespace
}  // namespace gaitopt::robot
