// Target-based baseline calibration (the paper's theta0 and eps0):
// checkerboard corners detected in images, then f, cx, cy, xi (optionally
// k1 k2 p1 p2) and every board pose estimated jointly by Ceres with the
// templated USM projection of core/camera_models.h.
//
// Board frame: corners on z = 0, corner (i, j) at (j * square, i * square, 0)
// for row i < rows, column j < cols (inner corners, as OpenCV counts them).
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/rigid3.h"

namespace calica {

struct BoardGeometry {
  int rows = 6;            // inner corners per column
  int cols = 9;            // inner corners per row
  double square_m = 0.1;   // square edge [m]
  std::vector<Eigen::Vector3d> CornersInBoard() const;  // row-major, as detected
  std::string Check() const;
};

// Every board of `board`'s pattern in one image: cv::findChessboardCorners
// on the whole image, cv::cornerSubPix, then the found board is painted over
// (grey) and the search repeats, up to `max_boards`. Each detection is
// rows * cols corners, row-major. Throws InputError for an unreadable image.
// Corner order may come out rotated by 180 deg for symmetric patterns; every
// detection gets its own pose in the calibration, so that is harmless.
std::vector<std::vector<Eigen::Vector2d>> DetectCheckerboards(const std::string& image_path, const BoardGeometry& board,
                                                              int max_boards = 8);

struct CheckerboardOptions {
  bool estimate_distortion = false;  // also k1 k2 p1 p2
  double initial_xi = 1.0;           // Mei's recommended start
  int max_iterations = 200;
  std::string Check() const;
};

struct CheckerboardResult {
  Calibration intrinsics;                // f, xi, cx, cy (k); cam_from_lidar untouched
  std::vector<Rigid3d> cam_from_board;   // one per view
  double rmse_px = 0;                    // eps0: RMSE over all corners
  int num_views = 0, num_corners = 0;
  bool converged = false;
  std::string solver_report;  // Ceres BriefReport()
  std::string BriefReport() const;
};

// Joint calibration from detections (one vector per view, each rows*cols).
// `start` provides width/height and an initial cx, cy (image centre is fine).
CheckerboardResult CalibrateCheckerboard(const BoardGeometry& board,
                                         const std::vector<std::vector<Eigen::Vector2d>>& detections,
                                         const Calibration& start, const CheckerboardOptions& options);

// RMSE of reprojecting the corners with `intrinsics` and the given poses
// (the paper's reprojection metric: eps_pred with predicted intrinsics and
// the baseline's poses).
double ReprojectionRmse(const BoardGeometry& board, const std::vector<std::vector<Eigen::Vector2d>>& detections,
                        const std::vector<Rigid3d>& cam_from_board, const Calibration& intrinsics);

// `calica checkerboard --data SEQ --out CALIB.json`: detect the boards of
// the sequence's scene.yaml in every frame, calibrate, and write the
// intrinsics as a theta JSON (cam_from_lidar: the folder's nominal) plus
// eps0, view/corner counts and per-view poses. Atomic write.
struct SequenceCheckerboardOptions {
  std::string data;  // sequence folder with scene.yaml (checkerboard scene)
  std::string out;   // CALIB.json
  int max_frames = 0;  // 0 = all frames
  CheckerboardOptions calibration;
};
CheckerboardResult RunSequenceCheckerboard(const SequenceCheckerboardOptions& options);

}  // namespace calica
