#include "validation/board_baseline.h"

#include <cmath>

#include "core/calib_json.h"
#include "core/timing.h"

namespace calica {

namespace {

using Json = nlohmann::ordered_json;
using Views = std::vector<std::vector<std::vector<Eigen::Vector2d>>>;

// Pooled RMSE over frames: sqrt(sum n_i rmse_i^2 / sum n_i).
std::optional<double> PooledReprojection(const BoardGeometry& board, const Views& views, const std::vector<Rigid3d>& poses,
                                         const std::vector<Calibration>& intrinsics_per_frame) {
  double sum = 0;
  long n = 0;
  size_t pose = 0;
  for (size_t f = 0; f < views.size(); ++f) {
    const auto& det = views[f];
    if (det.empty()) continue;
    const std::vector<Rigid3d> frame_poses(poses.begin() + pose, poses.begin() + pose + det.size());
    pose += det.size();
    const double rmse = ReprojectionRmse(board, det, frame_poses, intrinsics_per_frame[f]);
    if (!std::isfinite(rmse)) return std::nullopt;
    const long corners = static_cast<long>(det.size() * det.front().size());
    sum += rmse * rmse * corners;
    n += corners;
  }
  if (n == 0) return std::nullopt;
  return std::sqrt(sum / n);
}

}  // namespace

std::optional<BoardBaseline> BoardBaseline::For(const SceneDescription& d) {
  if (d.kind != SceneKind::kCheckerboard) return std::nullopt;
  BoardBaseline b;
  b.board_.rows = d.checkerboard.squares_y - 1;
  b.board_.cols = d.checkerboard.squares_x - 1;
  b.board_.square_m = d.checkerboard.square_m;
  return b;
}

void BoardBaseline::Detect(const cv::Mat& bgr) {
  const auto t0 = std::chrono::steady_clock::now();
  per_frame_.push_back(DetectCheckerboards(bgr, board_));
  detect_ms_ += MsSince(t0);
}

BoardBaseline::Outcome BoardBaseline::Finish(const std::vector<FrameRecord>& records, const Calibration& nominal) const {
  Outcome out;
  // The baseline: every detection of the sequence, one pose per view.
  std::vector<std::vector<Eigen::Vector2d>> all;
  for (const auto& f : per_frame_)
    for (const auto& v : f) all.push_back(v);
  Json& cb = out.json;
  cb["views"] = static_cast<int>(all.size());
  if (all.size() < 3) {
    out.errors.push_back("checkerboard baseline: " + std::to_string(all.size()) + " board views detected, need >= 3");
    return out;
  }
  const CheckerboardResult base = CalibrateCheckerboard(board_, all, nominal, CheckerboardOptions{});
  std::vector<Calibration> predicted, believed;
  for (const FrameRecord& r : records) predicted.push_back(r.predicted()), believed.push_back(r.believed());
  ReprojectionScore& rs = out.reprojection;
  rs.baseline_ran = true;
  if (std::isfinite(base.rmse_px)) rs.baseline_px = base.rmse_px;
  rs.predicted_px = PooledReprojection(board_, per_frame_, base.cam_from_board, predicted);
  rs.tracked_px = PooledReprojection(board_, per_frame_, base.cam_from_board, believed);
  cb["converged"] = base.converged;
  cb["baseline"] = CalibrationToJson(base.intrinsics);
  const CalibrationErrors be = ComputeErrors(base.intrinsics, nominal);
  cb["baseline_f_err_px"] = be.f_err_px;
  cb["baseline_xi_err"] = be.xi_err;
  // The independent cross-check (cv::omnidir::calibrate on the same
  // detections), reported beside the Ceres baseline.
  if (base.converged) cb["opencv_omnidir"] = OmnidirCrossCheckJson(CrossCheckWithOmnidir(board_, all, nominal, base));
  if (!std::isfinite(base.rmse_px) || !base.converged) out.errors.push_back("checkerboard baseline: " + base.BriefReport());
  return out;
}

}  // namespace calica
