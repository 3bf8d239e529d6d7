// Edge alignment between a camera image and a Lidar scan (torch-free): a
// classical, target-free measure of how well a theta maps the scan's depth
// discontinuities onto the image's edges, in the manner of Levinson and
// Thrun's online calibration (RSS 2013), here with a distance transform.
//
// It is an independent check on the net's intrinsics. The net resolves the
// centre magnification g = f / (1 + xi) to about 2 % and xi to about 0.07
// (assets/models/MODEL_CARD.md, "Where the f error comes from"). Summed over
// 20 held-out frames the edges pin g within 1.2 % but xi only to 0.00-0.08,
// no better than the net (MODEL_CARD.md, "Edge alignment").
//
//   Image side: Canny edges of the grey image (after a 3x3 Gaussian), the
//   Euclidean distance of every pixel to the nearest edge pixel
//   (cv::distanceTransform, exact), truncated at truncate_px.
//   Lidar side: the near points of depth discontinuities along each laser's
//   sweep. Points are binned on a (azimuth, elevation) grid, the nearest
//   return kept per cell; a point is an edge point when a neighbouring
//   azimuth cell of its row (within max_gap_bins) holds a return farther by
//   more than max(min_jump_m, rel_jump * range). The binning makes it
//   independent of the file's point order (KITTI stores rings, calica sim
//   columns).
//   Cost of theta: the mean over the edge points of the distance map at the
//   point's projection (nearest pixel), truncate_px where a point does not
//   project into the image (behind the camera, outside it). A constant share
//   of the points (those behind the camera) adds the same amount at every
//   theta near the believed one, which moves no minimum.
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/point_cloud_io.h"

namespace calica {

struct EdgeAlignmentOptions {
  double canny_low = 40.0;   // cv::Canny thresholds on the 8-bit grey image
  double canny_high = 120.0;
  double truncate_px = 20.0;     // distance map cap (px)
  double min_jump_m = 0.5;       // depth discontinuity: > max(min_jump_m, rel_jump * range)
  double rel_jump = 0.05;
  double azimuth_bin_deg = 0.2;  // about one HDL-64E column (0.17 deg)
  double elevation_bin_deg = 0.2;
  int max_gap_bins = 2;          // look this far for the neighbouring return
  std::string Check() const;     // empty when valid
};

struct EdgeFrame {
  cv::Mat distance;  // CV_32F, image size, distance to the nearest image edge, <= truncate_px
  std::vector<Eigen::Vector3d> edge_points_in_lidar;
  double truncate_px = 20.0;
};

// image: 8-bit, 1 or 3 channels (BGR). InputError-free: throws ConfigError
// for bad options and std::invalid_argument for an empty image.
EdgeFrame MakeEdgeFrame(const cv::Mat& image, const LidarCloud& cloud_in_lidar, const EdgeAlignmentOptions& options);

// Mean truncated distance [px] of the frame's edge points projected with
// theta (the image size of theta must be the distance map's). +inf when the
// frame has no edge point.
double EdgeAlignmentCost(const EdgeFrame& frame, const Calibration& theta);

// Grid search of the summed cost over the centre magnification and xi around
// `centre` (extrinsics and cx, cy, k of centre held): g = g_c (1 + a), a in
// [-g_range, g_range] by g_step, and xi = xi_c + b, b in [-xi_range, xi_range]
// by xi_step, points with xi < 0 skipped. The grid keeps g, not f, on its
// axes because the cost's valley runs along xi at fixed g (the edges near the
// image centre pin g; only those at the sides see xi).
struct IntrinsicsScanOptions {
  double g_range = 0.06, g_step = 0.005;
  double xi_range = 0.2, xi_step = 0.01;
  std::string Check() const;
};
struct IntrinsicsScan {
  double f = 0, xi = 0;   // the grid minimum
  double cost = 0;        // summed over the frames there
  double cost_at_centre = 0;
};
// One theta per frame: each frame is evaluated with its own extrinsics and
// the scanned intrinsics (thetas[i] supplies frame i's cam_from_lidar).
IntrinsicsScan ScanIntrinsics(const std::vector<EdgeFrame>& frames, const std::vector<Calibration>& thetas,
                              double centre_f, double centre_xi, const IntrinsicsScanOptions& options);

}  // namespace calica
