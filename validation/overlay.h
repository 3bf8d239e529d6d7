// Lidar-on-camera overlay images for reports: the Lidar points projected into
// the camera image through a calibration theta (core's USM model,
// Calibration::ProjectLidarPoint), coloured by range. With the true theta of
// a frame the points sit on the structures they hit; with a wrong one
// (nominal theta0 under drift) they visibly slide off.
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/point_cloud_io.h"

namespace calica {

struct OverlayOptions {
  // Colour scale over the range |X_cam| [m]: near_m gets the top colour of
  // the colormap (red for TURBO), far_m and beyond the bottom one (blue).
  double near_m = 2.0;
  double far_m = 60.0;
  int radius_px = 1;                  // dot radius; 0 paints one pixel per point
  int colormap = cv::COLORMAP_TURBO;  // any cv::ColormapTypes value
  std::string Check() const;          // empty when valid
};

// A copy of `image_bgr` (CV_8UC3, theta.width x theta.height) with every
// point that projects into the image drawn as a filled dot at its nearest
// pixel (pixel centres at integer coordinates), far points first so that
// nearer ones stay on top. Points theta cannot project (behind the camera,
// outside the USM's valid region) are skipped. A wrong image type or size,
// or invalid options, is a bug (CALICA_CHECK).
cv::Mat DrawLidarOverlay(const cv::Mat& image_bgr, const LidarCloud& cloud_in_lidar, const Calibration& theta,
                         const OverlayOptions& options = {});

// The colour DrawLidarOverlay gives a point at range `range_m`.
cv::Vec3b OverlayColor(double range_m, const OverlayOptions& options = {});

// JPEG file bytes of a CV_8UC3 or CV_8UC1 image (cv::imencode), quality 0..100.
std::vector<unsigned char> EncodeJpeg(const cv::Mat& image, int quality = 90);

}  // namespace calica
