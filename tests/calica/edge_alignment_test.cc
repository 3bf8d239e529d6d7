// Edge alignment (calica/edge_alignment.h) on an analytic scene: posts in
// front of a far wall, the image rendered by exact ray casting through a USM
// camera (core/camera_models.h's unprojection, itself tested against
// cv::omnidir), the scan by the same ray caster from a spinning-Lidar grid.
// The truth is known exactly, so the tests check where the cost's minimum is.
// The slab-test caster below, rather than sim/'s Embree renderer, keeps the
// truth independent of the renderer (its textures, noise, sampling) and the
// test within the torch-free tracker library's dependencies.
#include "calica/edge_alignment.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "core/error.h"

namespace calica {
namespace {

struct Box {
  Eigen::Vector3d lo, hi;
};

// Lidar frame: x forward, y left, z up. Posts 0.3 m wide at 10 m, from 40 deg
// left to 40 deg right every 10 deg, 5 m tall; a wall at x = 30 m.
std::vector<Box> Posts() {
  std::vector<Box> boxes;
  for (int deg = -40; deg <= 40; deg += 10) {
    const double y = 10.0 * std::tan(deg * M_PI / 180.0);
    boxes.push_back({Eigen::Vector3d(10.0, y - 0.15, -2.0), Eigen::Vector3d(10.3, y + 0.15, 3.0)});
  }
  return boxes;
}

// Distance along the unit ray d from the origin to the first hit; 0 = post,
// 1 = wall, -1 = nothing.
int Cast(const std::vector<Box>& boxes, const Eigen::Vector3d& d, double* t_hit) {
  double best = 1e30;
  int what = -1;
  for (const Box& b : boxes) {  // slab test
    double t0 = 0, t1 = 1e30;
    bool hit = true;
    for (int a = 0; a < 3 && hit; ++a) {
      if (std::abs(d[a]) < 1e-12) {
        hit = b.lo[a] <= 0 && 0 <= b.hi[a];
        continue;
      }
      double ta = b.lo[a] / d[a], tb = b.hi[a] / d[a];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
      hit = t0 <= t1;
    }
    if (hit && t0 < best) best = t0, what = 0;
  }
  if (d.x() > 0 && 30.0 / d.x() < best) best = 30.0 / d.x(), what = 1;
  *t_hit = best;
  return what;
}

Calibration Truth() {
  Calibration t;
  t.width = 640;
  t.height = 240;
  t.xi = 0.5;
  t.f = 400.0 * (1.0 + t.xi);  // centre magnification g = 400 px
  t.cx = 319.5;
  t.cy = 119.5;
  Eigen::Matrix3d r;  // camera x right, y down, z forward from the Lidar axes
  r << 0, -1, 0, 0, 0, -1, 1, 0, 0;
  t.cam_from_lidar = Rigid3d(Eigen::Quaterniond(r), Eigen::Vector3d(0, 0.1, 0));
  return t;
}

cv::Mat Render(const Calibration& theta, const std::vector<Box>& boxes) {
  cv::Mat img(theta.height, theta.width, CV_8UC1, cv::Scalar(0));
  const auto params = theta.UsmParams();
  const Rigid3d lidar_from_cam = theta.cam_from_lidar.Inverse();
  // Rays from the camera centre: shift the boxes instead of the origin.
  std::vector<Box> moved = boxes;
  for (Box& b : moved) {
    b.lo -= lidar_from_cam.translation;
    b.hi -= lidar_from_cam.translation;
  }
  for (int v = 0; v < img.rows; ++v) {
    for (int u = 0; u < img.cols; ++u) {
      const auto ray = CamFromImg(CameraModelId::kUsm, params.data(), Eigen::Vector2d(u, v));
      if (!ray) continue;
      const Eigen::Vector3d d = lidar_from_cam.rotation * *ray;
      double t;
      const int what = Cast(moved, d, &t);
      img.at<uint8_t>(v, u) = what == 0 ? 220 : what == 1 ? 60 : 0;
    }
  }
  return img;
}

LidarCloud Scan(const std::vector<Box>& boxes) {
  LidarCloud cloud;
  for (double el = -10.0; el <= 10.0; el += 0.4) {
    for (double az = -70.0; az <= 70.0; az += 0.17) {
      const double a = az * M_PI / 180, e = el * M_PI / 180;
      const Eigen::Vector3d d(std::cos(e) * std::cos(a), std::cos(e) * std::sin(a), std::sin(e));
      double t;
      if (Cast(boxes, d, &t) < 0) continue;
      const Eigen::Vector3d p = t * d;
      cloud.push_back({float(p.x()), float(p.y()), float(p.z()), 0.5f});
    }
  }
  return cloud;
}

class EdgeAlignment : public ::testing::Test {
 protected:
  void SetUp() override {
    boxes_ = Posts();
    truth_ = Truth();
    cloud_ = Scan(boxes_);
    frame_ = MakeEdgeFrame(Render(truth_, boxes_), cloud_, EdgeAlignmentOptions());
  }
  std::vector<Box> boxes_;
  Calibration truth_;
  LidarCloud cloud_;
  EdgeFrame frame_;
};

TEST_F(EdgeAlignment, EdgePointsAreTheNearSidesOfTheDiscontinuities) {
  // Every post is seen over several columns and rows; its two silhouette
  // columns give edge points, the wall behind gives none (a wall point's
  // neighbours are nearer or level with it).
  ASSERT_GT(frame_.edge_points_in_lidar.size(), 9u * 2 * 20);
  for (const Eigen::Vector3d& p : frame_.edge_points_in_lidar) EXPECT_LT(p.x(), 10.31) << p.transpose();
}

TEST_F(EdgeAlignment, EdgePointsDoNotDependOnThePointOrder) {
  LidarCloud shuffled = cloud_;
  std::mt19937 rng(7);
  std::shuffle(shuffled.begin(), shuffled.end(), rng);
  const EdgeFrame again = MakeEdgeFrame(cv::Mat(frame_.distance.size(), CV_8UC1, cv::Scalar(0)), shuffled, EdgeAlignmentOptions());
  auto sorted = [](std::vector<Eigen::Vector3d> v) {
    std::sort(v.begin(), v.end(), [](const auto& a, const auto& b) { return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3); });
    return v;
  };
  EXPECT_EQ(sorted(again.edge_points_in_lidar), sorted(frame_.edge_points_in_lidar));
}

TEST_F(EdgeAlignment, CostIsLowestAtTheTruth) {
  // At the truth the silhouette points land within a pixel or two of the
  // rendered edges (a Lidar point lies up to half a 0.17 deg column inside
  // the post: about 1.2 px here, plus Canny's placement).
  const double at_truth = EdgeAlignmentCost(frame_, truth_);
  Calibration g_off = truth_;
  g_off.f *= 1.02;  // 2 % of g: 8 px at the posts at +-40 deg
  Calibration xi_off = truth_;
  xi_off.xi += 0.1;
  xi_off.f = 400.0 * (1.0 + xi_off.xi);  // g held
  EXPECT_LT(at_truth, EdgeAlignmentCost(frame_, g_off));
  EXPECT_LT(at_truth, EdgeAlignmentCost(frame_, xi_off));
}

TEST_F(EdgeAlignment, ScanFindsTheTrueCentreMagnificationAndXi) {
  // Centred 3 % off in g and 0.12 off in xi; the grid steps are 0.5 % and
  // 0.01, so the truth is a grid point within one step of the minimum.
  const IntrinsicsScan s = ScanIntrinsics({frame_}, {truth_}, 400.0 * 1.03 * (1.0 + 0.62), 0.62, IntrinsicsScanOptions());
  EXPECT_NEAR(s.f / (1 + s.xi) / 400.0 - 1, 0.0, 0.005 + 1e-9);
  EXPECT_NEAR(s.xi, 0.5, 0.01 + 1e-9);
  EXPECT_LT(s.cost, s.cost_at_centre);
}

TEST_F(EdgeAlignment, RejectsBadOptionsAndSizes) {
  EdgeAlignmentOptions bad;
  bad.truncate_px = 0;
  EXPECT_THROW(MakeEdgeFrame(cv::Mat(10, 10, CV_8UC1), cloud_, bad), ConfigError);
  Calibration other = truth_;
  other.width = 100;
  EXPECT_THROW(EdgeAlignmentCost(frame_, other), std::invalid_argument);
}

}  // namespace
}  // namespace calica
