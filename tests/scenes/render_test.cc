// Every shipped scene renders through sim/, and each shows what makes it
// that scene: city rich in SIFT features and highway poor; the tunnel wall is
// flat for the Lidar but a converging tunnel for the camera; the checkerboard
// targets are found by cv::findChessboardCorners where they truly are.
#include <gtest/gtest.h>

#include <iostream>
#include <opencv2/calib3d.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include "scenes/generate.h"
#include "sim/camera_renderer.h"
#include "sim/embree_scene.h"
#include "sim/lidar.h"
#include "sim/lidar_model.h"

namespace calica {
namespace {

struct Rendered {
  CameraFrame image;
  LidarSweep sweep;
  Calibration theta;
  Rigid3d world_from_lidar;
};

Rendered RenderFrame(const Scene& scene, const SceneDescription& d, int frame) {
  const EmbreeScene embree(scene);
  CameraRenderer camera(embree);
  LidarSimulator lidar(embree, LidarModelByName(d.rig.lidar));
  Rendered r;
  r.theta = d.rig.theta0;
  CameraRenderOptions options;
  options.seed = 1;
  r.image = camera.Render(frame, r.theta, options);
  LidarOptions lidar_options;
  lidar_options.seed = 1;
  r.sweep = lidar.Simulate(frame, lidar_options);
  r.world_from_lidar = scene.trajectory.At(frame * scene.frame_period_s);
  return r;
}

cv::Mat Gray(const CameraFrame& f) {
  cv::Mat gray;
  cv::cvtColor(f.rgb, gray, cv::COLOR_RGB2GRAY);
  return gray;
}

int SiftCount(const SceneDescription& d, int frame) {
  const Scene scene = GenerateScene(d, 1);
  const Rendered r = RenderFrame(scene, d, frame);
  std::vector<cv::KeyPoint> keypoints;
  cv::SIFT::create()->detect(Gray(r.image), keypoints, r.image.valid);
  return static_cast<int>(keypoints.size());
}

TEST(SceneRender, EveryShippedSceneRendersWithContentInBothSensors) {
  for (SceneKind kind : AllSceneKinds()) {
    SCOPED_TRACE(SceneKindName(kind));
    const SceneDescription d = DefaultSceneDescription(kind);
    const Scene scene = GenerateScene(d, 2);
    const Rendered r = RenderFrame(scene, d, 5);
    // Most of the image sees geometry (not sky), and the sweep has returns.
    const double hit = cv::countNonZero(r.image.depth > 0) / double(r.image.depth.total());
    EXPECT_GT(hit, 0.3);
    EXPECT_GT(r.sweep.points.size(), 20000u);
    cv::Scalar mean, stddev;
    cv::meanStdDev(Gray(r.image), mean, stddev);
    EXPECT_GT(stddev[0], 10.0);  // not a flat image
  }
}

TEST(SceneRender, HighwayHasFarFewerSiftKeypointsThanCity) {
  // Default SIFT (OpenCV: contrast threshold 0.04, 3 octave layers) on the
  // valid region of frame 10 of each shipped scene, seed 1.
  const int city = SiftCount(DefaultSceneDescription(SceneKind::kCity), 10);
  const int highway = SiftCount(DefaultSceneDescription(SceneKind::kHighway), 10);
  const int residential = SiftCount(DefaultSceneDescription(SceneKind::kResidential), 10);
  std::cout << "SIFT key-points, frame 10: city " << city << ", residential " << residential << ", highway " << highway
            << "\n";
  RecordProperty("sift_city", city);
  RecordProperty("sift_highway", highway);
  RecordProperty("sift_residential", residential);
  // "Far fewer": under a third (measured: city 985, highway 257 with seed 1).
  // The paper drops frames below a SIFT threshold, so the highway must be able
  // to fall under one the city clears. What remains on the highway is mostly
  // 1-spp staircase aliasing along its long straight edges, not texture.
  EXPECT_LT(3 * highway, city);
  EXPECT_LT(highway, residential);
}

TEST(SceneRender, TunnelWallIsFlatForTheLidarAndATunnelForTheCamera) {
  const SceneDescription d = DefaultSceneDescription(SceneKind::kTunnelWall);
  const Scene scene = GenerateScene(d, 1);
  const TunnelWallParams& t = d.tunnel_wall;
  // The frame whose pose is the painting's design eye.
  const double eye_x = t.wall_distance_m - t.paint_eye_distance_m;
  const int frame = static_cast<int>(std::lround((eye_x - d.ego.start_x_m) / d.ego.speed_mps / scene.frame_period_s));
  const Rendered r = RenderFrame(scene, d, frame);
  const double wall_in_lidar = t.wall_distance_m - r.world_from_lidar.translation.x();
  ASSERT_NEAR(wall_in_lidar, t.paint_eye_distance_m, 0.05);

  // Lidar: every return ahead within the tunnel's painted width that is
  // above the road lies on the wall plane. Tolerance 0.12 m = 6 sigma of the
  // 2 cm range noise (the ray is within 8 deg of the wall normal, so the x
  // error is the range error times cos <= 1). Nothing is seen beyond it.
  int on_wall = 0, beyond = 0;
  for (const auto& p : r.sweep.points) {
    const double z_world = p[2] + d.rig.lidar_height_m;
    if (p[0] < 5 || std::abs(p[1]) > t.tunnel_width_m / 2 || z_world < 0.5) continue;
    if (p[0] > wall_in_lidar + 0.12) ++beyond;
    else if (std::abs(p[0] - wall_in_lidar) < 0.12) ++on_wall;
  }
  EXPECT_GT(on_wall, 100);
  EXPECT_EQ(beyond, 0);

  // Camera: on the pixels that see the wall (EXR depth = the wall's camera z),
  // straight edges converge to the vanishing point of the road direction.
  const Eigen::Vector3d far_ahead(1e5, 0, 0);  // +x of the world = +x of the Lidar here (no yaw)
  const std::optional<Eigen::Vector2d> vp = r.theta.ProjectLidarPoint(far_ahead);
  ASSERT_TRUE(vp.has_value());
  const double wall_z_cam = (r.theta.cam_from_lidar * Eigen::Vector3d(wall_in_lidar, 0, 0)).z();
  auto converging_segments = [&](const CameraFrame& image, int* slanted_out) {
    cv::Mat wall_mask = cv::abs(image.depth - float(wall_z_cam)) < 0.5f;
    cv::erode(wall_mask, wall_mask, cv::Mat(), cv::Point(-1, -1), 3);  // drop the wall's outline
    cv::Mat edges;
    cv::Canny(Gray(image), edges, 40, 120);
    edges &= wall_mask;
    std::vector<cv::Vec4i> segments;
    cv::HoughLinesP(edges, segments, 1, CV_PI / 360, 25, 20, 3);
    int converging = 0, slanted = 0;
    for (const cv::Vec4i& s : segments) {
      const Eigen::Vector2d a(s[0], s[1]), b(s[2], s[3]);
      const Eigen::Vector2d dir = (b - a).normalized();
      const double angle = std::abs(std::atan2(dir.y(), dir.x())) * 180 / M_PI;
      if (angle < 10 || angle > 170 || std::abs(angle - 90) < 5) continue;  // horizontal / vertical
      ++slanted;
      const Eigen::Vector2d n(-dir.y(), dir.x());
      if (std::abs(n.dot(*vp - a)) < 15.0) ++converging;  // the line passes within 15 px of the VP
    }
    *slanted_out = slanted;
    return converging;
  };
  int slanted = 0;
  const int converging = converging_segments(r.image, &slanted);
  std::cout << "tunnel-wall: " << on_wall << " Lidar returns on the wall plane; " << converging << " of " << slanted
            << " slanted wall segments pass the vanishing point (" << vp->x() << ", " << vp->y() << ")\n";
  EXPECT_GE(converging, 6);
  EXPECT_GE(converging, slanted / 2);

  // Control: the same wall with a plain concrete face shows no such structure.
  Scene plain = scene;
  for (Material& m : plain.materials)
    if (m.texture == TextureKind::kImage) {
      m.texture = TextureKind::kConcrete;
      m.albedo = {0.5f, 0.5f, 0.48f};
      m.albedo2 = {0.35f, 0.35f, 0.33f};
    }
  const Rendered control = RenderFrame(plain, d, frame);
  int control_slanted = 0;
  EXPECT_LE(converging_segments(control.image, &control_slanted), 1);
}

TEST(SceneRender, CheckerboardsAreFoundWhereTheyAre) {
  const SceneDescription d = DefaultSceneDescription(SceneKind::kCheckerboard);
  const Scene scene = GenerateScene(d, 1);
  const Rendered r = RenderFrame(scene, d, 0);
  const cv::Mat gray = Gray(r.image);
  const Rigid3d lidar_from_world = r.world_from_lidar.Inverse();
  int found = 0;
  for (const CheckerboardTarget& target : scene.checkerboards) {
    // The projected inner corners (truth) and their bounding box.
    std::vector<Eigen::Vector2d> truth;
    cv::Rect box;
    for (int j = 0; j < target.squares_y - 1; ++j)
      for (int i = 0; i < target.squares_x - 1; ++i) {
        const auto uv = r.theta.ProjectLidarPoint(lidar_from_world * target.InnerCornerInWorld(i, j));
        ASSERT_TRUE(uv && r.theta.InImage(*uv));
        truth.push_back(*uv);
        const cv::Rect px(int(uv->x()), int(uv->y()), 1, 1);
        box = box.area() == 0 ? px : (box | px);
      }
    const int pad = int(0.6 * std::max(box.width, box.height) / (target.squares_x - 1) * 2);
    const cv::Rect crop = cv::Rect(box.x - pad, box.y - pad, box.width + 2 * pad, box.height + 2 * pad) &
                          cv::Rect(0, 0, gray.cols, gray.rows);
    std::vector<cv::Point2f> corners;
    const bool ok = cv::findChessboardCorners(gray(crop), cv::Size(target.squares_x - 1, target.squares_y - 1), corners,
                                              cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
    if (!ok) continue;
    ++found;
    cv::cornerSubPix(gray(crop), corners, cv::Size(3, 3), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.01));
    // Each detection lies on a true corner: 1 px covers the 1-spp rendering
    // (edges quantised to the pixel grid) and sub-pixel refinement error.
    double worst = 0;
    for (const cv::Point2f& c : corners) {
      double best = 1e9;
      for (const Eigen::Vector2d& t : truth) best = std::min(best, (t - Eigen::Vector2d(c.x + crop.x, c.y + crop.y)).norm());
      worst = std::max(worst, best);
    }
    EXPECT_LT(worst, 1.0) << "board " << target.object_id;
  }
  std::cout << "checkerboard: " << found << " of " << scene.checkerboards.size() << " boards found\n";
  EXPECT_EQ(found, static_cast<int>(scene.checkerboards.size()));
}

}  // namespace
}  // namespace calica
