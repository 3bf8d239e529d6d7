// The tangent of theta at a reference theta: the 8 numbers a small change of
// the estimated calibration is written in, shared by the tracker's filter
// state (calica/tracker/tracker.h), the drift profiles' deviations (scenes/drift.h)
// and the deviation plots of the reports (validation/frame_record.h).
//
//   x = (df [px], dxi [-], rot [rad, rotation vector, camera frame], trans [m])
//
// in the correction convention of core/calibration.h: at a reference theta_r,
//   theta = ApplyCorrection(theta_r, x.ToCorrection()),
//   f = f_r + df, xi = xi_r + dxi,
//   cam_from_lidar = (QuaternionFromRotationVector(rot), trans) * cam_from_lidar_r,
// and ThetaTangent::Between(theta_r, theta) gives x back (the rotation vector
// has |rot| <= pi). At the small angles of drift and tracking the components
// of rot equal roll, pitch, yaw to second order.
#pragma once

#include <Eigen/Core>

#include "core/calibration.h"
#include "core/rigid3.h"

namespace calica {

struct ThetaTangent {
  static constexpr int kDim = 8;
  using Vector = Eigen::Matrix<double, kDim, 1>;
  // Offsets of the parts in Vector: intrinsics (df, dxi), rotation, translation.
  static constexpr int kIntrinsics = 0, kRotation = 2, kTranslation = 5;

  double df = 0.0;
  double dxi = 0.0;
  Eigen::Vector3d rot = Eigen::Vector3d::Zero();    // rotation vector [rad]
  Eigen::Vector3d trans = Eigen::Vector3d::Zero();  // [m]

  static ThetaTangent Of(const Correction& c) {
    ThetaTangent x;
    x.df = c.df;
    x.dxi = c.dxi;
    x.rot = RotationVectorFromQuaternion(c.delta.rotation);
    x.trans = c.delta.translation;
    return x;
  }
  // The tangent at `reference` that takes it to `theta` (CorrectionBetween).
  static ThetaTangent Between(const Calibration& reference, const Calibration& theta) {
    return Of(CorrectionBetween(reference, theta));
  }
  static ThetaTangent FromVector(const Vector& v) {
    ThetaTangent x;
    x.df = v[0];
    x.dxi = v[1];
    x.rot = v.segment<3>(kRotation);
    x.trans = v.segment<3>(kTranslation);
    return x;
  }

  Correction ToCorrection() const {
    Correction c;
    c.df = df;
    c.dxi = dxi;
    c.delta = Rigid3d(QuaternionFromRotationVector(rot), trans);
    return c;
  }
  Vector ToVector() const {
    Vector v;
    v << df, dxi, rot, trans;
    return v;
  }
};

}  // namespace calica
