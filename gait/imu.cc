#include "gait/imu.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace gaitopt {

namespace {

Vector3 Cross(const Vector3& a, const Vector3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}

}  // namespace

Vector3 SpecificForceAt(const Vector3& f, const Vector3& omega, const Vector3& alpha, const Vector3& r) {
  const Vector3 tangential = Cross(alpha, r), centripetal = Cross(omega, Cross(omega, r));
  return {f.x + tangential.x + centripetal.x, f.y + tangential.y + centripetal.y, f.z + tangential.z + centripetal.z};
}

std::vector<Vector3> AngularAccelerations(const std::vector<double>& t_s, const std::vector<Vector3>& omega) {
  const std::size_t n = std::min(t_s.size(), omega.size());
  std::vector<Vector3> alpha(n);
  if (n < 2) return alpha;
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t before = k == 0 ? 0 : k - 1, after = k + 1 == n ? k : k + 1;
    const double span = t_s[after] - t_s[before];
    if (!(span > 0.0)) {
      if (k > 0) alpha[k] = alpha[k - 1];
      continue;
    }
    alpha[k] = {(omega[after].x - omega[before].x) / span, (omega[after].y - omega[before].y) / span,
                (omega[after].z - omega[before].z) / span};
  }
  return alpha;
}

Result<double> VerticalAcceleration(const Quaternion& q, const Vector3& f, double gravity_mps2) {
  for (double value : {q.w, q.x, q.y, q.z})
    if (!std::isfinite(value)) return Status::InvalidArgument("IMU orientation is not finite");
  for (double value : {f.x, f.y, f.z})
    if (!std::isfinite(value)) return Status::InvalidArgument("IMU linear acceleration is not finite");
  if (!std::isfinite(gravity_mps2)) return Status::InvalidArgument("gravity is not finite");
  const double norm2 = q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z;
  if (!(norm2 > 1e-12)) {
    std::ostringstream message;
    message << "IMU orientation has length " << std::sqrt(norm2) << ": not a rotation";
    return Status::InvalidArgument(message.str());
  }
  // The third row of the rotation matrix of q / |q|, applied to f.
  const double s = 2.0 / norm2;
  const double row_x = s * (q.x * q.z - q.w * q.y);
  const double row_y = s * (q.y * q.z + q.w * q.x);
  const double row_z = 1.0 - s * (q.x * q.x + q.y * q.y);
  return row_x * f.x + row_y * f.y + row_z * f.z - gravity_mps2;
}

}  // namespace gaitopt
