// The simulator's IMU: what an accelerometer and an attitude filter on the QRHex body would report, made
// from a trial recorded at the IMU's rate (the body centre's track and pitch, QrhexModel at
// TrialSpec::sample_rate_hz = the IMU's rate). The body's true acceleration is the central second difference
// of the centre's position (the mean acceleration over +-one sample, as an IMU's anti-alias filter
// averages); the accelerometer reads the specific force a + g z-hat in the body frame, with white noise,
// a turn-on bias and a bias random walk per axis; the orientation it reports is the true pitch plus the
// attitude filter's error (a per-trial offset and white noise). The planar model has no roll or yaw.
//
// Noise defaults are an assumed consumer MEMS part (BMI088-class datasheet figures, not measured here):
// accelerometer noise density 150 ug/sqrt(Hz), bias random walk 3e-3 m/s^2/sqrt(s), a residual turn-on bias
// of 0.05 m/s^2 after calibration, attitude error 1 degree per trial and 0.2 degree per sample.
// Pure functions of their inputs and seed; any thread.
#pragma once

#include <cstdint>
#include <string>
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

  // True when every figure is finite and >= 0; otherwise *why names it.
  bool Valid(std::string* why) const;
};

// One IMU reading: its orientation (body to world, z up) and the accelerometer's specific force in the body
// frame, m/s^2, at t_s.
struct ImuSample {
  double t_s = 0.0;
  Quaternion orientation;
  Vector3 specific_force;
};

// The body-to-world rotation of a nose-up pitch in the x-z plane (x forward, z up): about +y by -pitch.
Quaternion PitchOrientation(double pitch_rad);

// The IMU's readings at each sample of `centre` (the body centre at the IMU's rate, uniform, at least 3
// samples) with pitch_rad of the same length. noise.Valid() required; all-zero noise gives the true
// specific force and orientation. Fails, naming the problem, on mismatched lengths or too few samples.
Result<std::vector<ImuSample>> SimulateImu(const Trace& centre, const std::vector<double>& pitch_rad,
                                           const ImuNoise& noise, std::uint64_t seed);

// The world-frame vertical acceleration, gravity removed, of each reading (gaitopt::VerticalAcceleration).
Result<std::vector<double>> VerticalAccelerations(const std::vector<ImuSample>& samples);

}  // namespace gaitopt::sim
