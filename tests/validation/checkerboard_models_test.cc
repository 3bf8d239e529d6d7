// A camera model other than the USM end to end: a checkerboard scene whose
// YAML asks for a Kannala-Brandt camera, rendered by `calica sim`
// (WriteSequence), read back from its calib_usm.json (with "model"), and
// calibrated by the checkerboard baseline with that model, cross-checked
// by cv::fisheye::calibrate. Also the pinhole-radtan baseline on exact
// corners against cv::calibrateCamera.
#include <gtest/gtest.h>

#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "core/calib_json.h"
#include "scenes/description.h"
#include "scenes/generate.h"
#include "sim/sequence_writer.h"
#include "tests/core/temp_dir.h"
#include "validation/checkerboard.h"

namespace calica {
namespace {

// 16 samples per pixel, as checkerboard_render_test (corner noise ~0.02 px).
constexpr int kSamplesPerPixel = 16;

SceneDescription KannalaBrandtBoards() {
  SceneDescription d = DefaultSceneDescription(SceneKind::kCheckerboard);
  Calibration& c = d.rig.theta0;
  c.model = CameraModelId::kKannalaBrandt;
  c.xi = 0;
  c.f = 700;  // 1242 px across: a 100 deg horizontal field of view
  c.k = {0.03, -0.01, 0, 0};
  return d;
}

TEST(CheckerboardModels, KannalaBrandtSequenceIsRecoveredByTheBaseline) {
  testing_util::TempDir dir("calica_cb_kb_");
  const SceneDescription d = KannalaBrandtBoards();
  ASSERT_EQ(d.rig.theta0.Validate(), "");
  { std::ofstream(dir / "kb.yaml") << ResolvedYaml(d); }
  // The YAML names the model and reads back as the same camera.
  const SceneDescription back = LoadSceneDescription(dir / "kb.yaml");
  EXPECT_EQ(back.rig.theta0.model, CameraModelId::kKannalaBrandt);
  EXPECT_EQ(back.rig.theta0.Params(), d.rig.theta0.Params());

  SequenceOptions sim;
  sim.scene = dir / "kb.yaml";
  sim.frames = 8;
  sim.seed = 0;
  sim.samples_per_pixel = kSamplesPerPixel;
  sim.camera_noise = false;
  sim.out = dir / "seq";
  sim.progress = false;
  WriteSequence(sim);
  const Calibration truth = ReadCalibUsmJson(dir / "seq/calib_usm.json");
  ASSERT_EQ(truth.model, CameraModelId::kKannalaBrandt);
  EXPECT_EQ(truth.Params(), d.rig.theta0.Params());

  SequenceCheckerboardOptions options;
  options.data = sim.out;
  options.out = dir / "CALIB.json";
  options.calibration.estimate_distortion = true;
  const CheckerboardResult r = RunSequenceCheckerboard(options);
  std::cout << r.BriefReport() << "\n";
  ASSERT_TRUE(r.converged) << r.BriefReport();
  EXPECT_EQ(r.intrinsics.model, CameraModelId::kKannalaBrandt);
  EXPECT_GE(r.num_views, 2 * sim.frames) << r.BriefReport();
  EXPECT_EQ(r.intrinsics.xi, 0.0);
  // Corner noise ~0.02 px over 1296 corners: f and the principal point to
  // a fraction of a pixel (measured: f 0.07 px, cx 0.1 px, cy 0.15 px off).
  // The lens as a whole, as its pixel field (ImageSpaceErrors: a 33 x 13
  // grid to the image corners, model-independent, since k3 and k4 trade
  // against each other): measured 0.19 px RMS, most of it at the image
  // corners beyond the outermost board corners, where the fitted
  // polynomial extrapolates; 0.5 px bounds that and still fails for a
  // wrong model or a lost coefficient (k2 = 0 alone moves it by > 1 px).
  EXPECT_NEAR(r.intrinsics.f, truth.f, 0.5) << r.BriefReport();
  EXPECT_NEAR(r.intrinsics.cx, truth.cx, 0.5) << r.BriefReport();
  EXPECT_NEAR(r.intrinsics.cy, truth.cy, 0.5) << r.BriefReport();
  double field_rms = 0, overlay_rms = 0;
  Calibration fitted = r.intrinsics;
  fitted.cam_from_lidar = truth.cam_from_lidar;
  ImageSpaceErrors(fitted, truth, &field_rms, &overlay_rms);
  std::cout << "field RMS " << field_rms << " px, k " << r.intrinsics.k[0] << " " << r.intrinsics.k[1] << " "
            << r.intrinsics.k[2] << " " << r.intrinsics.k[3] << "\n";
  EXPECT_LT(field_rms, 0.5);
  Calibration no_k2 = truth;
  no_k2.k[1] = 0;
  double no_k2_rms = 0;
  ImageSpaceErrors(no_k2, truth, &no_k2_rms, &overlay_rms);
  EXPECT_GT(no_k2_rms, 1.0);
  EXPECT_LT(r.rmse_px, 0.1) << r.BriefReport();
  // cv::fisheye::calibrate on the same detections agrees.
  ASSERT_TRUE(r.opencv.has_value());
  EXPECT_TRUE(r.opencv->ok) << r.opencv->message;
  EXPECT_EQ(r.opencv->method, "cv::fisheye::calibrate");
  EXPECT_LT(r.opencv->max_relative_difference, 1e-3) << r.BriefReport();
  // CALIB.json: the theta with its model, the cross-check under its key.
  std::ifstream in(options.out);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["theta"]["model"], "KANNALA_BRANDT");
  EXPECT_FALSE(j["theta"].contains("xi"));
  EXPECT_EQ(j["opencv_fisheye"]["method"], "cv::fisheye::calibrate");
}

// Exact projected corners of a pinhole-radtan lens: the Ceres baseline and
// cv::calibrateCamera (fx = fy, k3 = 0) both reach the truth.
TEST(CheckerboardModels, PinholeRadtanBaselineMatchesCalibrateCamera) {
  const SceneDescription base = DefaultSceneDescription(SceneKind::kCheckerboard);
  const Scene scene = GenerateScene(base, 0);
  Calibration theta = base.rig.theta0;
  theta.model = CameraModelId::kPinholeRadtan;
  theta.xi = 0;
  theta.f = 721.5;
  theta.k = {-0.05, 0.01, 2e-4, -1e-4};
  ASSERT_EQ(theta.Validate(), "");
  const BoardGeometry board{base.checkerboard.squares_y - 1, base.checkerboard.squares_x - 1, base.checkerboard.square_m};
  std::vector<std::vector<Eigen::Vector2d>> views;
  for (int frame = 0; frame < 8; ++frame) {
    const Rigid3d lidar_from_world = scene.trajectory.At(frame * scene.frame_period_s).Inverse();
    for (const CheckerboardTarget& t : scene.checkerboards) {
      std::vector<Eigen::Vector2d> view;
      for (int j = 0; j < t.squares_y - 1; ++j)
        for (int i = 0; i < t.squares_x - 1; ++i) {
          const auto uv = theta.ProjectLidarPoint(lidar_from_world * t.InnerCornerInWorld(i, j));
          if (uv && theta.InImage(*uv)) view.push_back(*uv);
        }
      if (view.size() == static_cast<size_t>(board.rows * board.cols)) views.push_back(view);
    }
  }
  ASSERT_GE(views.size(), 10u);
  Calibration start = theta;
  start.f = 1000;
  start.k = {0, 0, 0, 0};
  CheckerboardOptions options;
  options.estimate_distortion = true;
  const CheckerboardResult ours = CalibrateCheckerboard(board, views, start, options);
  ASSERT_TRUE(ours.converged) << ours.BriefReport();
  // Exact corners: the truth to solver precision.
  EXPECT_NEAR(ours.intrinsics.f, theta.f, 1e-6 * theta.f) << ours.BriefReport();
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(ours.intrinsics.k[i], theta.k[i], 1e-6) << i;
  EXPECT_LT(ours.rmse_px, 1e-6);
  const OpenCvCrossCheck cv = CrossCheckWithOpenCv(board, views, start, ours, true);
  ASSERT_TRUE(cv.ok) << cv.message;
  EXPECT_EQ(cv.method, "cv::calibrateCamera");
  // OpenCV's LM stops at its own tolerances: 1e-3 relative (the issue's
  // cross-check bound), far above both solvers' noise on exact corners.
  EXPECT_LT(cv.max_relative_difference, 1e-3);
  EXPECT_NEAR(cv.k[0], theta.k[0], 1e-3);
}

}  // namespace
}  // namespace calica
