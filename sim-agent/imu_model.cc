#include "sim-agent/imu_model.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numbers>
#include <random>
#include <tuple>
#include <utility>

namespace gaitopt::sim {
namespace {

// Box-Muller over std::mt19937_64's fixed sequence, so a seed gives the same noise on every platform.
class Gaussian {
 public:
  explicit Gaussian(std::uint64_t seed) : random_(seed) {}
  double operator()(double sd) {
    const double u = 1.0 - Unit(), v = Unit();
    return sd * std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * std::numbers::pi * v);
  }

 private:
  double Unit() { return static_cast<double>(random_() >> 11) * 0x1.0p-53; }
  std::mt19937_64 random_;
};

}  // namespace

bool ImuNoise::Valid(std::string* why) const {
  const std::pair<const char*, double> fields[] = {{"accel_noise_density", accel_noise_density},
                                                   {"accel_bias_sd", accel_bias_sd},
                                                   {"accel_bias_walk", accel_bias_walk},
                                                   {"attitude_offset_sd_rad", attitude_offset_sd_rad},
                                                   {"attitude_noise_sd_rad", attitude_noise_sd_rad},
                                                   {"gyro_noise_density", gyro_noise_density},
                                                   {"gyro_bias_sd", gyro_bias_sd},
                                                   {"gyro_bias_walk", gyro_bias_walk}};
  for (const auto& [name, value] : fields) {
    if (!std::isfinite(value) || value < 0.0) {
      if (why != nullptr) *why = std::string("IMU noise ") + name + " must be finite and >= 0";
      return false;
    }
  }
  return true;
}

Quaternion PitchOrientation(double pitch_rad) {
  return {std::cos(-0.5 * pitch_rad), 0.0, std::sin(-0.5 * pitch_rad), 0.0};
}

// The accelerometer and attitude stream, and the gyroscope's (seeded apart, see the header).
struct ImuSensor::Streams {
  Streams(std::uint64_t seed) : accel(seed), gyro(seed ^ 0x9e3779b97f4a7c15ULL) {}
  Gaussian accel, gyro;
};

ImuSensor::ImuSensor(const ImuNoise& noise, double rate_hz, std::uint64_t seed)
    : noise_(noise), streams_(std::make_unique<Streams>(seed)) {
  assert(noise.Valid(nullptr) && rate_hz > 0.0);
  white_sd_ = noise.accel_noise_density * std::sqrt(rate_hz);  // sd per sample
  walk_step_ = noise.accel_bias_walk / std::sqrt(rate_hz);      // bias step per sample
  gyro_white_sd_ = noise.gyro_noise_density * std::sqrt(rate_hz);
  gyro_walk_step_ = noise.gyro_bias_walk / std::sqrt(rate_hz);
  bias_x_ = streams_->accel(noise.accel_bias_sd);
  bias_z_ = streams_->accel(noise.accel_bias_sd);
  attitude_offset_ = streams_->accel(noise.attitude_offset_sd_rad);
  gyro_bias_ = streams_->gyro(noise.gyro_bias_sd);
}

ImuSensor::~ImuSensor() = default;
ImuSensor::ImuSensor(ImuSensor&&) noexcept = default;
ImuSensor& ImuSensor::operator=(ImuSensor&&) noexcept = default;

ImuSample ImuSensor::Read(double t_s, double accel_x_mps2, double accel_z_mps2, double pitch_rad, double pitch_rate_radps) {
  Gaussian& gaussian = streams_->accel;
  // Specific force in the world, then in the body frame: R^T of a rotation about +y by -pitch.
  const double fx = accel_x_mps2, fz = accel_z_mps2 + kStandardGravity;
  const double c = std::cos(pitch_rad), s = std::sin(pitch_rad);
  const double body_x = c * fx + s * fz, body_z = -s * fx + c * fz;
  ImuSample sample;
  sample.t_s = t_s;
  sample.specific_force = {body_x + bias_x_ + gaussian(white_sd_), 0.0, body_z + bias_z_ + gaussian(white_sd_)};
  sample.orientation = PitchOrientation(pitch_rad + attitude_offset_ + gaussian(noise_.attitude_noise_sd_rad));
  sample.angular_velocity = {0.0, -pitch_rate_radps + gyro_bias_ + streams_->gyro(gyro_white_sd_), 0.0};
  bias_x_ += gaussian(walk_step_);
  bias_z_ += gaussian(walk_step_);
  gyro_bias_ += streams_->gyro(gyro_walk_step_);
  return sample;
}

Result<std::vector<ImuSample>> SimulateImu(const Trace& centre, const std::vector<double>& pitch_rad,
                                           const ImuNoise& noise, std::uint64_t seed, const ImuMount& mount) {
  if (std::string why; !noise.Valid(&why)) return Status::InvalidArgument(why);
  const std::size_t n = centre.t_s.size();
  if (centre.x_m.size() != n || centre.z_m.size() != n || pitch_rad.size() != n)
    return Status::InvalidArgument("IMU simulation: the trace's t_s, x_m, z_m and the pitch differ in length");
  if (n < 3) return Status::InvalidArgument("IMU simulation: fewer than 3 samples");
  if (!(centre.sample_rate_hz > 0.0) || !std::isfinite(centre.sample_rate_hz))
    return Status::InvalidArgument("IMU simulation: the trace's sample_rate_hz must be positive");
  const double fs = centre.sample_rate_hz, period = 1.0 / fs;
  // The IMU's own track; at the centre, the centre's (bit for bit).
  std::vector<double> x = centre.x_m, z = centre.z_m;
  if (mount.x_m != 0.0 || mount.z_m != 0.0)
    for (std::size_t k = 0; k < n; ++k) std::tie(x[k], z[k]) = MountPosition(mount, x[k], z[k], pitch_rad[k]);
  ImuSensor sensor(noise, fs, seed);
  std::vector<ImuSample> samples(n);
  for (std::size_t k = 0; k < n; ++k) {
    // The central second difference, one-sided at the ends (the neighbour's value).
    const std::size_t i = std::clamp<std::size_t>(k, 1, n - 2);
    const double ax = (x[i + 1] - 2.0 * x[i] + x[i - 1]) / (period * period);
    const double az = (z[i + 1] - 2.0 * z[i] + z[i - 1]) / (period * period);
    const double pitch_rate = (pitch_rad[i + 1] - pitch_rad[i - 1]) / (2.0 * period);
    samples[k] = sensor.Read(centre.t_s[k], ax, az, pitch_rad[k], pitch_rate);
  }
  return samples;
}

Result<std::size_t> CaptureStride(double imu_rate_hz, double capture_rate_hz) {
  const double ratio = imu_rate_hz / capture_rate_hz;
  if (!(ratio >= 1.0) || !std::isfinite(ratio) || std::abs(ratio - std::round(ratio)) > 1e-9)
    return Status::InvalidArgument("the IMU's rate " + std::to_string(imu_rate_hz) +
                                   " Hz is not a whole multiple of the capture's " + std::to_string(capture_rate_hz) + " Hz");
  return static_cast<std::size_t>(std::llround(ratio));
}

Result<Trace> CaptureOf(const Trace& fine, double capture_rate_hz) {
  Result<std::size_t> stride = CaptureStride(fine.sample_rate_hz, capture_rate_hz);
  if (!stride.ok()) return stride.status();
  Trace coarse;
  coarse.sample_rate_hz = capture_rate_hz;
  for (std::size_t k = 0; k < fine.t_s.size(); k += *stride) {
    coarse.t_s.push_back(fine.t_s[k]);
    coarse.x_m.push_back(fine.x_m[k]);
    coarse.y_m.push_back(fine.y_m[k]);
    coarse.z_m.push_back(fine.z_m[k]);
  }
  return coarse;
}

Result<std::vector<double>> VerticalAccelerations(const std::vector<ImuSample>& samples, const Vector3& lever_arm) {
  const bool compensate = !lever_arm.IsZero();
  std::vector<Vector3> alpha;
  if (compensate) {
    std::vector<double> t(samples.size());
    std::vector<Vector3> omega(samples.size());
    for (std::size_t k = 0; k < samples.size(); ++k) {
      t[k] = samples[k].t_s;
      omega[k] = samples[k].angular_velocity;
    }
    alpha = AngularAccelerations(t, omega);
  }
  std::vector<double> accel(samples.size());
  for (std::size_t k = 0; k < samples.size(); ++k) {
    const Vector3 force = compensate ? SpecificForceAt(samples[k].specific_force, samples[k].angular_velocity, alpha[k], lever_arm)
                                     : samples[k].specific_force;
    Result<double> a = VerticalAcceleration(samples[k].orientation, force);
    if (!a.ok()) return Status::InvalidArgument("IMU sample " + std::to_string(k) + ": " + a.message());
    accel[k] = *a;
  }
  return accel;
}

}  // namespace gaitopt::sim
