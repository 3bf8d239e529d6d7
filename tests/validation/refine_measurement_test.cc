// The refinement as the loop's measurement (validation/refine_measurement.h):
// overlapping windows count each frame once, against the information a
// Kalman update adds (k updates with covariance k R carry what one with R
// does), checked on the real tracker.
#include <gtest/gtest.h>

#include <cmath>

#include "calica/tracker/tracker.h"
#include "core/theta_tangent.h"
#include "core/units.h"
#include "tests/calica/analytic_scene.h"
#include "validation/refine_measurement.h"

namespace calica {
namespace {

// The analytic scenes' rig with a KITTI-like lever arm.
Calibration Belief() { return test_scene::TestRig(Eigen::Vector3d(-0.004, -0.076, -0.272)); }

// A converged refinement 0.1 deg / 2 cm / 3 px / 0.01 off the belief, with a
// covariance (x = omega, t, g, xi) that correlates xi with t_z at -0.8.
Correction Offset() {
  Correction c;
  c.df = 3.0, c.dxi = 0.01;
  c.delta = Rigid3d(QuaternionFromRotationVector(Eigen::Vector3d(0.1, -0.05, 0.08) * kRadPerDeg), Eigen::Vector3d(0.02, -0.01, 0.015));
  return c;
}

RefineResult Converged(const Calibration& belief) {
  RefineResult r;
  r.theta = ApplyCorrection(belief, Offset());
  r.status = "converged";
  for (bool& o : r.observable) o = true;
  const double s_rot = 0.02 * kRadPerDeg, s_t = 0.01, s_g = 0.5, s_xi = 0.01;
  Eigen::Matrix<double, 8, 1> s;
  s << s_rot, s_rot, s_rot, s_t, s_t, s_t, s_g, s_xi;
  Eigen::Matrix<double, 8, 8> corr = Eigen::Matrix<double, 8, 8>::Identity();
  corr(5, 7) = corr(7, 5) = -0.8;
  r.covariance = s.asDiagonal() * corr * s.asDiagonal();
  for (int i = 0; i < 3; ++i) r.sigma_rot_deg[i] = 0.02, r.sigma_trans_m[i] = s_t;
  r.sigma_g_px = s_g, r.sigma_xi = s_xi, r.sigma_f_px = 0.6;
  return r;
}

TEST(RefineMeasurement, ReuseIsHowManyWindowsHoldEachFrame) {
  RefineLoop loop;
  EXPECT_DOUBLE_EQ(RefineReuse(loop), 1.0);  // refinement off
  loop.enabled = true;
  loop.window = 5, loop.every = 5;
  EXPECT_DOUBLE_EQ(RefineReuse(loop), 1.0);
  loop.every = 1;
  EXPECT_DOUBLE_EQ(RefineReuse(loop), 5.0);
  loop.window = 3, loop.every = 2;
  EXPECT_DOUBLE_EQ(RefineReuse(loop), 1.5);
  loop.window = 1, loop.every = 5;  // gaps between windows: no frame is used twice
  EXPECT_DOUBLE_EQ(RefineReuse(loop), 1.0);
}

TEST(RefineMeasurement, CarriesTheCovarianceTimesReuseAndLeavesUnseenGroups) {
  const Calibration belief = Belief();
  RefineResult r = Converged(belief);
  const Prediction m = MeasurementFromRefine(r, belief, 2.5);
  EXPECT_TRUE(m.has_covariance);
  EXPECT_NEAR((m.covariance - 2.5 * TangentCovariance(r, belief)).cwiseAbs().maxCoeff(), 0.0, 1e-18);
  // The measurement is the correction from the belief to the refined theta.
  const Correction c = Offset();
  EXPECT_NEAR(m.correction.df, c.df, 1e-9);
  EXPECT_NEAR(m.correction.dxi, c.dxi, 1e-12);
  EXPECT_NEAR((m.correction.delta.translation - c.delta.translation).norm(), 0.0, 1e-12);
  EXPECT_NEAR(m.correction.delta.rotation.angularDistance(c.delta.rotation), 0.0, 1e-12);
  EXPECT_LT(m.sigma_trans_m, 1.0);
  r.observable[kRefineTranslation] = false;
  r.observable[kRefineXi] = false;
  const Prediction held = MeasurementFromRefine(r, belief, 1.0);
  EXPECT_GE(held.sigma_trans_m, 1e3);
  EXPECT_GE(held.sigma_f_px, 1e3);  // f and xi enter together
  EXPECT_LT(held.sigma_rot_rad, 1.0);
}

// Five overlapping windows that each hold the same frames (every 1, window
// 5) measure the same thing five times; with the covariance times reuse = 5
// the tracker ends where one window with the plain covariance puts it, belief
// and covariance (no process noise, no noise floors).
TEST(RefineMeasurement, OverlappingWindowsCountEachFrameOnce) {
  const Calibration belief = Belief();
  TrackerOptions o;
  o.process_f_px = 0, o.process_xi = 0, o.process_rot_deg = 0, o.process_trans_m = 0;
  o.noise_floor_f_px = 0, o.noise_floor_xi = 0, o.noise_floor_rot_deg = 0, o.noise_floor_trans_m = 0;
  o.initial_f_px = 10, o.initial_xi = 0.05, o.initial_rot_deg = 0.2, o.initial_trans_m = 0.05;
  const RefineResult r = Converged(belief);
  Tracker once(belief, o), five(belief, o);
  ASSERT_TRUE(once.Update(MeasurementFromRefine(r, belief, 1.0)).accepted);
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(five.Update(MeasurementFromRefine(r, five.belief(), 5.0)).accepted) << k;
  const Eigen::Matrix<double, 8, 1> a = ThetaTangent::Between(belief, once.belief()).ToVector();
  const Eigen::Matrix<double, 8, 1> b = ThetaTangent::Between(belief, five.belief()).ToVector();
  // Linear Gaussian updates: equal up to the relinearisation at each belief
  // (a 0.1 deg, 2 cm step: second order, < 1 % of each component).
  for (int i = 0; i < 8; ++i) EXPECT_NEAR(b[i], a[i], 0.01 * std::abs(a[i]) + 1e-12) << i;
  const Eigen::MatrixXd pa = once.covariance(), pb = five.covariance();
  for (int i = 0; i < 8; ++i) EXPECT_NEAR(std::sqrt(pb(i, i)), std::sqrt(pa(i, i)), 0.01 * std::sqrt(pa(i, i))) << i;
  // Without the factor the five would claim sqrt(5) times less uncertainty.
  Tracker naive(belief, o);
  for (int k = 0; k < 5; ++k) naive.Update(MeasurementFromRefine(r, naive.belief(), 1.0));
  EXPECT_LT(std::sqrt(naive.covariance()(0, 0)), 0.6 * std::sqrt(pa(0, 0)));
}

}  // namespace
}  // namespace calica
