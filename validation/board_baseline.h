// The target-based baseline beside the network on a sim scene with a
// checkerboard (validation/checkerboard.h): the boards detected in every
// frame, the baseline calibrated from all of them (one pose per view), and
// the reprojection RMSEs of DESIGN.md "Reprojection error":
// eps0 = the baseline's own (single_pass.reproj_rmse_baseline_px);
// eps_pred = its detections and board poses with each frame's predicted
// intrinsics (single_pass.reproj_rmse_px), and with the tracked ones
// (tracking.reproj_rmse_px); pooled over frames as
// sqrt(sum n_i rmse_i^2 / sum n_i), n_i the frame's corners.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <optional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "scenes/description.h"
#include "validation/checkerboard.h"
#include "validation/frame_record.h"
#include "validation/gate_metrics.h"

namespace calica {

class BoardBaseline {
 public:
  // nullopt when the scene has no checkerboard.
  static std::optional<BoardBaseline> For(const SceneDescription& description);

  // The boards of the next frame (frames in order).
  void Detect(const cv::Mat& bgr);
  double detect_ms() const { return detect_ms_; }

  struct Outcome {
    ReprojectionScore reprojection;
    nlohmann::ordered_json json;      // report.json "checkerboard": views, converged, baseline, ...
    std::vector<std::string> errors;  // the scenario's errors (too few views, no convergence)
  };
  // The baseline and the RMSEs with each record's predicted and believed intrinsics.
  Outcome Finish(const std::vector<FrameRecord>& records, const Calibration& nominal) const;

 private:
  BoardGeometry board_;
  std::vector<std::vector<std::vector<Eigen::Vector2d>>> per_frame_;  // frame -> views -> corners
  double detect_ms_ = 0;
};

}  // namespace calica
