#include "validation/overlay.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>

#include "core/error.h"

namespace calica {

std::string OverlayOptions::Check() const {
  if (!std::isfinite(near_m) || !std::isfinite(far_m) || !(near_m >= 0) || !(far_m > near_m))
    return "overlay range scale needs 0 <= near_m < far_m";
  if (radius_px < 0 || radius_px > 50) return "overlay radius_px must be in [0, 50]";
  if (colormap < 0 || colormap > cv::COLORMAP_DEEPGREEN) return "overlay colormap is not a cv::ColormapTypes value";
  return "";
}

namespace {

// The colormap as a 256-entry table, computed once per call by OpenCV itself.
cv::Mat ColormapTable(int colormap) {
  cv::Mat ramp(256, 1, CV_8UC1);
  for (int i = 0; i < 256; ++i) ramp.at<unsigned char>(i) = static_cast<unsigned char>(i);
  cv::Mat table;
  cv::applyColorMap(ramp, table, colormap);
  return table;
}

int ColormapIndex(double range_m, const OverlayOptions& o) {
  const double s = std::clamp((range_m - o.near_m) / (o.far_m - o.near_m), 0.0, 1.0);
  return static_cast<int>(std::lround(255.0 * (1.0 - s)));
}

struct Dot {
  cv::Point pixel;
  double range_m;
};

}  // namespace

cv::Vec3b OverlayColor(double range_m, const OverlayOptions& options) {
  CALICA_CHECK(options.Check().empty());
  return ColormapTable(options.colormap).at<cv::Vec3b>(ColormapIndex(range_m, options));
}

cv::Mat DrawLidarOverlay(const cv::Mat& image_bgr, const LidarCloud& cloud_in_lidar, const Calibration& theta,
                         const OverlayOptions& options) {
  CALICA_CHECK(options.Check().empty());
  CALICA_CHECK(image_bgr.type() == CV_8UC3 && image_bgr.cols == theta.width && image_bgr.rows == theta.height);
  std::vector<Dot> dots;
  dots.reserve(cloud_in_lidar.size());
  for (const LidarPoint& p : cloud_in_lidar) {
    const Eigen::Vector3d point = p.position();
    const auto uv = theta.ProjectLidarPoint(point);
    if (!uv || !theta.InImage(*uv)) continue;
    const double range_m = (theta.cam_from_lidar * point).norm();
    // Nearest pixel centre; floor(u + 0.5) keeps u = -0.5 (InImage's edge) on pixel 0.
    dots.push_back({cv::Point(static_cast<int>(std::floor(uv->x() + 0.5)), static_cast<int>(std::floor(uv->y() + 0.5))), range_m});
  }
  // Painter's order: far first, so the nearest point at a pixel is the one seen.
  std::stable_sort(dots.begin(), dots.end(), [](const Dot& a, const Dot& b) { return a.range_m > b.range_m; });

  const cv::Mat table = ColormapTable(options.colormap);
  cv::Mat out = image_bgr.clone();
  for (const Dot& d : dots) {
    const cv::Vec3b color = table.at<cv::Vec3b>(ColormapIndex(d.range_m, options));
    if (options.radius_px == 0)
      out.at<cv::Vec3b>(d.pixel) = color;
    else
      cv::circle(out, d.pixel, options.radius_px, cv::Scalar(color[0], color[1], color[2]), cv::FILLED, cv::LINE_8);
  }
  return out;
}

std::vector<unsigned char> EncodeJpeg(const cv::Mat& image, int quality) {
  CALICA_CHECK(!image.empty() && (image.type() == CV_8UC3 || image.type() == CV_8UC1));
  CALICA_CHECK(quality >= 0 && quality <= 100);
  std::vector<unsigned char> bytes;
  CALICA_CHECK(cv::imencode(".jpg", image, bytes, {cv::IMWRITE_JPEG_QUALITY, quality}));
  return bytes;
}

}  // namespace calica
