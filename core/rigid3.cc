#include "core/rigid3.h"

#include <cmath>

namespace calica {

Eigen::Quaterniond QuaternionFromRotationVector(const Eigen::Vector3d& rotvec) {
  const double angle = rotvec.norm();
  const double half = 0.5 * angle;
  // sin(half)/angle, with its series below 1e-4 rad (error < 1e-17).
  const double s = angle < 1e-4 ? 0.5 - angle * angle / 48.0 : std::sin(half) / angle;
  return Eigen::Quaterniond(std::cos(half), s * rotvec.x(), s * rotvec.y(), s * rotvec.z()).normalized();
}

Eigen::Vector3d RotationVectorFromQuaternion(const Eigen::Quaterniond& q_in) {
  Eigen::Quaterniond q = q_in.normalized();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // shortest rotation
  const double vn = q.vec().norm();
  if (vn < 1e-300) return Eigen::Vector3d::Zero();
  const double angle = 2.0 * std::atan2(vn, q.w());
  return q.vec() * (angle / vn);
}

double RotationAngle(const Eigen::Quaterniond& q) {
  const Eigen::Quaterniond n = q.normalized();
  return 2.0 * std::atan2(n.vec().norm(), std::abs(n.w()));
}

Eigen::Quaterniond QuaternionFromEulerXYZ(const Eigen::Vector3d& abc) {
  return (Eigen::AngleAxisd(abc.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(abc.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(abc.x(), Eigen::Vector3d::UnitX()))
      .normalized();
}

Eigen::Vector3d EulerXYZFromQuaternion(const Eigen::Quaterniond& q) {
  const Eigen::Matrix3d r = q.normalized().toRotationMatrix();
  // R = Rz(c) Ry(b) Rx(a): r20 = -sin b, r21 = cos b sin a, r22 = cos b cos a,
  // r10 = sin c cos b, r00 = cos c cos b.
  const double b = std::atan2(-r(2, 0), std::hypot(r(2, 1), r(2, 2)));
  const double a = std::atan2(r(2, 1), r(2, 2));
  const double c = std::atan2(r(1, 0), r(0, 0));
  return Eigen::Vector3d(a, b, c);
}

}  // namespace calica
