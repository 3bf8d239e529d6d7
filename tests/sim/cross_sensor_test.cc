// Cross-sensor consistency (the simulator's accuracy contract): a Lidar sweep and a camera frame of the
// same instant, both rendered with the true theta and no noise, must agree:
// projecting each Lidar point with theta lands it on a pixel whose depth is
// the point's camera z. The truth here is the other sensor: the two share
// only the scene and the calibration, not code paths (the Lidar casts from
// the Lidar origin along its firing table with per-column poses; the camera
// from the camera centre along USM rays).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "sim/camera_renderer.h"
#include "sim/lidar.h"
#include "tests/sim/analytic_scenes.h"

namespace calica {
namespace {

struct Agreement {
  long compared = 0;  // points on non-edge pixels
  long agree = 0;
  double Fraction() const { return compared ? static_cast<double>(agree) / compared : 0.0; }
};

// Depth at a sub-pixel position by bilinear interpolation of the four pixel
// centres around it; "edge" when any of them has no hit or their depths
// spread by more than 5% (a depth discontinuity between them).
std::optional<double> InterpolatedDepth(const cv::Mat& depth, const Eigen::Vector2d& uv) {
  const int x0 = static_cast<int>(std::floor(uv.x())), y0 = static_cast<int>(std::floor(uv.y()));
  if (x0 < 0 || y0 < 0 || x0 + 1 >= depth.cols || y0 + 1 >= depth.rows) return std::nullopt;
  const double d00 = depth.at<float>(y0, x0), d10 = depth.at<float>(y0, x0 + 1);
  const double d01 = depth.at<float>(y0 + 1, x0), d11 = depth.at<float>(y0 + 1, x0 + 1);
  const double lo = std::min({d00, d10, d01, d11}), hi = std::max({d00, d10, d01, d11});
  if (!(lo > 0.0) || hi > 1.05 * lo) return std::nullopt;
  const double ax = uv.x() - x0, ay = uv.y() - y0;
  return (d00 * (1 - ax) + d10 * ax) * (1 - ay) + (d01 * (1 - ax) + d11 * ax) * ay;
}

Agreement Compare(const LidarSweep& sweep, const cv::Mat& depth, const Calibration& theta) {
  Agreement a;
  for (const auto& p : sweep.points) {
    const Eigen::Vector3d point_in_cam = theta.cam_from_lidar * Eigen::Vector3d(p[0], p[1], p[2]);
    const auto uv = theta.ProjectLidarPoint(Eigen::Vector3d(p[0], p[1], p[2]));
    if (!uv || !theta.InImage(*uv)) continue;
    const auto d = InterpolatedDepth(depth, *uv);
    if (!d) continue;
    ++a.compared;
    // 1% (the simulator's accuracy contract). Bilinear interpolation of z on a plane between pixel
    // centres errs by < 0.1% except at grazing road pixels near the horizon.
    if (std::abs(*d - point_in_cam.z()) <= 0.01 * point_in_cam.z()) ++a.agree;
  }
  return a;
}

TEST(CrossSensor, LidarPointsAgreeWithTheDepthBufferUnderTheTrueTheta) {
  Scene scene = testing::StreetScene();
  // Moving and turning ego: the sweep is motion compensated to the frame
  // time, at which the camera exposes.
  scene.trajectory.times_s = {0.0, 1.0};
  scene.trajectory.world_from_lidar = {
      Rigid3d(), Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.15, Eigen::Vector3d::UnitZ())), Eigen::Vector3d(8, 0.3, 0))};
  const EmbreeScene embree(scene);
  const LidarSimulator lidar(embree, LidarModelByName("hdl64e"));
  const CameraRenderer camera(embree);
  const Calibration theta = testing::KittiLikeTheta(0.48);
  LidarOptions lidar_options;
  lidar_options.noise = false;
  CameraRenderOptions camera_options;
  camera_options.noise = false;
  const int frame = 3;
  const LidarSweep sweep = lidar.Simulate(frame, lidar_options);
  const CameraFrame image = camera.Render(frame, theta, camera_options);

  const Agreement truth = Compare(sweep, image.depth, theta);
  // theta off by 0.5 deg (rotation about the camera x axis, applied on the
  // camera side as a correction delta would be).
  Calibration off = theta;
  off.cam_from_lidar =
      Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.5 * M_PI / 180, Eigen::Vector3d::UnitX())), Eigen::Vector3d::Zero()) *
      theta.cam_from_lidar;
  const Agreement wrong = Compare(sweep, image.depth, off);
  std::printf("cross-sensor agreement within 1%%: true theta %.4f (%ld of %ld points), theta off by 0.5 deg %.4f (%ld of %ld)\n",
              truth.Fraction(), truth.agree, truth.compared, wrong.Fraction(), wrong.agree, wrong.compared);
  EXPECT_GT(truth.compared, 10000);
  EXPECT_GE(truth.Fraction(), 0.95);
  // "Drops measurably": at least 10 percentage points here (a 0.5 deg pitch
  // moves points ~9 px vertically, onto road rows at other depths).
  EXPECT_LT(wrong.Fraction(), truth.Fraction() - 0.10);
}

}  // namespace
}  // namespace calica
