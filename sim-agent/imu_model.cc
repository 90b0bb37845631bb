#include "sim-agent/imu_model.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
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
                                                   {"attitude_noise_sd_rad", attitude_noise_sd_rad}};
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

Result<std::vector<ImuSample>> SimulateImu(const Trace& centre, const std::vector<double>& pitch_rad,
                                           const ImuNoise& noise, std::uint64_t seed) {
  if (std::string why; !noise.Valid(&why)) return Status::InvalidArgument(why);
  const std::size_t n = centre.t_s.size();
  if (centre.x_m.size() != n || centre.z_m.size() != n || pitch_rad.size() != n)
    return Status::InvalidArgument("IMU simulation: the trace's t_s, x_m, z_m and the pitch differ in length");
  if (n < 3) return Status::InvalidArgument("IMU simulation: fewer than 3 samples");
  if (!(centre.sample_rate_hz > 0.0) || !std::isfinite(centre.sample_rate_hz))
    return Status::InvalidArgument("IMU simulation: the trace's sample_rate_hz must be positive");
  const double fs = centre.sample_rate_hz, period = 1.0 / fs;
  Gaussian gaussian(seed);
  const double white = noise.accel_noise_density * std::sqrt(fs);  // sd per sample
  const double walk = noise.accel_bias_walk * std::sqrt(period);    // bias step per sample
  double bias_x = gaussian(noise.accel_bias_sd), bias_z = gaussian(noise.accel_bias_sd);
  const double attitude_offset = gaussian(noise.attitude_offset_sd_rad);
  std::vector<ImuSample> samples(n);
  for (std::size_t k = 0; k < n; ++k) {
    // The central second difference, one-sided at the ends (the neighbour's value).
    const std::size_t i = std::clamp<std::size_t>(k, 1, n - 2);
    const double ax = (centre.x_m[i + 1] - 2.0 * centre.x_m[i] + centre.x_m[i - 1]) / (period * period);
    const double az = (centre.z_m[i + 1] - 2.0 * centre.z_m[i] + centre.z_m[i - 1]) / (period * period);
    // Specific force in the world, then in the body frame: R^T of a rotation about +y by -pitch.
    const double fx = ax, fz = az + kStandardGravity;
    const double c = std::cos(pitch_rad[k]), s = std::sin(pitch_rad[k]);
    const double body_x = c * fx + s * fz, body_z = -s * fx + c * fz;
    samples[k].t_s = centre.t_s[k];
    samples[k].specific_force = {body_x + bias_x + gaussian(white), 0.0, body_z + bias_z + gaussian(white)};
    samples[k].orientation = PitchOrientation(pitch_rad[k] + attitude_offset + gaussian(noise.attitude_noise_sd_rad));
    bias_x += gaussian(walk);
    bias_z += gaussian(walk);
  }
  return samples;
}

Result<std::vector<double>> VerticalAccelerations(const std::vector<ImuSample>& samples) {
  std::vector<double> accel(samples.size());
  for (std::size_t k = 0; k < samples.size(); ++k) {
    Result<double> a = VerticalAcceleration(samples[k].orientation, samples[k].specific_force);
    if (!a.ok()) return Status::InvalidArgument("IMU sample " + std::to_string(k) + ": " + a.message());
    accel[k] = *a;
  }
  return accel;
}

}  // namespace gaitopt::sim
