// The OpenCV cross-checks of the checkerboard baseline (checkerboard.h,
// OpenCvCrossCheck): per camera model, OpenCV's own calibration of it.
#include <opencv2/calib3d.hpp>
#include <opencv2/ccalib/omnidir.hpp>

#include <algorithm>
#include <cmath>

#include "core/error.h"
#include "validation/checkerboard.h"

namespace calica {

namespace {

// The board corners (CV_64FC3) and detections in units of `unit_px` pixels
// (CV_64FC2), one 1 x n Mat per view.
void OpenCvPoints(const BoardGeometry& board, const std::vector<std::vector<Eigen::Vector2d>>& detections,
                  double unit_px, std::vector<cv::Mat>* object_points, std::vector<cv::Mat>* image_points) {
  const auto corners = board.CornersInBoard();
  for (const auto& view : detections) {
    CALICA_CHECK(view.size() == corners.size());
    const int n = static_cast<int>(view.size());
    cv::Mat obj(1, n, CV_64FC3), img(1, n, CV_64FC2);
    for (int i = 0; i < n; ++i) {
      obj.at<cv::Vec3d>(0, i) = cv::Vec3d(corners[i].x(), corners[i].y(), corners[i].z());
      img.at<cv::Vec2d>(0, i) = cv::Vec2d(view[i].x(), view[i].y()) / unit_px;
    }
    object_points->push_back(obj);
    image_points->push_back(img);
  }
}

double Relative(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-12); }

// The pinhole-family cross-checks (cv::calibrateCamera, cv::fisheye):
// `calibrate(K, D)` runs OpenCV on every view and returns its RMS [px]; K,
// the first four coefficients of D and the RMS are read back, and f, cx, cy
// compared with ours, which used the same views.
template <typename Calibrate>
OpenCvCrossCheck PinholeFamilyCrossCheck(const char* method, CameraModelId model, int views,
                                         const CheckerboardResult& ours, Calibrate calibrate) {
  OpenCvCrossCheck out;
  out.method = method;
  out.model = model;
  cv::Mat K = cv::Mat::eye(3, 3, CV_64F), D;
  double rms = 0;
  try {
    rms = calibrate(K, D);
  } catch (const cv::Exception& e) {
    out.message = std::string(method) + " failed: " + e.what();
    return out;
  }
  out.fx = K.at<double>(0, 0);
  out.fy = K.at<double>(1, 1);
  out.f = 0.5 * (out.fx + out.fy);
  out.cx = K.at<double>(0, 2);
  out.cy = K.at<double>(1, 2);
  out.rms_px = rms;
  for (int i = 0; i < 4; ++i) out.k[i] = D.at<double>(i);  // k1 k2 p1 p2 / k1..k4
  out.views_used = views;
  out.max_relative_difference = std::max({Relative(ours.intrinsics.f, out.f), Relative(ours.intrinsics.cx, out.cx),
                                           Relative(ours.intrinsics.cy, out.cy)});
  out.ok = out.views_used >= 3;
  if (!out.ok) out.message = "fewer than 3 views";
  return out;
}

const cv::TermCriteria kOpenCvCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 300, 1e-12);

OpenCvCrossCheck CrossCheckWithCalibrateCamera(const BoardGeometry& board,
                                               const std::vector<std::vector<Eigen::Vector2d>>& detections,
                                               const Calibration& start, const CheckerboardResult& ours,
                                               bool estimate_distortion) {
  // cv::calibrateCamera takes float points only (6e-5 px rounding at
  // 1000 px: far below corner noise and the 1e-3 comparison).
  std::vector<cv::Mat> object_points, image_points;
  OpenCvPoints(board, detections, 1.0, &object_points, &image_points);
  for (cv::Mat& m : object_points) m.convertTo(m, CV_32FC3);
  for (cv::Mat& m : image_points) m.convertTo(m, CV_32FC2);
  // CALIB_FIX_ASPECT_RATIO keeps fx / fy of the input matrix (identity): 1;
  // k3 = D[4] stays 0.
  int flags = cv::CALIB_FIX_ASPECT_RATIO | cv::CALIB_FIX_K3;
  if (!estimate_distortion) flags |= cv::CALIB_FIX_K1 | cv::CALIB_FIX_K2 | cv::CALIB_ZERO_TANGENT_DIST;
  return PinholeFamilyCrossCheck(
      "cv::calibrateCamera", CameraModelId::kPinholeRadtan, static_cast<int>(detections.size()), ours,
      [&](cv::Mat& K, cv::Mat& D) {
        std::vector<cv::Mat> rvecs, tvecs;
        return cv::calibrateCamera(object_points, image_points, cv::Size(start.width, start.height), K, D, rvecs,
                                   tvecs, flags, kOpenCvCriteria);
      });
}

OpenCvCrossCheck CrossCheckWithFisheye(const BoardGeometry& board,
                                       const std::vector<std::vector<Eigen::Vector2d>>& detections,
                                       const Calibration& start, const CheckerboardResult& ours,
                                       bool estimate_distortion) {
  std::vector<cv::Mat> object_points, image_points;
  OpenCvPoints(board, detections, 1.0, &object_points, &image_points);
  int flags = cv::fisheye::CALIB_RECOMPUTE_EXTRINSIC | cv::fisheye::CALIB_FIX_SKEW;
  if (!estimate_distortion)
    flags |= cv::fisheye::CALIB_FIX_K1 | cv::fisheye::CALIB_FIX_K2 | cv::fisheye::CALIB_FIX_K3 | cv::fisheye::CALIB_FIX_K4;
  return PinholeFamilyCrossCheck(
      "cv::fisheye::calibrate", CameraModelId::kKannalaBrandt, static_cast<int>(detections.size()), ours,
      [&](cv::Mat& K, cv::Mat& D) {
        std::vector<cv::Mat> rvecs, tvecs;
        K.release();  // cv::fisheye initialises K itself (no CALIB_USE_INTRINSIC_GUESS)
        return cv::fisheye::calibrate(object_points, image_points, cv::Size(start.width, start.height), K, D, rvecs,
                                      tvecs, flags, kOpenCvCriteria);
      });
}

}  // namespace

OpenCvCrossCheck CrossCheckWithOmnidir(const BoardGeometry& board,
                                       const std::vector<std::vector<Eigen::Vector2d>>& detections,
                                       const Calibration& start, const CheckerboardResult& ours) {
  OpenCvCrossCheck out;
  out.method = "cv::omnidir::calibrate";
  out.model = CameraModelId::kUsm;
  // OpenCV's initialiser (Li et al. 2013) guesses xi = 1 per view and drops
  // every view whose mean reprojection error under that guess exceeds a
  // fixed 100 px. On a narrow lens with xi ~ 0.5 large, close boards exceed
  // it (measured: 15 of 24 views dropped, and the fit on the rest diverged),
  // so OpenCV gets the corners in units of kUnitPx pixels: an exact change
  // of units for this model (f, cx, cy scale by 1 / kUnitPx; xi and the
  // poses do not), undone on the result.
  constexpr double kUnitPx = 4.0;
  std::vector<cv::Mat> object_points, image_points;
  OpenCvPoints(board, detections, kUnitPx, &object_points, &image_points);
  cv::Mat K, D, xi, idx;
  std::vector<cv::Mat> rvecs, tvecs;
  const int flags = cv::omnidir::CALIB_FIX_SKEW | cv::omnidir::CALIB_FIX_K1 | cv::omnidir::CALIB_FIX_K2 |
                    cv::omnidir::CALIB_FIX_P1 | cv::omnidir::CALIB_FIX_P2;
  const cv::Size size(static_cast<int>(std::lround(start.width / kUnitPx)),
                      static_cast<int>(std::lround(start.height / kUnitPx)));
  try {
    out.rms_px = kUnitPx * cv::omnidir::calibrate(object_points, image_points, size, K, xi, D, rvecs, tvecs, flags,
                                                  kOpenCvCriteria, idx);
  } catch (const cv::Exception& e) {
    out.message = std::string("cv::omnidir::calibrate failed: ") + e.what();
    return out;
  }
  out.views_used = static_cast<int>(idx.total());
  if (K.empty() || xi.empty() || out.views_used < 3) {
    out.message = "cv::omnidir::calibrate kept " + std::to_string(out.views_used) + " views";
    return out;
  }
  out.fx = kUnitPx * K.at<double>(0, 0);
  out.fy = kUnitPx * K.at<double>(1, 1);
  out.f = 0.5 * (out.fx + out.fy);
  out.cx = kUnitPx * K.at<double>(0, 2);
  out.cy = kUnitPx * K.at<double>(1, 2);
  out.xi = xi.at<double>(0);
  // Compare on the same views: when OpenCV dropped some, calibrate ours
  // again on the ones it kept.
  CheckerboardResult same = ours;
  if (out.views_used != static_cast<int>(detections.size())) {
    std::vector<std::vector<Eigen::Vector2d>> kept;
    for (int i = 0; i < out.views_used; ++i) kept.push_back(detections[static_cast<size_t>(idx.at<int>(i))]);
    same = CalibrateCheckerboard(board, kept, start, CheckerboardOptions{});
    out.message = "cv::omnidir::calibrate kept " + std::to_string(out.views_used) + " of " +
                  std::to_string(detections.size()) + " views; compared with Ceres on those";
  }
  out.max_relative_difference = std::max({Relative(same.intrinsics.f, out.f), Relative(same.intrinsics.xi, out.xi),
                                           Relative(same.intrinsics.cx, out.cx), Relative(same.intrinsics.cy, out.cy)});
  out.ok = true;
  return out;
}

OpenCvCrossCheck CrossCheckWithOpenCv(const BoardGeometry& board,
                                      const std::vector<std::vector<Eigen::Vector2d>>& detections,
                                      const Calibration& start, const CheckerboardResult& ours,
                                      bool estimate_distortion) {
  switch (ours.intrinsics.model) {
    case CameraModelId::kUsm:
      if (estimate_distortion) {
        OpenCvCrossCheck out;
        out.method = "cv::omnidir::calibrate";
        out.message = "the cv::omnidir cross-check compares without distortion only";
        return out;
      }
      return CrossCheckWithOmnidir(board, detections, start, ours);
    case CameraModelId::kPinholeRadtan:
      return CrossCheckWithCalibrateCamera(board, detections, start, ours, estimate_distortion);
    case CameraModelId::kKannalaBrandt:
      return CrossCheckWithFisheye(board, detections, start, ours, estimate_distortion);
  }
  OpenCvCrossCheck out;
  out.model = ours.intrinsics.model;
  out.message = "no OpenCV reference for camera model " + CameraModelName(ours.intrinsics.model);
  return out;
}

std::string OpenCvCrossCheckKey(CameraModelId model) {
  switch (model) {
    case CameraModelId::kUsm: return "opencv_omnidir";
    case CameraModelId::kPinholeRadtan: return "opencv_calibrate_camera";
    case CameraModelId::kKannalaBrandt: return "opencv_fisheye";
  }
  return "opencv";
}

nlohmann::ordered_json OpenCvCrossCheckJson(const OpenCvCrossCheck& cv) {
  const bool usm = cv.model == CameraModelId::kUsm;
  nlohmann::ordered_json o;
  o["ok"] = cv.ok;
  if (!usm) o["method"] = cv.method;
  o["f"] = cv.f;
  o["fx"] = cv.fx;
  o["fy"] = cv.fy;
  if (usm) o["xi"] = cv.xi;
  o["cx"] = cv.cx;
  o["cy"] = cv.cy;
  if (!usm) o["k"] = {cv.k[0], cv.k[1], cv.k[2], cv.k[3]};
  o["rms_px"] = cv.rms_px;
  o["views"] = cv.views_used;
  o["max_relative_difference"] = cv.max_relative_difference;
  if (!cv.message.empty()) o["message"] = cv.message;
  return o;
}

}  // namespace calica
