// Target-based baseline calibration (the paper's theta0 and eps0):
// checkerboard corners detected in images, then f, cx, cy, xi (USM only;
// optionally the model's distortion k) and every board pose estimated
// jointly by Ceres with the templated projection of the camera-model table
// (core/camera_models.h; the model is the start theta's).
//
// Board frame: corners on z = 0, corner (i, j) at (j * square, i * square, 0)
// for row i < rows, column j < cols (inner corners, as OpenCV counts them).
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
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
// on the whole image, cv::cornerSubPix, then each corner is refined by
// fitting a blurred X-junction model to the linearised (sRGB -> linear)
// luminance around it; the found board is painted over (grey) and the
// search repeats, up to `max_boards`. Each detection is rows * cols corners,
// row-major, pixel centre of the top-left pixel at (0, 0). Throws
// InputError for an unreadable image. Corner order may come out rotated or
// mirrored relative to the board frame; every detection gets its own pose
// in the calibration (a planar grid fits either way), so that is harmless.
std::vector<std::vector<Eigen::Vector2d>> DetectCheckerboards(const std::string& image_path, const BoardGeometry& board,
                                                              int max_boards = 8);
// The same on an image in memory (8-bit BGR, as cv::imread gives).
std::vector<std::vector<Eigen::Vector2d>> DetectCheckerboards(const cv::Mat& bgr, const BoardGeometry& board,
                                                              int max_boards = 8);

struct CheckerboardOptions {
  bool estimate_distortion = false;  // also the model's k (held at 0 otherwise)
  double initial_xi = 1.0;           // Mei's recommended start (USM only)
  int max_iterations = 200;
  std::string Check() const;
};

// The independent cross-check: OpenCV's own calibration of the same model
// (its own initialisation and Levenberg-Marquardt) on the same detections,
// skew fixed at 0:
//  - USM: cv::omnidir::calibrate, k1 k2 p1 p2 fixed at 0; the corners go in
//    as units of 4 px so that its xi = 1 initialiser keeps close boards (an
//    exact change of units, undone on the result). OpenCV fits fx and fy
//    apart; f is their mean.
//  - PINHOLE_RADTAN: cv::calibrateCamera with CALIB_FIX_ASPECT_RATIO (fx =
//    fy), k3 fixed at 0; k1 k2 p1 p2 fitted with estimate_distortion, else
//    fixed at 0.
//  - KANNALA_BRANDT: cv::fisheye::calibrate, k1..k4 fitted with
//    estimate_distortion, else fixed at 0; fx and fy apart, f their mean.
struct OpenCvCrossCheck {
  bool ok = false;          // OpenCV ran and kept >= 3 views
  std::string method;       // "cv::omnidir::calibrate", "cv::calibrateCamera", "cv::fisheye::calibrate"
  std::string message;      // why not ok, or which views were compared
  CameraModelId model = CameraModelId::kUsm;
  double f = 0, fx = 0, fy = 0, xi = 0, cx = 0, cy = 0;
  std::array<double, 4> k = {0, 0, 0, 0};  // the model's distortion as OpenCV fitted it
  double rms_px = 0;        // OpenCV's reprojection RMS (per corner, as eps0)
  int views_used = 0;       // views OpenCV's initialiser kept
  // Largest relative difference to the Ceres result on the same views over
  // f, cx, cy (and xi for USM) (|a - b| / |b|, b = OpenCV); the issue asks
  // for <= 1e-3.
  double max_relative_difference = 0;
};

// The cross-check as JSON. For USM the keys of CALIB.json's and
// report.json's "opencv_omnidir"; other models add "method", "k" and drop
// "xi". OpenCvCrossCheckKey: the key it is stored under in CALIB.json
// ("opencv_omnidir", "opencv_calibrate_camera", "opencv_fisheye").
nlohmann::ordered_json OpenCvCrossCheckJson(const OpenCvCrossCheck& check);
std::string OpenCvCrossCheckKey(CameraModelId model);
// The USM cross-check's JSON under the name validation/runner.cc uses.
inline nlohmann::ordered_json OmnidirCrossCheckJson(const OpenCvCrossCheck& check) { return OpenCvCrossCheckJson(check); }

struct CheckerboardResult {
  Calibration intrinsics;                // f, xi, cx, cy (k); cam_from_lidar untouched
  std::vector<Rigid3d> cam_from_board;   // one per view
  double rmse_px = 0;                    // eps0: RMSE over all corners
  int num_views = 0, num_corners = 0;
  bool converged = false;
  std::string solver_report;  // Ceres BriefReport()
  std::optional<OpenCvCrossCheck> opencv;  // filled by RunSequenceCheckerboard (cross_check_opencv)
  std::string BriefReport() const;
};

// Joint calibration from detections (one vector per view, each rows*cols).
// `start` provides width/height and an initial cx, cy (image centre is fine).
CheckerboardResult CalibrateCheckerboard(const BoardGeometry& board,
                                         const std::vector<std::vector<Eigen::Vector2d>>& detections,
                                         const Calibration& start, const CheckerboardOptions& options);

// Runs cv::omnidir::calibrate on `detections` (see OpenCvCrossCheck; USM)
// and compares with `ours` (CalibrateCheckerboard on the same detections,
// without distortion). `start` gives the image size.
OpenCvCrossCheck CrossCheckWithOmnidir(const BoardGeometry& board,
                                       const std::vector<std::vector<Eigen::Vector2d>>& detections,
                                       const Calibration& start, const CheckerboardResult& ours);
// The cross-check of ours.intrinsics.model (see OpenCvCrossCheck);
// `estimate_distortion` as the options `ours` was calibrated with (the USM
// check needs it false). ok = false with a message for a model without an
// OpenCV reference.
OpenCvCrossCheck CrossCheckWithOpenCv(const BoardGeometry& board,
                                      const std::vector<std::vector<Eigen::Vector2d>>& detections,
                                      const Calibration& start, const CheckerboardResult& ours,
                                      bool estimate_distortion);

// RMSE of reprojecting the corners with `intrinsics` and the given poses
// (the paper's reprojection metric: eps_pred with predicted intrinsics and
// the baseline's poses).
double ReprojectionRmse(const BoardGeometry& board, const std::vector<std::vector<Eigen::Vector2d>>& detections,
                        const std::vector<Rigid3d>& cam_from_board, const Calibration& intrinsics);

// eps_pred for a camera whose true intrinsics are `truth`, scored on corners
// that a camera with the true intrinsics recorded[v] detected in view v. The
// paper's protocol re-samples the image from the recorded lens to an injected
// truth (the same ray, another lens), so each detection d moves with it to
// pi_truth(pi_recorded^-1(d)) before the RMSE of `predicted` at the
// baseline's poses (ReprojectionRmse) is taken against it; a truth equal to
// the recorded intrinsics leaves d where it was (to round-off). Infinity
// where a corner does not project or unproject.
double ReprojectionRmseForTruth(const BoardGeometry& board, const std::vector<std::vector<Eigen::Vector2d>>& detections,
                                const std::vector<Rigid3d>& cam_from_board, const std::vector<Calibration>& recorded,
                                const Calibration& predicted, const Calibration& truth);

// `calica checkerboard --data SEQ --out CALIB.json`: detect the boards of
// the sequence's scene.yaml in every frame, calibrate, and write the
// intrinsics as a theta JSON (cam_from_lidar: the folder's nominal) plus
// eps0, view/corner counts, per-view poses and the OpenCV cross-check. The
// camera model is the sequence's (calib_usm.json).
// Atomic write.
struct SequenceCheckerboardOptions {
  std::string data;  // sequence folder with scene.yaml (checkerboard scene)
  std::string out;   // CALIB.json
  int max_frames = 0;  // 0 = all frames
  bool cross_check_opencv = true;  // also run CrossCheckWithOpenCv (result.opencv, CALIB.json OpenCvCrossCheckKey)
  // A RESULT.json of `calica calibrate` (any data of the same image size)
  // whose predicted intrinsics are scored on this recording's corners and
  // board poses: per frame with a truth, eps_pred = ReprojectionRmseForTruth
  // with the frame's predicted and true theta (and the same for its believed
  // theta, no correction, and its true theta, the floor at the baseline's
  // poses), pooled over frames as the RMS; CALIB.json "scored".
  std::string score_path;
  CheckerboardOptions calibration;
};
CheckerboardResult RunSequenceCheckerboard(const SequenceCheckerboardOptions& options);

}  // namespace calica
