// The plain OpenCV reference the checkerboard tests compare with:
// cv::omnidir::calibrate on the detections in pixels (no change of units,
// unlike CrossCheckWithOmnidir), skew and k1 k2 p1 p2 fixed at 0.
#pragma once

#include <opencv2/ccalib/omnidir.hpp>
#include <vector>

#include "validation/checkerboard.h"

namespace calica::testing_util {

struct OmnidirInPixels {
  cv::Mat K, xi, idx;  // idx: the views OpenCV's initialiser kept
  double rms = 0;
};

inline OmnidirInPixels CalibrateOmnidirInPixels(const BoardGeometry& board,
                                                const std::vector<std::vector<Eigen::Vector2d>>& views,
                                                cv::Size image_size) {
  std::vector<cv::Mat> object_points, image_points;
  const auto corners = board.CornersInBoard();
  for (const auto& v : views) {
    cv::Mat obj(1, static_cast<int>(v.size()), CV_64FC3), img(1, static_cast<int>(v.size()), CV_64FC2);
    for (size_t i = 0; i < v.size(); ++i) {
      obj.at<cv::Vec3d>(0, static_cast<int>(i)) = cv::Vec3d(corners[i].x(), corners[i].y(), corners[i].z());
      img.at<cv::Vec2d>(0, static_cast<int>(i)) = cv::Vec2d(v[i].x(), v[i].y());
    }
    object_points.push_back(obj);
    image_points.push_back(img);
  }
  OmnidirInPixels out;
  cv::Mat D;
  std::vector<cv::Mat> rvecs, tvecs;
  const int flags = cv::omnidir::CALIB_FIX_SKEW | cv::omnidir::CALIB_FIX_K1 | cv::omnidir::CALIB_FIX_K2 |
                    cv::omnidir::CALIB_FIX_P1 | cv::omnidir::CALIB_FIX_P2;
  out.rms = cv::omnidir::calibrate(object_points, image_points, image_size, out.K, out.xi, D, rvecs, tvecs, flags,
                                   cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 300, 1e-12),
                                   out.idx);
  return out;
}

}  // namespace calica::testing_util
