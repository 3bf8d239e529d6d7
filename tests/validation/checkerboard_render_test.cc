// The checkerboard baseline on rendered, noise-free images (the baseline's
// accuracy contract): first the detected corners against the projection of the
// scene's known 3-D corners with the true theta (core USM model, pixel
// centre (0, 0)), then a short `calica sim --no-camera-noise` sequence
// through RunSequenceCheckerboard: f, xi and eps0 against the issue's
// bounds, and the Ceres result against cv::omnidir::calibrate.
#include <gtest/gtest.h>

#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "scenes/description.h"
#include "scenes/generate.h"
#include "sim/camera_renderer.h"
#include "sim/embree_scene.h"
#include "sim/sequence_writer.h"
#include "tests/core/temp_dir.h"
#include "tests/validation/omnidir_in_pixels.h"
#include "validation/checkerboard.h"

namespace calica {
namespace {

// 16 samples per pixel: the stratified jitter of fewer samples leaves edge
// pixels noisy enough to dominate the corner error (measured on the default
// scene: 0.046 px RMSE at 4 spp, 0.017 px at 16, 0.008 px at 64).
constexpr int kSamplesPerPixel = 16;

BoardGeometry BoardOf(const SceneDescription& d) {
  return BoardGeometry{d.checkerboard.squares_y - 1, d.checkerboard.squares_x - 1, d.checkerboard.square_m};
}

// The true image positions of a target's inner corners in the detector's
// row-major order (row = board y, column = board x).
std::vector<Eigen::Vector2d> ProjectedCorners(const CheckerboardTarget& target, const Calibration& theta,
                                              const Rigid3d& lidar_from_world) {
  std::vector<Eigen::Vector2d> out;
  for (int j = 0; j < target.squares_y - 1; ++j)
    for (int i = 0; i < target.squares_x - 1; ++i) {
      const auto uv = theta.ProjectLidarPoint(lidar_from_world * target.InnerCornerInWorld(i, j));
      EXPECT_TRUE(uv.has_value());
      out.push_back(uv.value_or(Eigen::Vector2d::Zero()));
    }
  return out;
}

struct Match {
  double rmse_px = 1e9;
  Eigen::Vector2d mean_error_px = Eigen::Vector2d::Zero();
};

// A detection's error against the truth under the grid symmetry (identity,
// row flip, column flip, both) that fits it best: OpenCV numbers the
// corners from whichever end it finds first.
Match BestMatch(const std::vector<Eigen::Vector2d>& detection, const std::vector<Eigen::Vector2d>& truth, int rows,
                int cols) {
  Match best;
  for (int flip = 0; flip < 4; ++flip) {
    double sum = 0;
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) {
        const int tr = (flip & 1) ? rows - 1 - r : r, tc = (flip & 2) ? cols - 1 - c : c;
        const Eigen::Vector2d e = detection[static_cast<size_t>(r * cols + c)] - truth[static_cast<size_t>(tr * cols + tc)];
        sum += e.squaredNorm();
        mean += e;
      }
    const double rmse = std::sqrt(sum / (rows * cols));
    if (rmse < best.rmse_px) best = {rmse, mean / (rows * cols)};
  }
  return best;
}

TEST(CheckerboardRender, DetectedCornersAreTheProjectedBoardCorners) {
  const SceneDescription d = DefaultSceneDescription(SceneKind::kCheckerboard);
  const Scene scene = GenerateScene(d, 3);
  const EmbreeScene embree(scene);
  const CameraRenderer camera(embree);
  CameraRenderOptions options;
  options.samples_per_pixel = kSamplesPerPixel;
  options.noise = false;
  const Calibration& theta = d.rig.theta0;
  const CameraFrame frame = camera.Render(0, theta, options);
  testing_util::TempDir dir("calica_cb_render_");
  cv::Mat bgr;
  cv::cvtColor(frame.rgb, bgr, cv::COLOR_RGB2BGR);
  ASSERT_TRUE(cv::imwrite(dir / "frame.png", bgr));

  const BoardGeometry board = BoardOf(d);
  const auto detections = DetectCheckerboards(dir / "frame.png", board);
  ASSERT_EQ(detections.size(), scene.checkerboards.size());
  const Rigid3d lidar_from_world = scene.trajectory.At(0.0).Inverse();
  std::vector<bool> used(scene.checkerboards.size(), false);
  for (const auto& det : detections) {
    Match best;
    size_t which = 0;
    for (size_t t = 0; t < scene.checkerboards.size(); ++t) {
      const Match m = BestMatch(det, ProjectedCorners(scene.checkerboards[t], theta, lidar_from_world), board.rows, board.cols);
      if (m.rmse_px < best.rmse_px) best = m, which = t;
    }
    std::cout << "board " << which << ": corner RMSE " << best.rmse_px << " px, mean offset "
              << best.mean_error_px.transpose() << " px\n";
    EXPECT_FALSE(used[which]) << "two detections of board " << which;
    used[which] = true;
    // The X-junction fit on the linearised image lands within ~0.02 px of
    // the truth (measured 0.014-0.019 px per board); 0.04 px leaves room for
    // other layouts and is still 2.5x below the issue's eps0 bound. Plain
    // cv::cornerSubPix gave ~0.07 px on these images.
    EXPECT_LT(best.rmse_px, 0.04) << "board " << which;
    // No systematic offset: a half-pixel error in the pixel-centre
    // convention (renderer, model or detector) would show as 0.5 px here.
    EXPECT_LT(best.mean_error_px.norm(), 0.01) << "board " << which << " mean " << best.mean_error_px.transpose();
  }
}

TEST(CheckerboardRender, NoiseFreeSequenceMeetsTheIssueBounds) {
  testing_util::TempDir dir("calica_cb_sequence_");
  SequenceOptions sim;
  sim.scene = "checkerboard";
  sim.frames = 8;  // 24 board views; the ego creeps 0.14 m meanwhile
  sim.seed = 0;
  sim.samples_per_pixel = kSamplesPerPixel;
  sim.camera_noise = false;
  sim.out = dir / "seq";
  sim.progress = false;
  WriteSequence(sim);

  SequenceCheckerboardOptions options;
  options.data = sim.out;
  options.out = dir / "CALIB.json";
  const CheckerboardResult r = RunSequenceCheckerboard(options);
  std::cout << r.BriefReport() << "\n";
  const Calibration truth = DefaultSceneDescription(SceneKind::kCheckerboard).rig.theta0;
  ASSERT_TRUE(r.converged) << r.BriefReport();
  EXPECT_EQ(r.num_views, 3 * sim.frames) << r.BriefReport();
  // The issue's bounds (measured here: f 0.01 px, xi 6e-5 off, eps0 0.017 px).
  EXPECT_NEAR(r.intrinsics.f, truth.f, 0.5) << r.BriefReport();
  EXPECT_NEAR(r.intrinsics.xi, truth.xi, 0.005) << r.BriefReport();
  EXPECT_LT(r.rmse_px, 0.1) << r.BriefReport();
  // The principal point has no bound in the issue; a pixel would mean a
  // broken pixel convention (measured: within 0.1 px).
  EXPECT_NEAR(r.intrinsics.cx, truth.cx, 1.0);
  EXPECT_NEAR(r.intrinsics.cy, truth.cy, 1.0);
  // Cross-check: OpenCV on every view, agreeing to the issue's 1e-3
  // relative (measured 1.9e-4) and reaching the same residual.
  ASSERT_TRUE(r.opencv.has_value());
  EXPECT_TRUE(r.opencv->ok) << r.opencv->message;
  EXPECT_EQ(r.opencv->views_used, r.num_views) << r.opencv->message;
  EXPECT_LT(r.opencv->max_relative_difference, 1e-3) << r.BriefReport();
  EXPECT_NEAR(r.opencv->rms_px, r.rmse_px, 0.01 * r.rmse_px) << r.BriefReport();

  // CALIB.json carries the same numbers.
  std::ifstream in(options.out);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_DOUBLE_EQ(j["theta"]["f"].get<double>(), r.intrinsics.f);
  EXPECT_DOUBLE_EQ(j["eps0_px"].get<double>(), r.rmse_px);
  EXPECT_EQ(j["views"].get<int>(), r.num_views);
  EXPECT_DOUBLE_EQ(j["opencv_omnidir"]["f"].get<double>(), r.opencv->f);
}

// Why CrossCheckWithOmnidir hands OpenCV its corners in 4-pixel units:
// given pixels, OpenCV's initialiser (xi = 1 guess, 100 px cut) drops views
// of the shipped scene's close boards; the same corners in the larger unit
// all survive. Exact projected corners, no rendering.
TEST(CheckerboardRender, CrossCheckKeepsViewsOpenCvDropsInPixels) {
  const SceneDescription d = DefaultSceneDescription(SceneKind::kCheckerboard);
  const Scene scene = GenerateScene(d, 0);
  const Calibration& theta = d.rig.theta0;
  const BoardGeometry board = BoardOf(d);
  std::vector<std::vector<Eigen::Vector2d>> views;
  for (int frame = 0; frame < 8; ++frame) {
    const Rigid3d lidar_from_world = scene.trajectory.At(frame * scene.frame_period_s).Inverse();
    for (const CheckerboardTarget& t : scene.checkerboards) views.push_back(ProjectedCorners(t, theta, lidar_from_world));
  }
  const testing_util::OmnidirInPixels plain =
      testing_util::CalibrateOmnidirInPixels(board, views, cv::Size(theta.width, theta.height));
  EXPECT_LT(plain.idx.total(), views.size()) << "OpenCV kept every view in pixels: the change of units may be unneeded";

  const CheckerboardResult ours = CalibrateCheckerboard(board, views, theta, CheckerboardOptions{});
  ASSERT_TRUE(ours.converged);
  const OpenCvCrossCheck cc = CrossCheckWithOmnidir(board, views, theta, ours);
  ASSERT_TRUE(cc.ok) << cc.message;
  EXPECT_EQ(cc.views_used, static_cast<int>(views.size())) << cc.message;
  // Exact corners: both reach the truth (tolerances as in checkerboard_test).
  EXPECT_NEAR(cc.f, theta.f, 1e-3 * theta.f);
  EXPECT_NEAR(cc.xi, theta.xi, 1e-3);
  EXPECT_LT(cc.max_relative_difference, 1e-3);
}

}  // namespace
}  // namespace calica
