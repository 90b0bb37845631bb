// The simulator's IMU: what an accelerometer and an attitude filter on the QRHex body would report, made
// from a trial recorded at the IMU's rate (the body centre's track and pitch, QrhexModel at
// TrialSpec::sample_rate_hz = the IMU's rate). The body's true acceleration is the central second difference
// of the centre's position (the mean acceleration over +-one sample, as an IMU's anti-alias filter
// averages); the accelerometer reads the specific force a + g z-hat in the body frame, with white noise,
// a turn-on bias and a bias random walk per axis; the orientation it reports is the true pitch plus the
// attitude filter's error (a per-trial offset and white noise). The planar model has no roll or yaw.
//
// The gyroscope reads the body's angular rate (the planar model turns about its y axis only: a nose-up
// pitch rate is a negative rate about +y) with white noise, a turn-on bias and a bias random walk.
//
// Noise defaults are an assumed consumer MEMS part (BMI088-class datasheet figures, not measured here):
// accelerometer noise density 150 ug/sqrt(Hz), bias random walk 3e-3 m/s^2/sqrt(s), a residual turn-on bias
// of 0.05 m/s^2 after calibration; gyroscope noise density 0.014 deg/s/sqrt(Hz), a residual bias of
// 0.1 deg/s, bias random walk 1e-4 rad/s/sqrt(s); attitude error 1 degree per trial and 0.2 degree per
// sample. ImuSensor draws the gyroscope's noise from a stream of its own, so the accelerometer and
// attitude readings of a seed do not depend on it. Pure functions of their inputs and seed; any thread
// (an ImuSensor is one sensor: one thread at a time).
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "gait/imu.h"
#include "gait/status.h"
#include "gait/trace.h"

namespace gaitopt::sim {

struct ImuNoise {
  double accel_noise_density = 150e-6 * kStandardGravity;  // m/s^2 / sqrt(Hz), white, per axis
  double accel_bias_sd = 0.05;                              // m/s^2, turn-on bias per axis (per trial)
  double accel_bias_walk = 3e-3;                            // m/s^2 / sqrt(s), bias random walk per axis
  double attitude_offset_sd_rad = 0.0175;                   // the filter's pitch error held over a trial
  double attitude_noise_sd_rad = 0.0035;                    // and its sample-to-sample jitter
  double gyro_noise_density = 2.44e-4;                      // rad/s / sqrt(Hz), white (0.014 deg/s/sqrt(Hz))
  double gyro_bias_sd = 1.75e-3;                            // rad/s, turn-on bias (0.1 deg/s)
  double gyro_bias_walk = 1e-4;                             // rad/s / sqrt(s)

  // True when every figure is finite and >= 0; otherwise *why names it.
  bool Valid(std::string* why) const;
};

// Where the IMU sits on the body: its position relative to the body centre (the point motion capture
// tracks and the cost's height is of), in the body frame (x forward, z up when level), m. Its axes are the
// body's. {0, 0}: at the centre.
struct ImuMount {
  double x_m = 0.0;
  double z_m = 0.0;
};

// The IMU's world position (x, z) on a body whose centre is at (x_m, z_m) with a nose-up pitch.
inline std::pair<double, double> MountPosition(const ImuMount& mount, double x_m, double z_m, double pitch_rad) {
  const double c = std::cos(pitch_rad), s = std::sin(pitch_rad);
  return {x_m + c * mount.x_m - s * mount.z_m, z_m + s * mount.x_m + c * mount.z_m};
}

// The vector from an IMU at `mount` to the body centre, in the IMU's frame (SpecificForceAt's lever arm).
inline Vector3 LeverArmToCentre(const ImuMount& mount) { return {-mount.x_m, 0.0, -mount.z_m}; }

// One IMU reading: its orientation (body to world, z up), the accelerometer's specific force in the body
// frame, m/s^2, and the gyroscope's angular rate in the body frame, rad/s, at t_s.
struct ImuSample {
  double t_s = 0.0;
  Quaternion orientation;
  Vector3 specific_force;
  Vector3 angular_velocity;
};

// The body-to-world rotation of a nose-up pitch in the x-z plane (x forward, z up): about +y by -pitch.
Quaternion PitchOrientation(double pitch_rad);

// One IMU read sample by sample, for a body whose true motion is known at each reading (the emulator, in
// real time): its bias and attitude offset are drawn at construction, its white noise and bias walk at
// each Read. Readings must come at rate_hz (the white noise's sd and the walk's step assume it).
class ImuSensor {
 public:
  // noise.Valid() and rate_hz > 0 required (assert: a programmer error).
  ImuSensor(const ImuNoise& noise, double rate_hz, std::uint64_t seed);
  ~ImuSensor();
  ImuSensor(ImuSensor&&) noexcept;
  ImuSensor& operator=(ImuSensor&&) noexcept;

  // The reading at t_s of a body with world-frame acceleration (accel_x, accel_z), m/s^2, pitch (nose up)
  // and pitch rate.
  ImuSample Read(double t_s, double accel_x_mps2, double accel_z_mps2, double pitch_rad, double pitch_rate_radps);

 private:
  struct Streams;
  ImuNoise noise_;
  double white_sd_, walk_step_, gyro_white_sd_, gyro_walk_step_;
  double bias_x_, bias_z_, attitude_offset_, gyro_bias_;
  std::unique_ptr<Streams> streams_;
};

// The IMU's readings at each sample of `centre` (the body centre at the IMU's rate, uniform, at least 3
// samples) with pitch_rad of the same length, through an ImuSensor, for an IMU at `mount`: the
// acceleration is the central second difference of the IMU's own track (MountPosition) and the pitch rate
// the central difference of the pitch (one-sided at the ends).
// noise.Valid() required; all-zero noise gives the true specific force, orientation and rate. Fails, naming the problem, on mismatched lengths or too few samples.
Result<std::vector<ImuSample>> SimulateImu(const Trace& centre, const std::vector<double>& pitch_rad,
                                           const ImuNoise& noise, std::uint64_t seed, const ImuMount& mount = {});

// How many IMU samples there are per motion-capture sample: imu_rate_hz / capture_rate_hz, which must be a
// whole number >= 1 (the capture is every stride-th sample of a track recorded at the IMU's rate); fails,
// naming both rates, otherwise.
Result<std::size_t> CaptureStride(double imu_rate_hz, double capture_rate_hz);
// What motion capture at capture_rate_hz sees of a track recorded at the IMU's rate fine.sample_rate_hz:
// every CaptureStride-th sample from the first.
Result<Trace> CaptureOf(const Trace& fine, double capture_rate_hz);

// The world-frame vertical acceleration, gravity removed, of each reading (gaitopt::VerticalAcceleration),
// at the point lever_arm from the IMU (its frame; zero: the IMU's own): SpecificForceAt with the gyroscope's
// reading and its derivative (AngularAccelerations over the readings' times), as a robot compensates.
Result<std::vector<double>> VerticalAccelerations(const std::vector<ImuSample>& samples, const Vector3& lever_arm = {});

}  // namespace gaitopt::sim
