// Edge alignment (calica/tracker/edge_alignment.h) on an analytic scene: posts in
// front of a far wall, the image rendered by exact ray casting through a USM
// camera (core/camera_models.h's unprojection, itself tested against
// cv::omnidir), the scan by the same ray caster from a spinning-Lidar grid.
// The truth is known exactly, so the tests check where the cost's minimum is.
#include "calica/tracker/edge_alignment.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "core/error.h"
#include "tests/calica/analytic_scene.h"

namespace calica {
namespace {

using test_scene::AnalyticScene;

// Lidar frame: x forward, y left, z up. Posts 0.3 m wide at 10 m, from 40 deg
// left to 40 deg right every 10 deg, 5 m tall; a wall at x = 30 m.
AnalyticScene Posts() {
  AnalyticScene s;
  for (int deg = -40; deg <= 40; deg += 10) {
    const double y = 10.0 * std::tan(deg * M_PI / 180.0);
    s.boxes.push_back({Eigen::Vector3d(10.0, y - 0.15, -2.0), Eigen::Vector3d(10.3, y + 0.15, 3.0)});
  }
  s.box_grey = 220;
  s.wall_grey = 60;
  return s;
}

Calibration Truth() { return test_scene::TestRig(Eigen::Vector3d(0, 0.1, 0)); }

class EdgeAlignment : public ::testing::Test {
 protected:
  void SetUp() override {
    scene_ = Posts();
    truth_ = Truth();
    cloud_ = test_scene::Scan(scene_);
    frame_ = MakeEdgeFrame(test_scene::Render(truth_, scene_), cloud_, EdgeAlignmentOptions());
  }
  AnalyticScene scene_;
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
