// Trials without motion capture: the body's vertical acceleration in the world frame from an on-board IMU,
// from the orientation it reports and the specific force its accelerometer measures. The height spectrum
// of eq. 2 is then computed from that acceleration (cost.h, SpectrumOfAcceleration).
//
// Conventions are those of sensor_msgs/Imu: `orientation` rotates body-frame vectors into the world frame
// (z up), and `specific_force` is the accelerometer's reading in the body frame, which at rest on level
// ground is (0, 0, +g). The body's acceleration in the world is R(q) f - (0, 0, g).
// Pure functions; any thread.
#pragma once

#include <vector>

#include "gait/status.h"

namespace gaitopt {

inline constexpr double kStandardGravity = 9.80665;  // m/s^2, what IMU drivers use

struct Quaternion {
  double w = 1.0, x = 0.0, y = 0.0, z = 0.0;
};

struct Vector3 {
  double x = 0.0, y = 0.0, z = 0.0;
  bool IsZero() const { return x == 0.0 && y == 0.0 && z == 0.0; }
};

// The specific force at a point P rigidly attached to the IMU, from the IMU's reading: lever_arm is the
// vector from the IMU to P and angular_velocity / angular_acceleration the IMU's, all in the IMU's frame.
// Rigid-body kinematics, f + alpha x r + omega x (omega x r): gravity is the same at both points. An IMU is
// seldom where the body's height is measured; on a pitching body the two differ by more than the height's
// own acceleration (3 rad/s and 100 rad/s^2 over 10 cm: 1 and 10 m/s^2).
Vector3 SpecificForceAt(const Vector3& specific_force, const Vector3& angular_velocity,
                        const Vector3& angular_acceleration, const Vector3& lever_arm);

// The angular acceleration at each of n readings of the angular velocity omega[k] at times t_s[k]
// (ascending): the central difference (omega[k+1] - omega[k-1]) / (t[k+1] - t[k-1]), one-sided at the ends;
// where the span is not positive (repeated stamps) the previous reading's value (0 for the first). Sizes
// must match; n < 2 gives zeros.
std::vector<Vector3> AngularAccelerations(const std::vector<double>& t_s, const std::vector<Vector3>& omega);

// (R(q) f)_z - gravity, m/s^2, with q normalised first: the world-frame vertical acceleration of the body,
// gravity removed. Fails, naming the input, when a component is not finite or q has (near) zero length.
Result<double> VerticalAcceleration(const Quaternion& orientation, const Vector3& specific_force,
                                    double gravity_mps2 = kStandardGravity);

}  // namespace gaitopt
