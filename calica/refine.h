// Geometric refinement of theta over a window of frames of one rig
// (torch-free; Ceres). Target-free: it uses each frame's image and Lidar
// sweep only, and aligns the sweep's depth discontinuities with the image's
// edges, in the manner of Levinson and Thrun (RSS 2013), jointly for the
// focal length, xi and the extrinsics, with the solution's covariance.
//
//   Image side, per frame, pyramid level l and edge orientation bin b
//   (directional chamfer matching, as Liu et al., CVPR 2010): Canny edges of
//   the grey image, each moved to its sub-pixel place and sorted by the
//   orientation of its gradient (mod 180 deg) into 4 overlapping 67.5 deg
//   bins; per bin the Euclidean distance to the nearest edge of that bin,
//   truncated at caps_px[l], sampled bicubically (ceres::BiCubicInterpolator)
//   so that the cost is smooth in theta. Coarse caps give a wide basin, the
//   last cap the precision (a texture edge more than cap px from a projected
//   point exerts no pull). Orientation matters: without it a theta that
//   squeezes the sweep into the cluttered middle of the image (a large xi)
//   scores better than the truth (measured on city, cap 20 px: RMS 6.2 px at
//   xi 1.4 off against 7.6 px at the truth).
//   Lidar side: points at depth discontinuities of the sweep, binned on an
//   (azimuth, elevation) grid so that the point order does not matter:
//    - along a laser row: the nearest return of a cell whose neighbouring
//      azimuth cell holds a return farther by > max(min_jump_m, rel_jump r);
//    - across rows (horizontal edges: the top of a car, a wall's sill): the
//      same jump between vertically adjacent cells of a column, kept only
//      when the far return leaves the line through the near return and the
//      next one beyond it on the near side by more than the jump (ground and
//      wall rings continue that line; an occluded background does not).
//   Each edge point sits at the near return's range, in the direction midway
//   between the near and the far return: the silhouette lies somewhere
//   between the two beams, its expected place half-way. The far beam's
//   direction is kept: projected beside the point it gives the direction
//   across the silhouette in the image, i.e. the image gradient's expected
//   orientation, which picks the point's bin (at the start of each level).
//   Residual of an edge point: the interpolated distance of its bin at its
//   projection.
//   A point that does not project into the image gets the RMS of the
//   distance map over all pixels (zero gradient): what a point at a random
//   place in the image scores. With the cap instead, a theta that widens the
//   field of view (a larger xi or a smaller f) is rewarded for every
//   cluttered pixel it brings points onto, and the coarse cost's minimum
//   moves far off the truth (measured on city: xi 1.4 off).
//
// Parameters: x = (omega[3], t[3], g, xi) with
//   cam_from_lidar = (Exp(omega) R_s, t),  f = g (1 + xi),
// R_s the start rotation, omega a camera-side rotation vector [rad], t [m],
// g = f / (1 + xi) the centre magnification [px]. f and xi are solved as
// (g, xi) because the edges near the image centre fix g and only those far
// from it see xi: the two are nearly independent, f and xi are not.
// cx, cy and k stay at the start's values.
//
// Covariance: sigma^2 (J^T J)^-1 at the solution (ceres::Covariance), sigma^2
// the residuals' variance over the points that see an edge (distance < cap),
// times covariance_inflation: neighbouring edge points share an image edge,
// so their residuals are correlated and (J^T J)^-1 alone is too optimistic
// (inflation measured against the spread of solutions over scenes: test
// Refine.CovarianceMatchesTheSpreadOverSeeds).
// A parameter group (rotation, translation, g, xi) whose marginal sigma
// exceeds its limit, or whose part of the Hessian is rank-deficient, is
// reported unobservable and held at the start while the rest is solved again.
#pragma once

#include <Eigen/Core>
#include <array>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/point_cloud_io.h"

namespace calica {

struct RefineOptions {
  // Image side.
  double canny_low = 40.0, canny_high = 120.0;  // cv::Canny thresholds, 8-bit grey after a 3x3 Gaussian
  std::vector<double> caps_px = {20.0, 8.0, 4.0};  // distance caps, coarse to fine
  // Lidar side.
  double min_jump_m = 0.5, rel_jump = 0.05;
  double azimuth_bin_deg = 0.2, elevation_bin_deg = 0.2;
  int max_gap_bins = 2;              // along a row: look this far for the neighbouring return
  double max_row_gap_deg = 1.2;      // across rows: vertically adjacent cells at most this far apart
  int max_points_per_frame = 4000;   // edge points kept per frame (a fixed stride through them)
  // Global start: grid scans before the local solve. Off by default: on the
  // held-out synthetic sequences it ends farther from the truth than the
  // local solve alone (docs/refine.md), the one-sided edge cost's coarse
  // level preferring wrong wide-angle lenses.
  bool global_start = false;
  double scan_g_range = 0.15, scan_g_step = 0.01;    // relative, around the start's g
  double scan_xi_max = 1.5, scan_xi_step = 0.05;     // xi in [0, scan_xi_max]
  double scan_rot_deg = 3.0, scan_rot_step_deg = 0.25;  // pitch and yaw of the camera, around the start
  // Local solve.
  int max_iterations = 50;           // per pyramid level
  bool solve_intrinsics = true;      // false: f and xi held at the start
  bool solve_xi = true;              // false: xi held, g solved (f = g (1 + xi_start))
  // Observability (marginal 1-sigma limits) and honesty.
  double covariance_inflation = 3.0;
  double max_sigma_rot_deg = 0.1, max_sigma_trans_m = 0.03, max_sigma_g_rel = 0.005, max_sigma_xi = 0.03;
  int min_edge_points = 100;         // over the window, seen in the image at the start
  int threads = 1;
  std::string Check() const;  // empty when valid
};

constexpr int kRefineOrientationBins = 4;

// A Lidar edge point and, at the same range, the direction of the far
// return beside it (Lidar frame, m).
struct LidarEdgePoint {
  Eigen::Vector3d point, across;
};

// One frame's alignment data, made once and reused by every solve.
struct RefineFrame {
  int width = 0, height = 0;
  std::vector<double> caps_px;
  // [level][bin]: CV_32F distance maps truncated at the level's cap, and the
  // residual of a point outside the image (the map's RMS over all pixels).
  std::vector<std::array<cv::Mat, kRefineOrientationBins>> distance;
  std::vector<std::array<double, kRefineOrientationBins>> outside_px;
  std::vector<LidarEdgePoint> edge_points;
  int image_edge_pixels = 0;
};

// image: 8-bit, 1 or 3 channels (BGR). Throws ConfigError for bad options and
// std::invalid_argument for an empty or non-8-bit image.
RefineFrame MakeRefineFrame(const cv::Mat& image, const LidarCloud& cloud_in_lidar, const RefineOptions& options);

// The edge points of a sweep alone (see the header comment).
std::vector<LidarEdgePoint> LidarEdgePoints(const LidarCloud& cloud_in_lidar, const RefineOptions& options);

// Parameter groups of the solution.
enum RefineGroup { kRefineRotation = 0, kRefineTranslation = 1, kRefineG = 2, kRefineXi = 3, kRefineGroups = 4 };
const char* RefineGroupName(int group);  // "rotation", "translation", "g", "xi"

struct RefineResult {
  Calibration theta;        // the refined theta (`hold` values in unobservable groups)
  Calibration start;        // where the local solve began (after the global start, if any)
  std::string status;       // "converged", "partial" (some group held), "unobservable" (nothing updated)
  bool observable[kRefineGroups] = {false, false, false, false};
  // 1-sigma, from the (inflated) covariance; +inf where not computable.
  double sigma_rot_deg[3] = {0, 0, 0};  // camera-side rotation vector components
  double sigma_trans_m[3] = {0, 0, 0};
  double sigma_g_px = 0, sigma_f_px = 0, sigma_xi = 0;
  Eigen::Matrix<double, 8, 8> covariance = Eigen::Matrix<double, 8, 8>::Zero();  // x = (omega, t, g, xi)
  int edge_points = 0;      // in the image at the solution, over the window
  int frames = 0;
  double cost_start_px = 0; // RMS distance [px] at the finest cap, at the caller's start
  double cost_final_px = 0; // the same at the solution
  int iterations = 0;
  double ms = 0;
};

// Refines one theta shared by all frames (same image size) from `start`.
// Groups the window does not observe are not updated: they take `hold`'s
// values (the believed theta, when the start is a net's guess; nullptr: the
// start's), and so does the whole theta when nothing is observable.
// The start's image size must be the frames'. Throws std::invalid_argument
// for no frame or mismatched sizes, ConfigError for bad options.
RefineResult Refine(const std::vector<RefineFrame>& frames, const Calibration& start, const RefineOptions& options,
                    const Calibration* hold = nullptr);

// Root mean square of the truncated distance [px] over the window's edge
// points projected with theta (level `level` of the frames' caps); points
// outside the image count as the cap. +inf without edge points.
double RefineCost(const std::vector<RefineFrame>& frames, const Calibration& theta, int level);

}  // namespace calica
