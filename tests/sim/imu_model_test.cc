// Tests of the simulator's IMU (sim-agent/imu_model.h): without noise it reads the body's specific force, so
// that the vertical acceleration recovered from it (gaitopt::VerticalAcceleration) is the second difference
// of the recorded height; the pitch is recorded with the trace; the noise has the stated white-noise level
// and seeds reproduce it; bad input is refused by name.
#include "sim-agent/imu_model.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <numbers>
#include <numeric>
#include <vector>

#include "gait/buehler_clock.h"
#include "sim-agent/qrhex_model.h"

namespace gaitopt::sim {
namespace {

ImuNoise Quiet() {
  ImuNoise noise;
  noise.accel_noise_density = noise.accel_bias_sd = noise.accel_bias_walk = 0.0;
  noise.attitude_offset_sd_rad = noise.attitude_noise_sd_rad = 0.0;
  noise.gyro_noise_density = noise.gyro_bias_sd = noise.gyro_bias_walk = 0.0;
  return noise;
}

TEST(SimulatedImu, WithoutNoiseTheRecoveredVerticalAccelerationIsTheHeightsSecondDifference) {
  QrhexModel model{ModelParams{}};
  Result<TrialRecord> record = model.Run({BoundGait(3.4, 0.5, 1.4, 0.3), 4.0, 500.0});
  ASSERT_TRUE(record.ok()) << record.message();
  ASSERT_EQ(record->pitch_rad.size(), record->trace.t_s.size());
  const double pitch_range = *std::max_element(record->pitch_rad.begin(), record->pitch_rad.end()) -
                             *std::min_element(record->pitch_rad.begin(), record->pitch_rad.end());
  EXPECT_GT(pitch_range, 0.01);  // the bound pitches the body: the rotation matters
  Result<std::vector<ImuSample>> imu = SimulateImu(record->trace, record->pitch_rad, Quiet(), 1);
  ASSERT_TRUE(imu.ok()) << imu.message();
  Result<std::vector<double>> accel = VerticalAccelerations(*imu);
  ASSERT_TRUE(accel.ok());
  const std::vector<double>& z = record->trace.z_m;
  const double period = 1.0 / 500.0;
  for (std::size_t k = 1; k + 1 < z.size(); ++k)
    EXPECT_NEAR((*accel)[k], (z[k + 1] - 2.0 * z[k] + z[k - 1]) / (period * period), 1e-9) << k;
}

// A centred moving average over 2 * half + 1 samples (the ends left as they are).
std::vector<double> Smoothed(const std::vector<double>& a, std::size_t half) {
  std::vector<double> out = a;
  for (std::size_t k = half; k + half < a.size(); ++k)
    out[k] = std::accumulate(a.begin() + static_cast<long>(k - half), a.begin() + static_cast<long>(k + half + 1), 0.0) /
             static_cast<double>(2 * half + 1);
  return out;
}

double RmsOf(const std::vector<double>& a, const std::vector<double>& b, std::size_t from, std::size_t to) {
  double sum = 0.0;
  for (std::size_t k = from; k < to; ++k) sum += (a[k] - b[k]) * (a[k] - b[k]);
  return std::sqrt(sum / static_cast<double>(to - from));
}

// An IMU 15 cm ahead of and 4 cm above the body centre on a bounding (pitching) body reads the centre's
// vertical acceleration only once its lever arm is compensated with its own gyroscope. Compared in the
// band the cost scores (a 22 ms moving average: the ground contacts' impacts last a sample or two, and the
// angular acceleration, a difference of the gyroscope's readings, spans two).
TEST(SimulatedImu, AnOffCentreImuGivesTheCentresAccelerationOnceItsLeverArmIsCompensated) {
  QrhexModel model{ModelParams{}};
  Result<TrialRecord> record = model.Run({BoundGait(3.4, 0.5, 1.4, 0.3), 6.0, 500.0});
  ASSERT_TRUE(record.ok()) << record.message();
  const ImuMount mount{0.15, 0.04};
  Result<std::vector<ImuSample>> imu = SimulateImu(record->trace, record->pitch_rad, Quiet(), 1, mount);
  ASSERT_TRUE(imu.ok()) << imu.message();
  Result<std::vector<double>> raw = VerticalAccelerations(*imu);
  Result<std::vector<double>> compensated = VerticalAccelerations(*imu, LeverArmToCentre(mount));
  ASSERT_TRUE(raw.ok() && compensated.ok());
  const std::vector<double>& z = record->trace.z_m;
  const double period = 1.0 / 500.0;
  std::vector<double> truth(z.size(), 0.0);
  for (std::size_t k = 1; k + 1 < z.size(); ++k) truth[k] = (z[k + 1] - 2.0 * z[k] + z[k - 1]) / (period * period);
  const std::vector<double> zero(z.size(), 0.0);
  const std::size_t from = 1000, to = z.size() - 2;  // after the first 2 s; the ends' differences are one-sided
  truth = Smoothed(truth, 5);
  const double signal = RmsOf(truth, zero, from, to);
  const double raw_error = RmsOf(Smoothed(*raw, 5), truth, from, to);
  const double compensated_error = RmsOf(Smoothed(*compensated, 5), truth, from, to);
  std::printf("centre rms %.3f m/s^2; off-centre IMU error %.3f, compensated %.4f\n", signal, raw_error, compensated_error);
  EXPECT_GT(raw_error, 0.5 * signal);          // 105 % measured
  EXPECT_LT(compensated_error, 0.05 * signal);  // 3.6 % measured
}

// The emulator's IMU moves with the body point at its mount: that point's velocity is the change of its
// position (the geometric centre plus the rotated mount) over one step, here with the centre of mass 3 cm
// ahead of the geometric centre.
TEST(QrhexModel, BodyPointVelocityIsTheChangeOfThePointsPositionOverAStep) {
  ModelParams params;
  params.com_offset_x_m = 0.03;
  QrhexModel model{params};
  ASSERT_TRUE(model.Start({BoundGait(3.4, 0.5, 1.4, 0.3), 4.0, 100.0}).ok());
  const ImuMount mount{0.15, 0.04};
  const double dt = params.dt_s;
  double worst = 0.0, speed = 0.0;
  for (double t = 1.0; t < 3.0; t += 0.0573) {
    model.Advance(t);
    const auto [x0, z0] = MountPosition(mount, model.body_x_m(), model.body_z_m(), model.pitch_rad());
    model.Advance(model.time_s() + dt);
    const auto [x1, z1] = MountPosition(mount, model.body_x_m(), model.body_z_m(), model.pitch_rad());
    // Semi-implicit Euler moves the positions with the step's new velocities.
    const auto [vx, vz] = model.body_point_velocity_mps(mount.x_m, mount.z_m);
    worst = std::max({worst, std::abs((x1 - x0) / dt - vx), std::abs((z1 - z0) / dt - vz)});
    speed = std::max({speed, std::abs(vx), std::abs(vz)});
  }
  ASSERT_GT(speed, 0.3);
  // What remains is the rotation's curvature over one step, omega^2 r dt.
  EXPECT_LT(worst, 2e-3) << "fastest point velocity " << speed;
}

TEST(SimulatedImu, AtRestNoseUpItReadsGravityInTheBodyFrameAndNoVerticalAcceleration) {
  Trace still;
  still.sample_rate_hz = 200.0;
  for (int k = 0; k < 10; ++k) {
    still.t_s.push_back(k / 200.0);
    still.x_m.push_back(0.3);
    still.y_m.push_back(0.0);
    still.z_m.push_back(0.1);
  }
  const std::vector<double> nose_up(still.t_s.size(), 0.3);
  Result<std::vector<ImuSample>> imu = SimulateImu(still, nose_up, Quiet(), 1);
  ASSERT_TRUE(imu.ok());
  // Gravity's reaction (up) seen from a body pitched nose up by 0.3 rad: forward and up components.
  EXPECT_NEAR((*imu)[4].specific_force.x, kStandardGravity * std::sin(0.3), 1e-12);
  EXPECT_NEAR((*imu)[4].specific_force.z, kStandardGravity * std::cos(0.3), 1e-12);
  Result<std::vector<double>> accel = VerticalAccelerations(*imu);
  ASSERT_TRUE(accel.ok());
  for (double a : *accel) EXPECT_NEAR(a, 0.0, 1e-12);
}

TEST(SimulatedImu, TheWhiteNoiseHasTheStatedDensityAndASeedReproducesIt) {
  Trace still;
  still.sample_rate_hz = 1000.0;
  for (int k = 0; k < 100000; ++k) {
    still.t_s.push_back(k / 1000.0);
    still.x_m.push_back(0.0);
    still.y_m.push_back(0.0);
    still.z_m.push_back(0.1);
  }
  const std::vector<double> level(still.t_s.size(), 0.0);
  ImuNoise noise = Quiet();
  noise.accel_noise_density = 1.5e-3;
  Result<std::vector<ImuSample>> a = SimulateImu(still, level, noise, 7), b = SimulateImu(still, level, noise, 7),
                                 c = SimulateImu(still, level, noise, 8);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  double sum = 0.0, squares = 0.0;
  for (const ImuSample& sample : *a) {
    sum += sample.specific_force.z - kStandardGravity;
    squares += (sample.specific_force.z - kStandardGravity) * (sample.specific_force.z - kStandardGravity);
  }
  const double n = static_cast<double>(a->size()), mean = sum / n;
  EXPECT_NEAR(std::sqrt(squares / n - mean * mean), 1.5e-3 * std::sqrt(1000.0), 0.02 * 1.5e-3 * std::sqrt(1000.0));
  EXPECT_EQ((*a)[500].specific_force.z, (*b)[500].specific_force.z);
  EXPECT_NE((*a)[500].specific_force.z, (*c)[500].specific_force.z);
}

// The gyroscope: without noise it reads minus the pitch rate about +y (nose up is a negative rotation
// there); its white noise has the stated density; and its noise is drawn apart, so turning it on leaves
// the accelerometer's and attitude readings of a seed unchanged.
TEST(ImuSensor, TheGyroReadsThePitchRateWithItsOwnNoise) {
  ImuSensor quiet(Quiet(), 500.0, 3);
  const ImuSample still = quiet.Read(0.0, 0.0, 0.0, 0.2, 0.7);
  EXPECT_DOUBLE_EQ(still.angular_velocity.y, -0.7);
  EXPECT_EQ(still.angular_velocity.x, 0.0);
  EXPECT_EQ(still.angular_velocity.z, 0.0);

  ImuNoise accel_only;  // the defaults
  accel_only.gyro_noise_density = accel_only.gyro_bias_sd = accel_only.gyro_bias_walk = 0.0;
  ImuNoise both = accel_only;
  both.gyro_noise_density = 2e-3;
  ImuSensor a(accel_only, 1000.0, 11), b(both, 1000.0, 11);
  double sum = 0.0, squares = 0.0;
  constexpr int kReadings = 100000;
  for (int k = 0; k < kReadings; ++k) {
    const ImuSample ra = a.Read(k * 1e-3, 0.3, -0.2, 0.1, 0.0), rb = b.Read(k * 1e-3, 0.3, -0.2, 0.1, 0.0);
    ASSERT_EQ(ra.specific_force.x, rb.specific_force.x);
    ASSERT_EQ(ra.specific_force.z, rb.specific_force.z);
    ASSERT_EQ(ra.orientation.y, rb.orientation.y);
    EXPECT_EQ(ra.angular_velocity.y, 0.0);
    sum += rb.angular_velocity.y;
    squares += rb.angular_velocity.y * rb.angular_velocity.y;
  }
  const double mean = sum / kReadings;
  EXPECT_NEAR(std::sqrt(squares / kReadings - mean * mean), 2e-3 * std::sqrt(1000.0), 0.02 * 2e-3 * std::sqrt(1000.0));
}

// SimulateImu reads the pitch rate as the central difference of the recorded pitch.
TEST(SimulatedImu, ThePitchRateIsTheCentralDifferenceOfThePitch) {
  Trace rocking;
  rocking.sample_rate_hz = 500.0;
  std::vector<double> pitch;
  for (int k = 0; k < 1000; ++k) {
    const double t = k / 500.0;
    rocking.t_s.push_back(t);
    rocking.x_m.push_back(0.0);
    rocking.y_m.push_back(0.0);
    rocking.z_m.push_back(0.1);
    pitch.push_back(0.1 * std::sin(2.0 * std::numbers::pi * 2.0 * t));
  }
  Result<std::vector<ImuSample>> imu = SimulateImu(rocking, pitch, Quiet(), 1);
  ASSERT_TRUE(imu.ok()) << imu.message();
  for (int k = 1; k < 999; k += 37) {
    const double t = k / 500.0, rate = 0.1 * 2.0 * std::numbers::pi * 2.0 * std::cos(2.0 * std::numbers::pi * 2.0 * t);
    EXPECT_NEAR((*imu)[k].angular_velocity.y, -rate, 2e-3 * std::abs(rate) + 1e-4) << "sample " << k;
  }
}

TEST(SimulatedImu, BadInputIsRefusedByName) {
  Trace trace;
  trace.sample_rate_hz = 500.0;
  trace.t_s = {0.0, 0.002, 0.004};
  trace.x_m = trace.y_m = trace.z_m = {0.0, 0.0, 0.0};
  Result<std::vector<ImuSample>> bad = SimulateImu(trace, {0.0, 0.0}, Quiet(), 1);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("differ in length"), std::string::npos);
  ImuNoise negative = Quiet();
  negative.accel_bias_walk = -1.0;
  bad = SimulateImu(trace, {0.0, 0.0, 0.0}, negative, 1);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.message().find("accel_bias_walk"), std::string::npos);
}

}  // namespace
}  // namespace gaitopt::sim
