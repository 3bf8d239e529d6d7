// Rigid transforms, the correction convention and the error metrics.
#include "core/units.h"
#include "core/calibration.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/random.h"

namespace calica {
namespace {

constexpr double kDeg = kRadPerDeg;

Calibration KittiLike() {
  Calibration c;
  c.cam_from_lidar = Rigid3d(QuaternionFromEulerXYZ(Eigen::Vector3d(-M_PI / 2, 0, -M_PI / 2)), Eigen::Vector3d(0.06, -0.08, -0.27));
  return c;
}

TEST(Rigid3d, ComposeInverseIsIdentity) {
  RandomStream rng(1, 0, 0, "rigid");
  for (int i = 0; i < 100; ++i) {
    const Rigid3d a(QuaternionFromRotationVector(Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal())),
                    Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()));
    const Rigid3d id = a * a.Inverse();
    EXPECT_LT(RotationAngle(id.rotation), 1e-12);
    EXPECT_LT(id.translation.norm(), 1e-12);
    const Eigen::Vector3d x(rng.Normal(), rng.Normal(), rng.Normal());
    EXPECT_LT((a.Inverse() * (a * x) - x).norm(), 1e-12);
    EXPECT_LT((Rigid3d::FromMatrix(a.ToMatrix()) * x - a * x).norm(), 1e-12);
  }
}

// Rotation vector <-> quaternion at the angles calibration drift lives at.
class TinyAngles : public ::testing::TestWithParam<double> {};

TEST_P(TinyAngles, RotationVectorRoundTrip) {
  const double angle = GetParam();
  RandomStream rng(2, 0, 0, "tiny");
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d axis = Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()).normalized();
    const Eigen::Vector3d rv = axis * angle;
    const Eigen::Quaterniond q = QuaternionFromRotationVector(rv);
    // Relative accuracy: the quaternion's vector part carries the angle with
    // full double precision (no acos), so the error is ~1e-16 of the angle.
    EXPECT_LT((RotationVectorFromQuaternion(q) - rv).norm(), 1e-12 * angle);
    EXPECT_NEAR(RotationAngle(q), angle, 1e-12 * angle);
    const Eigen::Vector3d euler(rng.Uniform(-angle, angle), rng.Uniform(-angle, angle), rng.Uniform(-angle, angle));
    EXPECT_LT((EulerXYZFromQuaternion(QuaternionFromEulerXYZ(euler)) - euler).norm(), 1e-12 * angle);
  }
}

TEST_P(TinyAngles, CorrectionRoundTrip) {
  const double angle = GetParam();
  const Calibration believed = KittiLike();
  RandomStream rng(3, 0, 0, "corr");
  for (int i = 0; i < 100; ++i) {
    Correction c;
    c.df = rng.Uniform(-100, 100);
    c.dxi = rng.Uniform(-0.48, 0.48);
    c.delta = Rigid3d(QuaternionFromRotationVector(Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal()).normalized() * angle),
                      Eigen::Vector3d(rng.Uniform(-0.2, 0.2), rng.Uniform(-0.2, 0.2), rng.Uniform(-0.2, 0.2)));
    const Calibration truth = ApplyCorrection(believed, c);
    const Correction back = CorrectionBetween(believed, truth);
    EXPECT_NEAR(back.df, c.df, 1e-12);
    EXPECT_NEAR(back.dxi, c.dxi, 1e-12);
    // Compare the recovered delta to the applied one: the angle of
    // back^-1 * c must be tiny relative to the applied angle.
    EXPECT_LT(RotationAngle(back.delta.rotation * c.delta.rotation.conjugate()), 1e-15 + 1e-9 * angle);
    EXPECT_LT((back.delta.translation - c.delta.translation).norm(), 1e-12);
  }
}

INSTANTIATE_TEST_SUITE_P(Core, TinyAngles, ::testing::Values(1e-8, 1e-5, 2.0 * kDeg));

TEST(Errors, KnownPerturbationIsReturned) {
  const Calibration truth = KittiLike();
  // A perturbation of 0.3 deg roll, -0.2 deg pitch, 0.1 deg yaw and
  // (0.05, -0.02, 0.01) m on the camera side, plus df = 7 and dxi = 0.02.
  const Eigen::Vector3d euler_deg(0.3, -0.2, 0.1);
  Correction c;
  c.df = 7;
  c.dxi = 0.02;
  c.delta = Rigid3d(QuaternionFromEulerXYZ(euler_deg * kDeg), Eigen::Vector3d(0.05, -0.02, 0.01));
  Calibration pred = ApplyCorrection(truth, c);
  const CalibrationErrors e = ComputeErrors(pred, truth);
  EXPECT_NEAR(e.rot_axis_deg.x(), 0.3, 1e-10);
  EXPECT_NEAR(e.rot_axis_deg.y(), 0.2, 1e-10);
  EXPECT_NEAR(e.rot_axis_deg.z(), 0.1, 1e-10);
  EXPECT_NEAR(e.rot_axis_mean_deg, 0.2, 1e-10);
  EXPECT_NEAR(e.trans_axis_m.x(), 0.05, 1e-12);
  EXPECT_NEAR(e.trans_axis_m.y(), 0.02, 1e-12);
  EXPECT_NEAR(e.trans_axis_m.z(), 0.01, 1e-12);
  EXPECT_NEAR(e.trans_norm_m, std::sqrt(0.05 * 0.05 + 0.02 * 0.02 + 0.01 * 0.01), 1e-12);
  EXPECT_NEAR(e.trans_axis_mean_m, (0.05 + 0.02 + 0.01) / 3, 1e-12);
  EXPECT_NEAR(e.f_err_px, 7, 1e-12);
  EXPECT_NEAR(e.xi_err, 0.02, 1e-12);
  // Geodesic angle of a single-axis perturbation equals that angle.
  c.delta = Rigid3d(QuaternionFromEulerXYZ(Eigen::Vector3d(0, 0, 1.5 * kDeg)), Eigen::Vector3d::Zero());
  EXPECT_NEAR(ComputeErrors(ApplyCorrection(truth, c), truth).rot_geodesic_deg, 1.5, 1e-10);
  // Zero error for identical calibrations.
  const CalibrationErrors zero = ComputeErrors(truth, truth);
  EXPECT_NEAR(zero.rot_geodesic_deg, 0.0, 1e-12);  // q * q^-1 rounds to ~1e-16
  EXPECT_NEAR(zero.trans_norm_m, 0.0, 1e-15);
}

// Image-space errors against closed forms on a pinhole (xi = 0) rig.
TEST(Errors, ImageSpaceErrorsMatchClosedForms) {
  const Calibration truth = KittiLike();
  const CalibrationErrors zero = ComputeErrors(truth, truth);
  EXPECT_NEAR(zero.field_rms_px, 0.0, 1e-9);
  EXPECT_NEAR(zero.overlay_rms_px, 0.0, 1e-9);
  // f scaled by s: pixel (u, v) moves by (s - 1) (u - cx, v - cy); the RMS of
  // that over the 33 x 13 grid, computed here directly.
  Calibration scaled = truth;
  scaled.f *= 1.02;
  double ss = 0;
  for (int j = 0; j < 13; ++j)
    for (int i = 0; i < 33; ++i) {
      const double du = i * (truth.width - 1.0) / 32 - truth.cx, dv = j * (truth.height - 1.0) / 12 - truth.cy;
      ss += 0.02 * 0.02 * (du * du + dv * dv);
    }
  const CalibrationErrors e = ComputeErrors(scaled, truth);
  EXPECT_NEAR(e.field_rms_px, std::sqrt(ss / (33 * 13)), 1e-6);
  EXPECT_NEAR(e.overlay_rms_px, e.field_rms_px, 1e-6);  // extrinsics exact: overlay = field
  // A camera-side translation of 0.1 m along x, intrinsics exact: a point at
  // range r along a ray of z-component c moves by f * 0.1 / (r c); the field
  // does not move.
  Calibration shifted = truth;
  shifted.cam_from_lidar = Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.1, 0, 0)) * truth.cam_from_lidar;
  ss = 0;
  for (int j = 0; j < 13; ++j)
    for (int i = 0; i < 33; ++i) {
      const Eigen::Vector3d ray = Eigen::Vector3d((i * (truth.width - 1.0) / 32 - truth.cx) / truth.f,
                                                  (j * (truth.height - 1.0) / 12 - truth.cy) / truth.f, 1).normalized();
      for (double r : {10.0, 30.0}) ss += std::pow(truth.f * 0.1 / (r * ray.z()), 2);
    }
  const CalibrationErrors t = ComputeErrors(shifted, truth);
  EXPECT_NEAR(t.field_rms_px, 0.0, 1e-9);
  EXPECT_NEAR(t.overlay_rms_px, std::sqrt(ss / (2 * 33 * 13)), 1e-6);
}

TEST(SampleDeviation, StaysInRangesAndIsDeterministic) {
  DeviationRanges r;
  ASSERT_EQ(r.Check(), "");
  double max_df = 0, max_rot = 0, max_t = 0;
  for (uint64_t i = 0; i < 5000; ++i) {
    const uint64_t key = HashKey(7, i, 0, HashPurpose("deviation"));
    const Correction a = SampleDeviation(r, key);
    const Correction b = SampleDeviation(r, key);
    EXPECT_EQ(a.df, b.df);
    EXPECT_EQ(a.delta.rotation.coeffs(), b.delta.rotation.coeffs());
    EXPECT_LE(std::abs(a.df), 100.0);
    EXPECT_LE(std::abs(a.dxi), 0.48);
    const Eigen::Vector3d euler = EulerXYZFromQuaternion(a.delta.rotation) / kDeg;
    EXPECT_LE(euler.cwiseAbs().maxCoeff(), 2.0 + 1e-9);
    EXPECT_LE(a.delta.translation.cwiseAbs().maxCoeff(), 0.2);
    max_df = std::max(max_df, std::abs(a.df));
    max_rot = std::max(max_rot, euler.cwiseAbs().maxCoeff());
    max_t = std::max(max_t, a.delta.translation.cwiseAbs().maxCoeff());
  }
  // Uniform sampling reaches near the bounds in 5000 draws.
  EXPECT_GT(max_df, 99.0);
  EXPECT_GT(max_rot, 1.98);
  EXPECT_GT(max_t, 0.198);
  DeviationRanges bad;
  bad.f_px = -1;
  EXPECT_NE(bad.Check(), "");
}

TEST(Calibration, ValidateRejectsBadValues) {
  Calibration c = KittiLike();
  EXPECT_EQ(c.Validate(), "");
  c.f = std::nan("");
  EXPECT_NE(c.Validate(), "");
  c = KittiLike();
  c.xi = -0.1;
  EXPECT_NE(c.Validate(), "");
  // The domain bounds: xi 3 is the last valid value, 5 is not; f and the
  // image sides have upper bounds too.
  c = KittiLike();
  c.xi = kMaxXi;
  EXPECT_EQ(c.Validate(), "");
  c.xi = 5;
  EXPECT_EQ(c.Validate(), "xi must be <= 3");
  c = KittiLike();
  c.f = 2e5;
  EXPECT_NE(c.Validate(), "");
  c = KittiLike();
  c.width = kMaxImageSidePx + 1;
  EXPECT_NE(c.Validate(), "");
}

}  // namespace
}  // namespace calica
