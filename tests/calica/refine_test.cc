// Geometric refinement (calica/refine/refine.h) on analytic scenes with known truth
// (tests/calica/analytic_scene.h): boxes of several sizes on a ground plane
// in front of a far wall, rendered through a USM camera and scanned by a
// spinning Lidar with the same exact ray caster.
#include "calica/refine/refine.h"

#include <gtest/gtest.h>

#include <ceres/cubic_interpolation.h>

#include "calica/refine/bicubic_map.h"
#include "calica/refine/refine_internal.h"

#include <cmath>
#include <filesystem>
#include <random>

#include "core/dataset.h"
#include "core/image_io.h"
#include "core/point_cloud_io.h"
#include "core/theta_tangent.h"
#include "core/units.h"
#include "core/error.h"
#include "tests/calica/analytic_scene.h"

namespace calica {
namespace {

using test_scene::AnalyticScene;

constexpr double kDeg = kRadPerDeg;

// The test rig with a KITTI-like lever arm.
Calibration Truth() { return test_scene::TestRig(Eigen::Vector3d(0.06, -0.08, -0.27)); }

// Boxes 0.4-2 m wide and 0.6-2.5 m tall at 6-20 m, spread over +-50 deg of
// azimuth, standing on the ground 1.7 m below the Lidar; a wall at 35 m.
AnalyticScene RandomScene(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  AnalyticScene s;
  s.wall_x = 35.0;
  s.ground_z = -1.7;
  for (int i = 0; i < 14; ++i) {
    const double az = (-50 + 100 * u(rng)) * kDeg, range = 6 + 14 * u(rng);
    const double w = 0.4 + 1.6 * u(rng), h = 0.6 + 1.9 * u(rng);
    const Eigen::Vector3d c(range * std::cos(az), range * std::sin(az), 0);
    s.boxes.push_back({Eigen::Vector3d(c.x(), c.y() - w / 2, s.ground_z), Eigen::Vector3d(c.x() + w, c.y() + w / 2, s.ground_z + h)});
  }
  return s;
}

std::vector<RefineFrame> Window(const Calibration& truth, uint32_t seed, int n, const RefineOptions& o) {
  std::vector<RefineFrame> frames;
  for (int i = 0; i < n; ++i) {
    const AnalyticScene s = RandomScene(seed * 100 + i);
    frames.push_back(MakeRefineFrame(test_scene::Render(truth, s), test_scene::Scan(s, -15.0, 5.0, 0.4), o));
  }
  return frames;
}

// Truth moved by a camera-side rotation (Euler, deg), translation [m], df, dxi.
Calibration Deviated(const Calibration& truth, const Eigen::Vector3d& rot_deg, const Eigen::Vector3d& t_m, double df,
                     double dxi) {
  Correction c;
  c.df = df;
  c.dxi = dxi;
  c.delta = Rigid3d(QuaternionFromEulerXYZ(rot_deg * kDeg), t_m);
  return ApplyCorrection(truth, c);
}

TEST(Refine, EdgePointsLieOnTheBoxesNotOnTheGroundOrWall) {
  const AnalyticScene s = RandomScene(3);
  const std::vector<LidarEdgePoint> pts = LidarEdgePoints(test_scene::Scan(s, -15.0, 5.0, 0.4), RefineOptions());
  ASSERT_GT(pts.size(), 200u);
  int horizontal = 0;  // points on a box top (the across-row edges)
  for (const LidarEdgePoint& e : pts) {
    const Eigen::Vector3d& p = e.point;
    EXPECT_NEAR(e.across.norm(), p.norm(), 1e-9);
    // A near return lies on a box; the midpoint direction moves it by at
    // most half a beam spacing (0.2 deg at <= 22 m: < 0.08 m) off the box.
    double best = 1e9;
    for (const auto& b : s.boxes) {
      const Eigen::Vector3d q = p.cwiseMax(b.lo).cwiseMin(b.hi);
      best = std::min(best, (p - q).norm());
      if ((p - q).norm() < 0.1 && std::abs(p.z() - b.hi.z()) < 0.1) ++horizontal;
    }
    EXPECT_LT(best, 0.1) << p.transpose();
  }
  EXPECT_GT(horizontal, 20);
}

// Elevation error [deg] of an across-row edge point on a box top against the
// box's silhouette in the point's vertical plane: the far end of the top
// (seen from above) or its near end (a top above the Lidar), at the top's
// height. NaN where the point's near return is not on a box top.
double TopSilhouetteErrorDeg(const LidarEdgePoint& e, const AnalyticScene& s) {
  const Eigen::Vector3d& p = e.point;
  const double az = std::atan2(p.y(), p.x()), rho_p = std::hypot(p.x(), p.y());
  const Eigen::Vector2d d(std::cos(az), std::sin(az));
  for (const auto& b : s.boxes) {
    if (std::abs(p.z() - b.hi.z()) > 0.15) continue;
    double t0 = 0, t1 = 1e30;  // the horizontal ray through the box's footprint
    for (int a = 0; a < 2; ++a) {
      if (std::abs(d[a]) < 1e-12) continue;
      double ta = b.lo[a] / d[a], tb = b.hi[a] / d[a];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
    }
    if (t0 > t1 || rho_p < t0 - 0.3 || rho_p > t1 + 0.3) continue;
    const double rho = b.hi.z() < 0 ? t1 : t0;
    return (std::atan2(p.z(), rho_p) - std::atan2(b.hi.z(), rho)) / kDeg;
  }
  return std::nan("");
}

TEST(Refine, TheWindowPlacesAcrossRowPointsOnTheSilhouette) {
  // A Lidar driving 0.7 m a frame towards boxes: the other frames' rows
  // cross each box top's 0.4 deg row gap at other elevations.
  const Calibration truth = Truth();
  const RefineOptions o;
  const AnalyticScene base = RandomScene(3);
  std::vector<AnalyticScene> scenes;
  std::vector<RefineFrame> frames;
  for (int k = 0; k < 5; ++k) {
    const double dx = 0.7 * k;
    AnalyticScene s = base;  // the world seen from the Lidar at x = dx
    for (auto& b : s.boxes) b.lo.x() -= dx, b.hi.x() -= dx;
    s.wall_x -= dx;
    scenes.push_back(s);
    frames.push_back(MakeRefineFrame(test_scene::Render(truth, s), test_scene::Scan(s, -15.0, 5.0, 0.4), o));
    frames.back().world_from_lidar = Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(dx, 0, 0));
  }
  std::vector<RefineFrame> placed = frames;
  PlaceEdgePointsWithWindow(&placed, o);
  double midway = 0, window = 0;
  int n = 0;
  for (size_t k = 0; k < frames.size(); ++k) {
    ASSERT_EQ(placed[k].edge_points.size(), frames[k].edge_points.size());
    for (size_t i = 0; i < frames[k].edge_points.size(); ++i) {
      const LidarEdgePoint &before = frames[k].edge_points[i], &after = placed[k].edge_points[i];
      EXPECT_NEAR(after.point.norm(), before.point.norm(), 1e-9);  // at the near range
      if (!before.across_rows) {
        EXPECT_EQ(after.point, before.point);  // along-row points keep their place
        continue;
      }
      const double e0 = TopSilhouetteErrorDeg(before, scenes[k]), e1 = TopSilhouetteErrorDeg(after, scenes[k]);
      if (std::isnan(e0) || std::isnan(e1)) continue;
      midway += std::abs(e0);
      window += std::abs(e1);
      ++n;
    }
  }
  ASSERT_GT(n, 100);
  midway /= n;
  window /= n;
  std::printf("box-top points: %d, mean |elevation error| midway %.4f deg, placed with the window %.4f deg\n", n, midway, window);
  // Midway, the error is uniform over +-0.2 deg (half the 0.4 deg row gap):
  // a mean of 0.1 deg (measured 0.104). At 6-20 m a box top's elevation moves
  // by about a row gap per 0.7 m, so each of the four other frames puts about
  // one return into the gap; measured 0.048 deg, half the midway error.
  EXPECT_NEAR(midway, 0.1, 0.03);
  EXPECT_LT(window, 0.6 * midway);
  // Without a pose on every frame nothing moves.
  std::vector<RefineFrame> unposed = frames;
  unposed[1].world_from_lidar.reset();
  PlaceEdgePointsWithWindow(&unposed, o);
  for (size_t k = 0; k < frames.size(); ++k)
    for (size_t i = 0; i < frames[k].edge_points.size(); ++i)
      EXPECT_EQ(unposed[k].edge_points[i].point, frames[k].edge_points[i].point);
  // Frames before first_placed only lend their returns (the loop's earlier
  // frames before a one-frame window): the last frame, placed with the four
  // before it, moves exactly as in the whole window's call; the four do not.
  std::vector<RefineFrame> last_only = frames;
  PlaceEdgePointsWithWindow(&last_only, o, 4);
  for (size_t k = 0; k < frames.size(); ++k)
    for (size_t i = 0; i < frames[k].edge_points.size(); ++i)
      EXPECT_EQ(last_only[k].edge_points[i].point, (k == 4 ? placed : frames)[k].edge_points[i].point);
}

TEST(Refine, RecoversAnInjectedThetaOverAWindow) {
  const Calibration truth = Truth();
  const RefineOptions o;
  const std::vector<RefineFrame> frames = Window(truth, 1, 4, o);
  // Within the paper's label ranges: 1.5 deg, 0.15 m, 60 px, 0.3 of xi.
  const Calibration start = Deviated(truth, {1.5, -1.0, 1.2}, {0.15, -0.1, 0.12}, 60.0, -0.3);
  const RefineResult r = Refine(frames, start, o);
  const CalibrationErrors e0 = ComputeErrors(start, truth);
  const CalibrationErrors e = ComputeErrors(r.theta, truth);
  EXPECT_EQ(r.status, "converged");
  EXPECT_LT(e.rot_axis_mean_deg, 0.05) << "start " << e0.rot_axis_mean_deg;
  EXPECT_LT(e.trans_axis_mean_m, 0.02) << "start " << e0.trans_axis_mean_m;
  EXPECT_LT(e.field_rms_px, 1.0) << "start " << e0.field_rms_px;
  EXPECT_LT(e.overlay_rms_px, 1.0) << "start " << e0.overlay_rms_px;
  EXPECT_LT(r.cost_final_px, r.cost_start_px);
  std::printf("refine: %s (sigma xi %.4f, g %.3f px), rot %.4f deg, trans %.4f m, f %.2f px, xi %.4f, field %.3f px, overlay %.3f px, %d it, %.0f ms\n", r.status.c_str(), r.sigma_xi, r.sigma_g_px,
              e.rot_axis_mean_deg, e.trans_axis_mean_m, e.f_err_px, e.xi_err, e.field_rms_px, e.overlay_rms_px,
              r.iterations, r.ms);
}

// The solve's analytic Jacobian (chain rule through core's camera-model
// Jacobians) against Ceres' automatic differentiation of the same residuals,
// on every level, away from the start (omega != 0) and with a radial-
// tangential part so that every term of the chain is exercised. The two
// differ only in the order of floating-point operations: entries are 1-1e4
// (px per rad, per m, per px of g, per unit of xi), so 1e-9 relative is far
// above rounding (1e-15) and far below a wrong term (O(1) relative).
TEST(Refine, TheAnalyticJacobianIsCeresAutomaticDifferentiation) {
  const Calibration truth = Truth();
  const RefineOptions o;
  const std::vector<RefineFrame> frames = Window(truth, 3, 1, o);
  Calibration base = Deviated(truth, {0.3, -0.2, 0.4}, {0.02, -0.01, 0.03}, 10.0, 0.05);
  base.k = {0.02, -0.004, 0.001, -0.0005};
  const double g = base.f / (1 + base.xi);
  const double x[8] = {0.004, -0.003, 0.005, base.cam_from_lidar.translation.x() + 0.01, base.cam_from_lidar.translation.y(),
                       base.cam_from_lidar.translation.z() - 0.02, g * 1.01, base.xi + 0.02};
  for (int level = 0; level < static_cast<int>(o.caps_px.size()); ++level) {
    std::vector<double> ra, ja, rd, jd;
    refine_internal::EdgeResiduals(frames, 0, level, base, x, /*autodiff=*/false, &ra, &ja);
    refine_internal::EdgeResiduals(frames, 0, level, base, x, /*autodiff=*/true, &rd, &jd);
    ASSERT_EQ(ra.size(), rd.size());
    ASSERT_EQ(ja.size(), 8 * ra.size());
    double scale[8] = {0};
    for (size_t i = 0; i < jd.size(); ++i) scale[i % 8] = std::max(scale[i % 8], std::abs(jd[i]));
    int rows_seen = 0;
    for (size_t i = 0; i < ra.size(); ++i) {
      EXPECT_NEAR(ra[i], rd[i], 1e-12) << "level " << level << " residual " << i;
      bool nonzero = false;
      for (int c = 0; c < 8; ++c) {
        EXPECT_NEAR(ja[8 * i + c], jd[8 * i + c], 1e-9 * scale[c]) << "level " << level << " residual " << i << " column " << c;
        nonzero |= jd[8 * i + c] != 0;
      }
      rows_seen += nonzero;
    }
    EXPECT_GT(rows_seen, 100) << "level " << level << ": too few points in the image to compare";
    for (int c = 0; c < 8; ++c) EXPECT_GT(scale[c], 0) << "level " << level << " column " << c;
  }
}

// BicubicMap gives Ceres' BiCubicInterpolator's bits (value and both
// derivatives) inside a random map, on its border rows and columns, beyond
// them (clamped) and at integer coordinates.
TEST(Refine, BicubicMapIsCeresBicubicInterpolator) {
  const int rows = 37, cols = 53;
  std::mt19937 rng(5);
  std::vector<uint16_t> data(rows * cols);
  for (auto& v : data) v = static_cast<uint16_t>(rng() % 65536);
  const ceres::Grid2D<uint16_t, 1> grid(data.data(), 0, rows, 0, cols);
  const ceres::BiCubicInterpolator<ceres::Grid2D<uint16_t, 1>> ceres_map(grid);
  const BicubicMap map(data.data(), rows, cols);
  std::uniform_real_distribution<double> r(-3, rows + 2), c(-3, cols + 2);
  for (int i = 0; i < 20000; ++i) {
    double y = r(rng), x = c(rng);
    if (i % 10 == 0) y = std::round(y);
    if (i % 7 == 0) x = std::round(x);
    double f0, dr0, dc0, f1, dr1, dc1;
    ceres_map.Evaluate(y, x, &f0, &dr0, &dc0);
    map.Evaluate(y, x, &f1, &dr1, &dc1);
    ASSERT_EQ(f0, f1) << y << ", " << x;
    ASSERT_EQ(dr0, dr1) << y << ", " << x;
    ASSERT_EQ(dc0, dc1) << y << ", " << x;
    ASSERT_EQ(f0, map.Value(y, x)) << y << ", " << x;
  }
}

// NearestBin (rounding the angle in bin widths) is the bin of the least
// AngleToBin, over every direction but those within 1e-9 rad of a tie
// (halfway between two centres, where either answer is right).
TEST(Refine, NearestBinIsTheBinOfTheLeastAngle) {
  const double width = M_PI / kRefineOrientationBins;
  for (int i = 0; i < 100000; ++i) {
    const double a = -M_PI + 2 * M_PI * (i + 0.37) / 100000;
    const double to_tie = std::abs(std::remainder(a - 0.5 * width, width));
    if (to_tie < 1e-9) continue;
    int best = 0;
    for (int b = 1; b < kRefineOrientationBins; ++b)
      if (refine_internal::AngleToBin(a, b) < refine_internal::AngleToBin(a, best)) best = b;
    ASSERT_EQ(refine_internal::NearestBin(std::cos(a), std::sin(a)), best) << "angle " << a;
    ASSERT_EQ(refine_internal::NearestBin(-3 * std::cos(a), -3 * std::sin(a)), best) << "opposite of " << a;
  }
}

// A prediction whose rotation and intrinsics are right but whose
// translation is 0.5 m off, while the believed translation is right: the
// solve from the prediction does not converge (a group is held: "partial",
// ratio 0.54); RefineFromPrediction's second start, the prediction with the
// believed translation, converges at a lower ratio (0.50) and is kept.
TEST(Refine, APredictionsTranslationIsRetriedWithTheBelievedOne) {
  const Calibration truth = Truth();
  RefineOptions o;
  o.global_start = false;  // the local solve alone: the retry does not depend on the start's scans
  const std::vector<RefineFrame> frames = Window(truth, 1, 4, o);
  const Calibration predicted = Deviated(truth, {0, 0, 0}, {0.5, -0.4, 0.5}, 0.0, 0.0);
  const Calibration believed = Deviated(truth, {1.0, -0.8, 0.6}, {0, 0, 0}, 30.0, 0.1);
  const RefineResult direct = Refine(frames, predicted, o, &believed);
  const RefineResult r = RefineFromPrediction(frames, predicted, o, believed);
  const CalibrationErrors e_direct = ComputeErrors(direct.theta, truth), e = ComputeErrors(r.theta, truth);
  std::printf("from the prediction: %s (ratio %.3f), %.3f deg, %.3f m; with the believed translation: %s (ratio %.3f), %.4f deg, %.4f m\n",
              direct.status.c_str(), direct.alignment_ratio, e_direct.rot_geodesic_deg, e_direct.trans_norm_m, r.status.c_str(),
              r.alignment_ratio, e.rot_geodesic_deg, e.trans_norm_m);
  ASSERT_NE(direct.status, "converged");
  EXPECT_EQ(r.status, "converged");
  EXPECT_LT(e.rot_geodesic_deg, 0.1);
  EXPECT_LT(e.trans_norm_m, 0.03);
  // The kept result is the second start's solve itself.
  Calibration alt = predicted;
  alt.cam_from_lidar.translation = believed.cam_from_lidar.translation;
  const RefineResult second = Refine(frames, alt, o, &believed);
  EXPECT_EQ(r.theta.cam_from_lidar.translation, second.theta.cam_from_lidar.translation);
  EXPECT_EQ(r.theta.f, second.theta.f);
  EXPECT_EQ(r.theta.xi, second.theta.xi);
  // A prediction that converges is the plain solve's.
  const RefineResult plain = Refine(frames, truth, o, &believed), kept = RefineFromPrediction(frames, truth, o, believed);
  ASSERT_EQ(plain.status, "converged");
  EXPECT_EQ(kept.theta.cam_from_lidar.translation, plain.theta.cam_from_lidar.translation);
  EXPECT_EQ(kept.theta.f, plain.theta.f);
}

TEST(Refine, ATexturelessSceneIsReportedUnobservable) {
  // The Lidar sees the boxes, the image nothing: a uniform grey picture.
  const Calibration truth = Truth();
  const RefineOptions o;
  const AnalyticScene s = RandomScene(5);
  const std::vector<RefineFrame> frames = {
      MakeRefineFrame(cv::Mat(truth.height, truth.width, CV_8UC1, cv::Scalar(128)), test_scene::Scan(s), o)};
  const Calibration start = Deviated(truth, {0.5, 0.5, 0.5}, {0.05, 0.05, 0.05}, 10.0, 0.05);
  const RefineResult r = Refine(frames, start, o);
  EXPECT_EQ(r.status, "unobservable");
  for (int g = 0; g < kRefineGroups; ++g) EXPECT_FALSE(r.observable[g]) << RefineGroupName(g);
  EXPECT_EQ(ComputeErrors(r.theta, start).rot_geodesic_deg, 0.0);
  EXPECT_EQ(r.theta.f, start.f);
  // And an image with edges but a sweep without a depth discontinuity (the
  // wall alone): nothing to align either.
  AnalyticScene wall;
  wall.wall_x = 20.0;
  const std::vector<RefineFrame> flat = {MakeRefineFrame(test_scene::Render(truth, s), test_scene::Scan(wall), o)};
  EXPECT_EQ(Refine(flat, start, o).status, "unobservable");
}

TEST(Refine, TranslationSeenOnlyByHorizontalEdgesIsHeld) {
  // A road between two guard rails (0.7 m high, 120 m long, +-3.5 m to the
  // side) crossed by low kerbs at 6-29 m, wider than the view: every
  // silhouette is horizontal in the image or recedes, the sweep's edge
  // points lie between laser rows (on the rails, the staircase of the rows
  // crossing their tops), and no vertical edge fixes the lateral
  // translation. The whole Hessian says that it is seen (the kerbs' and
  // rails' parallax); the vertical edges alone do not, and translation is
  // held at the start while rotation is solved.
  const Calibration truth = Truth();
  RefineOptions o;
  o.global_start = false;
  // A limit that the whole Hessian's translation sigmas pass on this window
  // (0.016, 0.004, 0.031 m), t_x of the vertical edges alone does not (0.09 m).
  o.max_sigma_trans_m = 0.05;
  std::vector<RefineFrame> frames;
  for (int i = 0; i < 4; ++i) {
    AnalyticScene s;
    s.wall_x = 0;
    s.ground_z = -1.7;
    const double y = 3.5 + 0.2 * i;
    s.boxes = {{Eigen::Vector3d(4, y, -1.7), Eigen::Vector3d(124, y + 0.3, -1.0)},
               {Eigen::Vector3d(4, -y - 0.6, -1.7), Eigen::Vector3d(124, -y - 0.3, -1.0)}};
    for (double x : {6.0, 9.0, 13.0, 18.0, 26.0})
      s.boxes.push_back({Eigen::Vector3d(x + i, -60, -1.7), Eigen::Vector3d(x + i + 0.3, 60, -1.45)});
    frames.push_back(MakeRefineFrame(test_scene::Render(truth, s), test_scene::Scan(s, -15.0, 5.0, 0.4), o));
  }
  for (const RefineFrame& f : frames) {
    int vertical = 0;
    for (const LidarEdgePoint& e : f.edge_points) vertical += !e.across_rows;
    std::printf("rails: %zu edge points, %d within rows\n", f.edge_points.size(), vertical);
  }
  const Calibration start = Deviated(truth, {0.3, -0.3, 0.3}, {0.05, -0.05, 0.05}, 0.0, 0.0);
  const RefineResult r = Refine(frames, start, o);
  std::printf("rails: %s\n", r.status.c_str());
  EXPECT_FALSE(r.observable[kRefineTranslation]);
  EXPECT_TRUE(r.observable[kRefineRotation]);
  EXPECT_EQ(r.theta.cam_from_lidar.translation, start.cam_from_lidar.translation);
  EXPECT_LT(ComputeErrors(r.theta, truth).rot_geodesic_deg, ComputeErrors(start, truth).rot_geodesic_deg);
  // Without the test the same window reports its translation as seen.
  RefineOptions all = o;
  all.vertical_translation_test = false;
  const RefineResult r_all = Refine(frames, start, all);
  std::printf("rails, without the test: %s, sigma t %.3f %.3f %.3f m, vertical edges alone %.3f %.3f %.3f m\n",
              r_all.status.c_str(), r_all.sigma_trans_m[0], r_all.sigma_trans_m[1], r_all.sigma_trans_m[2],
              r_all.sigma_trans_vertical_m[0], r_all.sigma_trans_vertical_m[1], r_all.sigma_trans_vertical_m[2]);
  EXPECT_TRUE(r_all.observable[kRefineTranslation]);
}

TEST(Refine, AnImageOfAnotherSceneIsReportedUnaligned) {
  // Each frame's image shows other boxes than its sweep (a painted wall, at
  // the extreme): the solve finds some minimum, the covariance may be small,
  // but the cost stays near what random placement scores, so nothing moves.
  const Calibration truth = Truth();
  RefineOptions o;
  o.global_start = false;  // the gate, not the search, is under test
  std::vector<RefineFrame> frames;
  for (uint32_t i = 0; i < 3; ++i) {
    const AnalyticScene seen = RandomScene(40 + i), swept = RandomScene(80 + i);
    frames.push_back(MakeRefineFrame(test_scene::Render(truth, seen), test_scene::Scan(swept, -15.0, 5.0, 0.4), o));
  }
  const Calibration start = Deviated(truth, {0.3, -0.3, 0.3}, {0.03, 0.03, -0.03}, 8.0, 0.05);
  const RefineResult r = Refine(frames, start, o);
  EXPECT_TRUE(r.status == "unaligned" || r.status == "unobservable") << r.status << ", ratio " << r.alignment_ratio;
  EXPECT_EQ(ComputeErrors(r.theta, start).rot_geodesic_deg, 0.0);
  // The matching images align far below the threshold (the same check's
  // other side): the ratio separates the two cases.
  const RefineResult matched = Refine(Window(truth, 40, 3, o), start, o);
  EXPECT_LT(matched.alignment_ratio, o.max_alignment_ratio) << matched.status;
  std::printf("alignment ratio: other scene %.3f (%s), same scene %.3f (%s)\n", r.alignment_ratio, r.status.c_str(),
              matched.alignment_ratio, matched.status.c_str());
}

TEST(Refine, FramePreparationIsTheSameOnAnyNumberOfThreads) {
  // The orientation bins are prepared in parallel (RefineOptions::threads);
  // each thread writes only its bins, so the maps are bit-identical.
  const AnalyticScene s = RandomScene(3);
  const cv::Mat image = test_scene::Render(Truth(), s);
  const LidarCloud cloud = test_scene::Scan(s, -15.0, 5.0, 0.4);
  RefineOptions one, four;
  four.threads = 4;
  const RefineFrame a = MakeRefineFrame(image, cloud, one), b = MakeRefineFrame(image, cloud, four);
  ASSERT_EQ(a.distance.size(), b.distance.size());
  for (size_t l = 0; l < a.distance.size(); ++l)
    for (int bin = 0; bin < kRefineOrientationBins; ++bin) {
      EXPECT_EQ(cv::norm(a.distance[l][bin], b.distance[l][bin], cv::NORM_INF), 0.0) << "level " << l << " bin " << bin;
      EXPECT_EQ(a.outside_px[l][bin], b.outside_px[l][bin]);
    }
  EXPECT_EQ(a.edge_points.size(), b.edge_points.size());
  EXPECT_EQ(a.intensity_points.size(), b.intensity_points.size());
}

TEST(Refine, DistanceMapsMeasureTheDistanceToAStepEdge) {
  // Vertical stripes 8 px wide (grey 60 and 190): a step edge between every
  // two stripes, at u = 8 k - 0.5, half-way between two pixel centres. The
  // across-x bin's coarsest map (cap 20 px, no distance reaches it) must read
  // the distance D to the nearest step times the map's normalising factor,
  // both computed here from the analytic D: the RMS of D over the image over
  // its RMS over the 81 px box around the pixel (interior pixels only, so the
  // box lies inside the image). Tolerance 0.05 px: the sub-pixel placement
  // of a Canny edge on a blurred, symmetric step is exact to well under that;
  // the 16-bit storage step is 0.0015 px.
  const int width = 400, height = 120;
  cv::Mat image(height, width, CV_8UC1);
  for (int u = 0; u < width; ++u) image.col(u).setTo((u / 8) % 2 ? 190 : 60);
  std::vector<double> truth(width);
  for (int u = 0; u < width; ++u) {
    truth[u] = 1e9;
    for (int k = 1; 8 * k < width; ++k) truth[u] = std::min(truth[u], std::abs(u - (8 * k - 0.5)));
  }
  double sum2 = 0;
  for (double t : truth) sum2 += t * t;
  const double global_rms = std::sqrt(sum2 / width);
  const RefineFrame f = MakeRefineFrame(image, LidarCloud(), RefineOptions());
  ASSERT_EQ(f.caps_px.front(), 20.0);
  const double step = RefineDistanceStep(f.caps_px.front());
  EXPECT_DOUBLE_EQ(step, 100.0 / 65535.0);  // 5 cap / 65535
  const cv::Mat& d = f.distance[0][0];
  ASSERT_EQ(d.type(), CV_16UC1);
  for (int u = 100; u < 300; ++u) {
    double box2 = 0;
    for (int w = u - 40; w <= u + 40; ++w) box2 += truth[w] * truth[w];
    const double expected = truth[u] * global_rms / std::sqrt(box2 / 81);
    for (int v = 50; v < 70; ++v)
      ASSERT_NEAR(d.at<uint16_t>(v, u) * step, expected, 0.05) << "u " << u << " v " << v;
  }
}

TEST(Refine, AFaintSilhouetteInTheShadeKeepsItsEdge) {
  // A sunlit half (grey 200, a step to 140 at u = 100) and a shaded half
  // (grey 24 with the sensor's noise, 2 levels RMS, and a step of kFaint
  // levels at u = 325, inside a CLAHE tile; the halves meet at u = 200).
  // Canny's hysteresis needs a response of 120 somewhere along an edge, which
  // the faint step (about 4 kFaint) does not reach: without the equalisation
  // it makes no edge and the across-x map reads the distance to the next one
  // (>= 100 px: capped). The default CLAHE (clip 2, 8 x 8 tiles) stretches
  // the shade's narrow histogram and the step becomes an edge (map < 1 px at
  // its pixel, 0.5 px from the edge), while the sunlit step stays one.
  // Measured: with CLAHE steps of 12-20 levels make the edge and 10 does
  // not; without it none up to 20 does. 16 sits inside both ranges.
  constexpr int kFaint = 16;
  const int width = 400, height = 120;
  cv::Mat noise(height, width, CV_32F);
  cv::RNG rng(7);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, 2.0);
  cv::Mat image(height, width, CV_8UC1);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      const double shade = 24 + noise.at<float>(v, u) + (u >= 325 ? kFaint : 0);
      image.at<uint8_t>(v, u) = cv::saturate_cast<uint8_t>(u < 100 ? 200 : u < 200 ? 140 : shade);
    }
  RefineOptions flat;
  flat.clahe_clip_limit = 0;
  const RefineFrame plain = MakeRefineFrame(image, LidarCloud(), flat), equalised = MakeRefineFrame(image, LidarCloud(), RefineOptions());
  auto at = [](const RefineFrame& f, int u) {
    double d = 0;
    for (int v = 20; v < 100; ++v) d += f.distance[0][0].at<uint16_t>(v, u) * RefineDistanceStep(f.caps_px.front());
    return d / 80;  // mean over rows 20-99
  };
  std::printf("edge pixels %d / %d; faint step %.2f px plain, %.2f px equalised; sunlit step %.2f / %.2f px\n",
              plain.image_edge_pixels, equalised.image_edge_pixels, at(plain, 325), at(equalised, 325), at(plain, 100), at(equalised, 100));
  EXPECT_GT(at(plain, 325), 5.0);
  EXPECT_LT(at(equalised, 325), 1.0);
  EXPECT_LT(at(plain, 100), 1.0);
  EXPECT_LT(at(equalised, 100), 1.0);
}

TEST(Refine, IntensityNidIsLowestAtTheTruth) {
  // The sweep's reflectance is the surface's grey level (analytic_scene.h):
  // at the truth each point samples its own surface in the image; moved by
  // 1 deg, or by 10 % in g, points near the silhouettes sample the
  // neighbouring surface and the joint histogram spreads.
  const Calibration truth = Truth();
  const std::vector<RefineFrame> frames = Window(truth, 5, 2, RefineOptions());
  const double at_truth = IntensityNid(frames, truth);
  EXPECT_LT(at_truth, 1.0);
  for (int axis = 0; axis < 3; ++axis) {
    Eigen::Vector3d r = Eigen::Vector3d::Zero();
    r[axis] = 1.0;
    EXPECT_GT(IntensityNid(frames, Deviated(truth, r, Eigen::Vector3d::Zero(), 0, 0)), at_truth) << "axis " << axis;
  }
  Calibration zoomed = truth;
  zoomed.f *= 1.1;
  EXPECT_GT(IntensityNid(frames, zoomed), at_truth);
  // No point in the image (an empty window): the maximum distance.
  std::vector<RefineFrame> empty = frames;
  for (auto& f : empty) f.intensity_points.clear();
  EXPECT_EQ(IntensityNid(empty, truth), 1.0);
}

TEST(Refine, TheIntensityStageCorrectsRotationAndGWhereEdgesAreRejected) {
  // An alignment threshold no window meets sends every solve to the
  // intensity stage; from 0.4 deg and 3 % in g off, with t and xi right, it
  // must land closer to the truth than the start in rotation and in the
  // field, hold t and xi, and say which groups it solved.
  const Calibration truth = Truth();
  RefineOptions o;
  o.global_start = false;
  o.max_alignment_ratio = 1e-3;
  const std::vector<RefineFrame> frames = Window(truth, 6, 3, o);
  Calibration start = Deviated(truth, {0.4, -0.3, 0.3}, Eigen::Vector3d::Zero(), 0, 0);
  start.f *= 1.03;
  const RefineResult r = Refine(frames, start, o);
  ASSERT_EQ(r.status, "intensity") << "nid " << r.nid_start << " -> " << r.nid_final;
  EXPECT_TRUE(r.observable[kRefineRotation] && r.observable[kRefineG]);
  EXPECT_FALSE(r.observable[kRefineTranslation] || r.observable[kRefineXi]);
  const CalibrationErrors before = ComputeErrors(start, truth), after = ComputeErrors(r.theta, truth);
  EXPECT_LT(after.rot_geodesic_deg, 0.5 * before.rot_geodesic_deg);
  EXPECT_LT(after.field_rms_px, 0.5 * before.field_rms_px);
  EXPECT_EQ(r.theta.xi, start.xi);
  EXPECT_EQ(r.theta.cam_from_lidar.translation, start.cam_from_lidar.translation);
  std::printf("intensity stage: rot %.3f -> %.3f deg, field %.2f -> %.2f px, nid %.4f -> %.4f\n", before.rot_geodesic_deg,
              after.rot_geodesic_deg, before.field_rms_px, after.field_rms_px, r.nid_start, r.nid_final);
  // Switched off: nothing moves.
  o.intensity_stage = false;
  EXPECT_EQ(Refine(frames, start, o).status, "unaligned");
}

// `base` (image size, principal point) with f, xi and cam_from_lidar (q: w, x, y, z).
Calibration WithTheta(Calibration base, double f, double xi, const Eigen::Quaterniond& q, const Eigen::Vector3d& t) {
  base.f = f, base.xi = xi;
  base.cam_from_lidar = Rigid3d(q.normalized(), t);
  return base;
}

TEST(Refine, OnARealFrameTheIntensityStageKeepsTheBelievedRegionAgainstAFarStart) {
  // KITTI object/training/000001 (a tuning frame, SPLITS.md), as the KITTI
  // loop protocol runs it: believed = KITTI's calibration plus a deviation
  // within a quarter of the label ranges, the start the shipped net's theta
  // there, 3.9 deg and +39 % in g from the believed one. On this single real
  // frame the edges do not align and the NID is nearly flat: the descent from
  // the net's theta ended 0.0001 below the one from the believed theta, at g
  // +51 %, and was taken (field RMS 2.4 -> 196 px). A begin that does not
  // beat the other by min_nid_gain is no evidence: the result must stay
  // within the descent's reach of the believed theta (per axis 0.5 + 0.17 +
  // 0.06 deg, in ln g 0.1 + 0.033 + 0.011), or be the believed theta itself.
  const std::string root = std::string(CALICA_KITTI_ROOT) + "/object/training";
  if (!std::filesystem::exists(root)) GTEST_SKIP() << "no KITTI samples at " << root;
  const Dataset ds = OpenDataset(root);
  const DatasetFrame* frame = nullptr;
  for (const DatasetFrame& f : ds.frames)
    if (f.id == "000001") frame = &f;
  ASSERT_NE(frame, nullptr);
  ASSERT_TRUE(frame->truth.has_value());  // KITTI's calibration, as USM with xi = 0
  const Calibration& kitti = *frame->truth;
  const Calibration believed = WithTheta(kitti, 735.7047, 0.021198, Eigen::Quaterniond(0.505110, 0.496863, -0.500811, 0.497171),
                                         Eigen::Vector3d(0.062249, -0.093527, -0.251717));
  const Calibration net = WithTheta(kitti, 1002.8138, 0.0, Eigen::Quaterniond(0.508082, 0.521074, -0.495594, 0.474049),
                                    Eigen::Vector3d(0.174952, -0.037226, -0.231205));
  RefineOptions o;
  o.threads = 2;
  const RefineResult r = Refine({MakeRefineFrame(ReadImageBgr8(frame->image_path), ReadVelodyneBin(frame->cloud_path), o)}, net, o,
                                &believed);
  const double rot_deg = RotationAngle(CorrectionBetween(believed, r.theta).delta.rotation) / kDeg;
  const double ln_g = std::log(r.theta.f / (1 + r.theta.xi) / (believed.f / (1 + believed.xi)));
  std::printf("status %s, nid %.4f -> %.4f, %.2f deg and ln g %+.3f from the believed theta\n", r.status.c_str(), r.nid_start,
              r.nid_final, rot_deg, ln_g);
  EXPECT_TRUE(r.status == "intensity" || r.status == "unaligned") << r.status;
  EXPECT_LT(rot_deg, 1.3);
  EXPECT_LT(std::abs(ln_g), 0.15);
}

TEST(Refine, CovarianceMatchesTheSpreadOverSeeds) {
  // Over independent two-frame windows, the errors divided by the predicted
  // sigmas must have an RMS of order one: within [0.25, 2.5] for rotation and
  // g (the band allows for ~8 draws; the inflation is a stated constant, not
  // a fit to these seeds). Only fully solved windows: where a group is held
  // at a wrong start the others absorb its error, which their sigmas (given
  // that group) do not contain.
  const Calibration truth = Truth();
  RefineOptions o;
  o.global_start = false;
  double z2_rot = 0, z2_g = 0;
  int n_rot = 0, n_g = 0;
  for (uint32_t seed = 10; seed < 20; ++seed) {
    const std::vector<RefineFrame> frames = Window(truth, seed, 2, o);
    const Calibration start = Deviated(truth, {0.3, -0.3, 0.3}, {0.03, 0.03, -0.03}, 8.0, 0.0);
    const RefineResult r = Refine(frames, start, o);
    if (r.status == "unobservable") continue;

    const Eigen::Quaterniond e = r.theta.cam_from_lidar.rotation * truth.cam_from_lidar.rotation.inverse();
    const Eigen::AngleAxisd aa(e);
    const Eigen::Vector3d w = aa.angle() * aa.axis() / kDeg;
    std::printf("seed %u: %s, rotation error %.4f %.4f %.4f deg (sigma %.4f %.4f %.4f), g %.3f px (sigma %.3f)\n", seed,
                r.status.c_str(), w[0], w[1], w[2], r.sigma_rot_deg[0], r.sigma_rot_deg[1], r.sigma_rot_deg[2],
                r.theta.f / (1 + r.theta.xi) - 400.0, r.sigma_g_px);
    if (r.status != "converged") continue;
    if (r.observable[kRefineRotation]) {
      for (int i = 0; i < 3; ++i) z2_rot += std::pow(w[i] / r.sigma_rot_deg[i], 2) / 3;
      ++n_rot;
    }
    if (r.observable[kRefineG]) {
      z2_g += std::pow((r.theta.f / (1 + r.theta.xi) - 400.0) / r.sigma_g_px, 2);
      ++n_g;
    }
  }
  ASSERT_GE(n_rot, 5);
  ASSERT_GE(n_g, 5);
  const double z_rot = std::sqrt(z2_rot / n_rot), z_g = std::sqrt(z2_g / n_g);
  std::printf("normalised error RMS: rotation %.2f over %d seeds, g %.2f over %d\n", z_rot, n_rot, z_g, n_g);
  EXPECT_GT(z_rot, 0.25);
  EXPECT_LT(z_rot, 2.5);
  EXPECT_GT(z_g, 0.25);
  EXPECT_LT(z_g, 2.5);
}

TEST(Refine, RepeatedViewsCountOnce) {
  // Two views, each repeated: the same sweeps and images, so the same
  // placement errors; the window is worth two frames (EffectiveFrames) and
  // its sigmas are the pair's, not 1 / sqrt(2) of them.
  const Calibration truth = Truth();
  RefineOptions o;
  o.global_start = false;
  o.place_frames = 0;  // the poses below are not the sweeps' (each frame is another scene)
  std::vector<RefineFrame> pair = Window(truth, 10, 2, o);
  pair[0].world_from_lidar = Rigid3d();
  pair[1].world_from_lidar = Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(2.0, 0, 0));
  const std::vector<RefineFrame> repeated = {pair[0], pair[1], pair[0], pair[1]};
  EXPECT_DOUBLE_EQ(EffectiveFrames(pair, o), 2.0);
  EXPECT_DOUBLE_EQ(EffectiveFrames(repeated, o), 2.0);
  // Driving 2 m a frame: the boxes at 6-20 m and up to 50 deg aside move by
  // degrees, every frame counts.
  std::vector<RefineFrame> driving = repeated;
  for (int k = 0; k < 4; ++k) driving[k].world_from_lidar = Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(2.0 * k, 0, 0));
  EXPECT_DOUBLE_EQ(EffectiveFrames(driving, o), 4.0);
  // Creeping 1 cm a frame: a small fraction of the 0.4 deg decorrelation angle.
  std::vector<RefineFrame> creeping = driving;
  for (int k = 0; k < 4; ++k) creeping[k].world_from_lidar = Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.01 * k, 0, 0));
  EXPECT_GT(EffectiveFrames(creeping, o), 1.0);
  EXPECT_LT(EffectiveFrames(creeping, o), 1.5);
  // A frame without a pose: every frame counts (independent, the default).
  std::vector<RefineFrame> unposed = repeated;
  unposed[2].world_from_lidar.reset();
  EXPECT_DOUBLE_EQ(EffectiveFrames(unposed, o), 4.0);

  const Calibration start = Deviated(truth, {0.3, -0.3, 0.3}, {0.03, 0.03, -0.03}, 8.0, 0.0);
  const RefineResult r2 = Refine(pair, start, o), r4 = Refine(repeated, start, o), r4u = Refine(unposed, start, o);
  ASSERT_EQ(r2.status, "converged");
  EXPECT_DOUBLE_EQ(r4.effective_frames, 2.0);
  // The residual variance divides by n - 8 over 2 and 4 frames' points:
  // < 1 % apart at ~1000 points a frame.
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(r4.sigma_rot_deg[i] / r2.sigma_rot_deg[i], 1.0, 0.01) << i;
    EXPECT_NEAR(r4.sigma_trans_m[i] / r2.sigma_trans_m[i], 1.0, 0.01) << i;
    EXPECT_NEAR(r4u.sigma_rot_deg[i] / r2.sigma_rot_deg[i], std::sqrt(0.5), 0.01) << i;  // counted as 4 views
  }
  EXPECT_NEAR(r4.sigma_g_px / r2.sigma_g_px, 1.0, 0.01);
  EXPECT_LT(ComputeErrors(r4.theta, r2.theta).rot_geodesic_deg, 1e-3);
}

TEST(Refine, HoldingGAfterTheSolveEqualsHoldingItFromTheStart) {
  // g made unobservable (a limit nobody meets): xi, read relative to g, is
  // held with it, and the result is the solve with the intrinsics held from
  // the beginning. (On this scene the finest level alone would also get
  // back there; the restart from the start is what the checkerboard needs,
  // docs/refine.md "Repeated views".)
  const Calibration truth = Truth();
  RefineOptions o;
  o.global_start = false;
  o.max_sigma_g_rel = 1e-9;
  o.max_sigma_trans_m = 1.0;  // translation kept free in both solves: the comparison is about g and xi
  const std::vector<RefineFrame> frames = Window(truth, 2, 2, o);
  const Calibration start = Deviated(truth, {0.4, -0.3, 0.3}, {0.04, -0.03, 0.03}, 0.0, 0.0);
  const RefineResult r = Refine(frames, start, o);
  EXPECT_EQ(r.status, "partial");
  EXPECT_FALSE(r.observable[kRefineG]);
  EXPECT_FALSE(r.observable[kRefineXi]);
  EXPECT_EQ(r.theta.f, start.f);
  EXPECT_EQ(r.theta.xi, start.xi);
  RefineOptions held = o;
  held.solve_intrinsics = false;
  const RefineResult h = Refine(frames, start, held);
  std::printf("after %.4f deg (cost %.4f), from the start %.4f deg (cost %.4f), apart %.4f deg\n",
              ComputeErrors(r.theta, truth).rot_axis_mean_deg, r.cost_final_px, ComputeErrors(h.theta, truth).rot_axis_mean_deg,
              h.cost_final_px, ComputeErrors(r.theta, h.theta).rot_geodesic_deg);
  EXPECT_LT(ComputeErrors(r.theta, h.theta).rot_geodesic_deg, 0.005);
  EXPECT_LT(ComputeErrors(r.theta, truth).rot_axis_mean_deg, 0.05);
}

// TangentCovariance against central differences of ThetaTangent::Between
// in the refinement's parameters x = (omega, t, g, xi) (refine.h): the
// Jacobian is first order, so J C J^T agrees to the differences' O(h^2)
// and to the rotation vector's second-order terms at a 0.5 deg offset from
// the reference (|w| / 2 = 0.4 %): 1e-2 of sqrt(C_ii C_kk) bounds both.
TEST(Refine, TangentCovarianceIsTheParametersCovarianceInTheTrackersTangent) {
  RefineResult r;
  r.theta = Truth();
  Correction c;
  c.df = 30, c.dxi = -0.05;
  c.delta = Rigid3d(QuaternionFromRotationVector(Eigen::Vector3d(0.2, -0.4, 0.25) * kDeg), Eigen::Vector3d(0.03, -0.02, 0.05));
  const Calibration reference = ApplyCorrection(Truth(), c);
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0, 1);
  Eigen::Matrix<double, 8, 8> a;
  for (int i = 0; i < 64; ++i) a.data()[i] = n(rng);
  const Eigen::Vector4d scale(1e-3, 1e-2, 2.0, 1e-2);  // rad, m, px, -
  Eigen::Matrix<double, 8, 1> d;
  d << scale[0], scale[0], scale[0], scale[1], scale[1], scale[1], scale[2], scale[3];
  r.covariance = d.asDiagonal() * (a * a.transpose()) * d.asDiagonal();

  const double g0 = r.theta.f / (1 + r.theta.xi);
  auto theta_at = [&](const Eigen::Matrix<double, 8, 1>& x) {
    Calibration t = r.theta;
    t.cam_from_lidar = Rigid3d(QuaternionFromRotationVector(x.head<3>()) * r.theta.cam_from_lidar.rotation,
                               r.theta.cam_from_lidar.translation + x.segment<3>(3));
    t.xi = r.theta.xi + x[7];
    t.f = (g0 + x[6]) * (1 + t.xi);
    return t;
  };
  Eigen::Matrix<double, 8, 8> j;
  for (int i = 0; i < 8; ++i) {
    Eigen::Matrix<double, 8, 1> h = Eigen::Matrix<double, 8, 1>::Zero();
    h[i] = 1e-6;
    j.col(i) = (ThetaTangent::Between(reference, theta_at(h)).ToVector() -
                ThetaTangent::Between(reference, theta_at(-h)).ToVector()) / 2e-6;
  }
  const Eigen::Matrix<double, 8, 8> expected = j * r.covariance * j.transpose();
  const Eigen::Matrix<double, 8, 8> got = TangentCovariance(r, reference);
  for (int i = 0; i < 8; ++i)
    for (int k = 0; k < 8; ++k)
      EXPECT_NEAR(got(i, k), expected(i, k), 1e-2 * std::sqrt(expected(i, i) * expected(k, k))) << i << "," << k;
}

TEST(Refine, RejectsBadOptionsAndSizes) {
  RefineOptions bad;
  bad.caps_px = {};
  EXPECT_THROW(MakeRefineFrame(cv::Mat(10, 10, CV_8UC1), LidarCloud(), bad), ConfigError);
  bad = RefineOptions();
  bad.place_frames = -1;
  EXPECT_THROW(MakeRefineFrame(cv::Mat(10, 10, CV_8UC1), LidarCloud(), bad), ConfigError);
  bad = RefineOptions();
  bad.clahe_tiles = 0;
  EXPECT_THROW(MakeRefineFrame(cv::Mat(10, 10, CV_8UC1), LidarCloud(), bad), ConfigError);
  const RefineOptions o;
  EXPECT_THROW(MakeRefineFrame(cv::Mat(), LidarCloud(), o), std::invalid_argument);
  const std::vector<RefineFrame> frames = {MakeRefineFrame(cv::Mat(20, 30, CV_8UC1, cv::Scalar(0)), LidarCloud(), o)};
  EXPECT_THROW(Refine(frames, Truth(), o), std::invalid_argument);  // 640 x 240 theta, 30 x 20 frame
  EXPECT_THROW(Refine({}, Truth(), o), std::invalid_argument);
}

}  // namespace
}  // namespace calica
