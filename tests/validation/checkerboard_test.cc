// Checkerboard baseline on exact synthetic corners (the ground truth is the
// theta the corners were projected with) and against cv::omnidir::calibrate.
#include "validation/checkerboard.h"

#include <gtest/gtest.h>


#include "core/random.h"
#include "tests/validation/omnidir_in_pixels.h"

namespace calica {
namespace {

Calibration TrueIntrinsics(double xi) {
  Calibration c;
  c.width = 1242;
  c.height = 375;
  c.f = 760.0;
  c.xi = xi;
  c.cx = 615.3;
  c.cy = 180.7;
  return c;
}

// Boards 1.5-4 m away, centred on directions spread over the whole field of
// view (up to 55 deg left/right, -8..+10 deg up/down) and tilted up to ~30 deg.
// f and xi are only separable from the periphery: near the image centre the
// USM is a pinhole of focal f / (1 + xi).
std::vector<Rigid3d> BoardPoses(int n, uint64_t seed) {
  RandomStream rng(seed, 0, 0, "boards");
  std::vector<Rigid3d> out;
  const Eigen::Vector3d half_board(0.4, 0.25, 0);  // centre of a 9x6 board of 0.1 m in board coords
  for (int i = 0; i < n; ++i) {
    const double az = rng.Uniform(-55, 55) * M_PI / 180, el = rng.Uniform(-8, 10) * M_PI / 180;
    const Eigen::Vector3d dir(std::sin(az) * std::cos(el), -std::sin(el), std::cos(az) * std::cos(el));
    const double dist = rng.Uniform(1.5, 4.0);
    // Board faces the camera (board z along -dir), then a random tilt.
    const Eigen::Quaterniond face = Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), dir);
    const Eigen::Quaterniond tilt = QuaternionFromRotationVector(Eigen::Vector3d(rng.Uniform(-0.5, 0.5), rng.Uniform(-0.5, 0.5), rng.Uniform(-0.3, 0.3)));
    const Eigen::Quaterniond q = face * tilt;
    out.emplace_back(q, dir * dist - q * half_board);
  }
  return out;
}

std::vector<std::vector<Eigen::Vector2d>> Project(const BoardGeometry& board, const std::vector<Rigid3d>& poses,
                                                  const Calibration& k, double noise_px, uint64_t seed) {
  RandomStream rng(seed, 0, 0, "corner_noise");
  const auto params = k.UsmParams();
  std::vector<std::vector<Eigen::Vector2d>> out;
  for (const auto& pose : poses) {
    std::vector<Eigen::Vector2d> view;
    for (const auto& c : board.CornersInBoard()) {
      const auto uv = ImgFromCam(CameraModelId::kUsm, params.data(), pose * c);
      EXPECT_TRUE(uv.has_value());
      view.push_back(*uv + noise_px * Eigen::Vector2d(rng.Normal(), rng.Normal()));
    }
    out.push_back(view);
  }
  return out;
}

class CheckerboardExact : public ::testing::TestWithParam<double> {};

TEST_P(CheckerboardExact, RecoversIntrinsicsAndPoses) {
  const BoardGeometry board{6, 9, 0.1};
  const Calibration truth = TrueIntrinsics(GetParam());
  const auto poses = BoardPoses(12, 1);
  const auto det = Project(board, poses, truth, 0.0, 0);
  Calibration start = truth;
  start.f = 500;  // deliberately off; the solver must find f and xi
  start.xi = 0;
  start.cx = 621;
  start.cy = 187.5;
  const CheckerboardResult r = CalibrateCheckerboard(board, det, start, CheckerboardOptions{});
  ASSERT_TRUE(r.converged) << r.BriefReport();
  // Noise-free corners: the optimum is the truth; what remains is solver
  // tolerance (1e-15 relative). The bounds: f 0.5 px, xi 0.005, eps0 < 0.1 px.
  EXPECT_NEAR(r.intrinsics.f, truth.f, 1e-3) << r.BriefReport();
  EXPECT_NEAR(r.intrinsics.xi, truth.xi, 1e-5);
  EXPECT_NEAR(r.intrinsics.cx, truth.cx, 1e-3);
  EXPECT_NEAR(r.intrinsics.cy, truth.cy, 1e-3);
  EXPECT_LT(r.rmse_px, 1e-4);
  for (size_t v = 0; v < poses.size(); ++v) {
    EXPECT_LT((r.cam_from_board[v].translation - poses[v].translation).norm(), 1e-5);
  }
  // eps_pred with the true intrinsics and the estimated poses is ~0, with a
  // focal length 5 px off it is clearly not.
  EXPECT_LT(ReprojectionRmse(board, det, r.cam_from_board, truth), 1e-3);
  Calibration off = truth;
  off.f += 5;
  EXPECT_GT(ReprojectionRmse(board, det, r.cam_from_board, off), 0.5);
}

INSTANTIATE_TEST_SUITE_P(Validation, CheckerboardExact, ::testing::Values(0.0, 0.5, 0.95));

// The paper protocol's eps_pred (ReprojectionRmseForTruth): corners detected
// by the recording's lens R, scored for a frame whose true lens T differs.
// The independent reference: the same board poses and the same corner noise
// seen by T directly. Moving R's detections along their rays into T gives
// T's projections plus the noise scaled by T's magnification relative to
// R's, so eps_pred on either set agrees; with T = R it is ReprojectionRmse.
TEST(Checkerboard, ReprojectionForAnotherTruthMatchesThatCamerasCorners) {
  const BoardGeometry board{6, 9, 0.1};
  const Calibration recorded = TrueIntrinsics(0.5);
  Calibration truth = recorded;  // an injected deviation: f +60 px, xi -0.2
  truth.f += 60;
  truth.xi -= 0.2;
  const auto poses = BoardPoses(20, 5);
  // 0.1 px noise, drawn from the same seed: the same noise vectors on both.
  const auto det_r = Project(board, poses, recorded, 0.1, 6);
  const auto det_t = Project(board, poses, truth, 0.1, 6);
  Calibration start = recorded;
  start.f = 600;
  start.xi = 0.2;
  const CheckerboardResult base = CalibrateCheckerboard(board, det_r, start, CheckerboardOptions{});
  ASSERT_TRUE(base.converged) << base.BriefReport();
  const std::vector<Calibration> views(det_r.size(), recorded);
  Calibration predicted = truth;
  predicted.f += 8;
  predicted.xi += 0.03;
  // T = R: unproject and project with the same lens (round-off ~1e-12 px).
  EXPECT_NEAR(ReprojectionRmseForTruth(board, det_r, base.cam_from_board, views, predicted, recorded),
              ReprojectionRmse(board, det_r, base.cam_from_board, predicted), 1e-9);
  // T != R against T's own corners at the same poses: the two corner sets
  // differ by the noise times (T's local magnification / R's - 1), at most
  // ~15 % here (f +60 px, xi -0.2, at the image edge), of 0.1 px noise; the
  // RMSE itself is several px.
  const double moved = ReprojectionRmseForTruth(board, det_r, base.cam_from_board, views, predicted, truth);
  const double direct = ReprojectionRmse(board, det_t, base.cam_from_board, predicted);
  EXPECT_GT(direct, 1.0);
  EXPECT_NEAR(moved, direct, 0.02);
  // The true lens scores far better than the one 8 px / 0.03 off. It does
  // not score eps0: the baseline's poses were fitted with its own
  // intrinsics, whose error (here ~0.6 px at R) the metric keeps.
  const double perfect = ReprojectionRmseForTruth(board, det_r, base.cam_from_board, views, truth, truth);
  EXPECT_LT(perfect, 0.2 * moved);
}

TEST(Checkerboard, NoisyCornersStayWithinBounds) {
  const BoardGeometry board{6, 9, 0.1};
  const Calibration truth = TrueIntrinsics(0.8);
  const auto poses = BoardPoses(20, 2);
  // 0.1 px corner noise, typical of cornerSubPix on sharp renders.
  const auto det = Project(board, poses, truth, 0.1, 3);
  Calibration start = truth;
  start.f = 600;
  start.xi = 0.3;
  const CheckerboardResult r = CalibrateCheckerboard(board, det, start, CheckerboardOptions{});
  ASSERT_TRUE(r.converged);
  // The bounds for renders (f 0.5 px, xi 0.005) must hold at the
  // corner noise of sub-pixel detection on this board layout.
  EXPECT_NEAR(r.intrinsics.f, truth.f, 0.5) << r.BriefReport();
  EXPECT_NEAR(r.intrinsics.xi, truth.xi, 0.005);
  // Per-corner RMSE of a 2-D error with sigma = 0.1 px per axis is
  // sqrt(2) * 0.1 = 0.141 px (minus a hair for the fitted parameters).
  EXPECT_NEAR(r.rmse_px, 0.1 * std::sqrt(2.0), 0.01);
}

// Cross-check against OpenCV's independent Mei calibration on the same corners.
TEST(Checkerboard, AgreesWithOmnidirCalibrate) {
  const BoardGeometry board{6, 9, 0.1};
  const Calibration truth = TrueIntrinsics(0.8);
  const auto poses = BoardPoses(12, 4);
  const auto det = Project(board, poses, truth, 0.0, 0);
  Calibration start = truth;
  start.f = 500;
  start.xi = 0;
  const CheckerboardResult ours = CalibrateCheckerboard(board, det, start, CheckerboardOptions{});
  ASSERT_TRUE(ours.converged);

  const testing_util::OmnidirInPixels plain =
      testing_util::CalibrateOmnidirInPixels(board, det, cv::Size(truth.width, truth.height));
  const cv::Mat& K = plain.K;
  const double rms = plain.rms;
  ASSERT_EQ(plain.idx.total(), det.size()) << "omnidir dropped views";
  const double f_cv = 0.5 * (K.at<double>(0, 0) + K.at<double>(1, 1));
  const double xi_cv = plain.xi.at<double>(0);
  // The agreement bound: 1e-3 relative.
  EXPECT_NEAR(ours.intrinsics.f / f_cv, 1.0, 1e-3) << "omnidir f=" << f_cv << " rms=" << rms;
  EXPECT_NEAR(ours.intrinsics.xi, xi_cv, 1e-3 * std::max(1.0, xi_cv));
  EXPECT_NEAR(ours.intrinsics.cx / K.at<double>(0, 2), 1.0, 1e-3);
  EXPECT_NEAR(ours.intrinsics.cy / K.at<double>(1, 2), 1.0, 1e-3);
}

// The library's cross-check on the same exact corners: OpenCV's result in
// pixels (after its change of units) is the truth, and agrees with Ceres.
TEST(Checkerboard, CrossCheckWithOmnidirRecoversTheTruth) {
  const BoardGeometry board{6, 9, 0.1};
  const Calibration truth = TrueIntrinsics(0.5);
  const auto det = Project(board, BoardPoses(12, 4), truth, 0.0, 0);
  Calibration start = truth;
  start.f = 500;
  start.xi = 0;
  const CheckerboardResult ours = CalibrateCheckerboard(board, det, start, CheckerboardOptions{});
  ASSERT_TRUE(ours.converged);
  const OpenCvCrossCheck cv = CrossCheckWithOmnidir(board, det, start, ours);
  ASSERT_TRUE(cv.ok) << cv.message;
  EXPECT_EQ(cv.views_used, 12);
  // Exact corners: both optimisers end at the truth up to their tolerances
  // (a unit left unscaled would be off by a factor 4).
  EXPECT_NEAR(cv.fx, truth.f, 1e-3 * truth.f);
  EXPECT_NEAR(cv.fy, truth.f, 1e-3 * truth.f);
  EXPECT_NEAR(cv.cx, truth.cx, 0.5);
  EXPECT_NEAR(cv.cy, truth.cy, 0.5);
  EXPECT_NEAR(cv.xi, truth.xi, 1e-3);
  EXPECT_LT(cv.rms_px, 1e-2);
  EXPECT_LT(cv.max_relative_difference, 1e-3);
}

}  // namespace
}  // namespace calica
