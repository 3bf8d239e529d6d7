// Rigid transforms named a_from_b: `cam_from_lidar * point_in_lidar` gives the
// point in the camera frame. Rotation is a unit quaternion (Eigen, w x y z).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace calica {

struct Rigid3d {
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  Rigid3d() = default;
  Rigid3d(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) : rotation(q.normalized()), translation(t) {}
  // From a 3x4 [R | t] matrix; R is re-orthonormalised through the quaternion.
  static Rigid3d FromMatrix(const Eigen::Matrix<double, 3, 4>& m) {
    return Rigid3d(Eigen::Quaterniond(Eigen::Matrix3d(m.leftCols<3>())), m.col(3));
  }

  Eigen::Matrix<double, 3, 4> ToMatrix() const {
    Eigen::Matrix<double, 3, 4> m;
    m.leftCols<3>() = rotation.toRotationMatrix();
    m.col(3) = translation;
    return m;
  }
  Rigid3d Inverse() const {
    const Eigen::Quaterniond inv = rotation.conjugate();
    return Rigid3d(inv, -(inv * translation));
  }
  Eigen::Vector3d operator*(const Eigen::Vector3d& point) const { return rotation * point + translation; }
};

// c_from_a = c_from_b * b_from_a
inline Rigid3d operator*(const Rigid3d& c_from_b, const Rigid3d& b_from_a) {
  return Rigid3d(c_from_b.rotation * b_from_a.rotation, c_from_b.rotation * b_from_a.translation + c_from_b.translation);
}

// Rotation vector (axis * angle, radians) <-> quaternion, accurate at tiny
// angles (no acos; small-angle series where the angle underflows).
Eigen::Quaterniond QuaternionFromRotationVector(const Eigen::Vector3d& rotvec);
Eigen::Vector3d RotationVectorFromQuaternion(const Eigen::Quaterniond& q);
// Geodesic angle of a rotation in radians, in [0, pi].
double RotationAngle(const Eigen::Quaterniond& q);

// Euler angles about the frame's own x, y, z axes: R = Rz(c) * Ry(b) * Rx(a).
// In the camera frame (x right, y down, z forward) these are reported as
// roll = a (about x), pitch = b (about y), yaw = c (about z).
Eigen::Quaterniond QuaternionFromEulerXYZ(const Eigen::Vector3d& abc);
Eigen::Vector3d EulerXYZFromQuaternion(const Eigen::Quaterniond& q);

}  // namespace calica
