// Geometric refinement of theta over a window of frames of one rig
// (torch-free; Ceres). Target-free: it uses each frame's image and Lidar
// sweep only, and aligns the sweep's depth discontinuities with the image's
// edges, in the manner of Levinson and Thrun (RSS 2013), jointly for the
// focal length, xi and the extrinsics, with the solution's covariance.
//
//   Image side, per frame, pyramid level l and edge orientation bin b
//   (directional chamfer matching, as Liu et al., CVPR 2010): Canny edges of
//   the grey image after a local contrast equalisation (CLAHE), each moved
//   to its sub-pixel place and sorted by the orientation of its gradient
//   (mod 180 deg) into 4 overlapping 67.5 deg bins; per bin the Euclidean
//   distance to the nearest edge of that bin, truncated at caps_px[l],
//   sampled bicubically (ceres::BiCubicInterpolator's splines, BicubicMap)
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
//   between the two beams, its expected place half-way (in a window with
//   poses, Refine moves each across-row point to where the other frames'
//   returns put it: PlaceEdgePointsWithWindow). The far beam's
//   direction is kept: projected beside the point it gives the direction
//   across the silhouette in the image, i.e. the image gradient's expected
//   orientation, which picks the point's bin (at the start of each level).
//   Residual of an edge point: the interpolated value of its bin's map at
//   its projection, the map being the distance D normalised by its local
//   level, D * RMS(D) / RMS_local(D) (a (4 cap + 1)^2 box, the factor within
//   [1/5, 5]): a point in the cluttered middle of the image scores no better
//   than one elsewhere unless it lies on an edge. A point that does not
//   project into the image scores the map's RMS, what a point at a random
//   place scores. The points are those the start sees in the image, fixed
//   for the solve. Each of the three (normalisation, fixed set, outside
//   value) removes a way to lower the cost without aligning anything: bring
//   more of the sweep into the image (a larger xi), squeeze it into the
//   clutter (a smaller g), or push misaligned points out.
//   Global start (RefineOptions::global_start): grid scans of (g, xi), then
//   pitch/yaw and roll per (g, xi) hypothesis; local solves from the start
//   and from each hypothesis; the winner has the lowest symmetric chamfer
//   score (the solved cost plus ReverseEdgeScore, image edges to the sweep),
//   which a squeezed sweep cannot fake.
//
// Parameters: x = (omega[3], t[3], g, xi) with
//   cam_from_lidar = (Exp(omega) R_s, t),  f = g (1 + xi),
// R_s the start rotation, omega a camera-side rotation vector [rad], t [m],
// g = f / (1 + xi) the centre magnification [px]. f and xi are solved as
// (g, xi) because the edges near the image centre fix g and only those far
// from it see xi: the two are nearly independent, f and xi are not.
// cx, cy and k stay at the start's values.
//
// Covariance: sigma^2 (J^T J)^-1 at the solution, J from the residuals'
// autodiff Jacobian, the inverse taken over the diagonally normalised
// Hessian's spectrum (directions below 1e-10 of its largest eigenvalue count
// as unseen); sigma^2 the residuals' variance over the points with a
// non-zero gradient and a residual below the level's cap; all times
// covariance_inflation: neighbouring edge points share an image edge,
// so their residuals are correlated and (J^T J)^-1 alone is too optimistic
// (inflation measured against the spread of solutions over scenes: test
// Refine.CovarianceMatchesTheSpreadOverSeeds); and times frames /
// effective_frames: frames that repeat a view repeat its placement errors
// too, so a static rig's window is worth one frame (EffectiveFrames).
// A parameter group (rotation, translation, g, xi) whose marginal sigma
// exceeds its limit, or whose part of the Hessian is rank-deficient, is
// reported unobservable and held at Refine's `hold` while the rest is solved
// again: from where it stopped and, where the intrinsics were held, also
// coarse to fine from the start with the held groups at `hold` (the lower
// cost wins, so that rotation does not stay where it compensated a sliding
// xi). xi is held with g (it is the bend of the edges far from the centre
// at g's scale). Lateral translation (the camera's x) must also pass its
// limit on the vertical edges alone (the Hessian of the within-row points,
// RefineResult::sigma_trans_vertical_m): a vertical edge's image column
// moves by f / Z px per metre of t_x and its point is placed to half an
// azimuth step (0.09 deg), while a horizontal edge sees t_x only through
// its slope in the image, along which its point's place is uncertain by
// the rows' staircase (a ring crosses a receding guard rail's top once,
// then follows it up to half a row gap off, 0.2 deg on an HDL-64E). On the
// straight highway the rails' edges alone made a translation 0.1-0.26 m off
// look as sure as 0.02 m; its vertical edges give t_x sigmas of 0.04-0.07 m
// there against 0.005-0.008 m in the city (docs/refine.md). The vertical
// edges do not see t_y at all and t_z only weakly (0.014-0.05 m on scenes
// where the whole Hessian fixes it), so the test is on t_x alone.
#pragma once

#include <Eigen/Core>
#include <array>
#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "core/point_cloud_io.h"
#include "core/rigid3.h"

namespace calica {

struct RefineOptions {
  // Image side.
  double canny_low = 40.0, canny_high = 120.0;  // cv::Canny thresholds, 8-bit grey after a 3x3 Gaussian
  // Local contrast equalisation of the grey before the edges (cv::CLAHE:
  // clip limit, tiles per image side; clip 0: off). Under directional light
  // a global Canny threshold keeps the silhouettes of sunlit faces and drops
  // faint ones in the shade, unevenly between the two sides of a street, and
  // the edges left pull the rotation about the optical axis: from the truth
  // on nine rendered sequences its mean error is +0.036 deg without and
  // +0.017 deg with the equalisation; with the sun moved across the street
  // the error changed sign, under flat light it vanished (docs/refine.md,
  // "The lighting behind the roll bias").
  double clahe_clip_limit = 2.0;
  int clahe_tiles = 8;
  std::vector<double> caps_px = {20.0, 8.0, 4.0};  // distance caps, coarse to fine
  // Lidar side.
  double min_jump_m = 0.5, rel_jump = 0.05;
  double azimuth_bin_deg = 0.2, elevation_bin_deg = 0.2;
  int max_gap_bins = 2;              // along a row: look this far for the neighbouring return
  double max_row_gap_deg = 1.2;      // across rows: vertically adjacent cells at most this far apart
  int max_points_per_frame = 4000;   // edge points kept per frame (a fixed stride through them)
  // The local solve (global_start false) places each across-row edge point
  // with up to this many other frames of the window, the nearest in window
  // order, where every frame has a pose (PlaceEdgePointsWithWindow); 0:
  // midway. Its cost is linear in it (~0.9 ms per frame and other frame, 2
  // threads, HDL-64E sweeps); four halve the placement error on an analytic
  // scene. With the global start every point stays midway (refine.cc).
  int place_frames = 4;
  // Global start: grid scans of (g, xi) and (pitch, yaw) on the coarsest
  // level; local solves from the start and from the scan's best distinct
  // minima, the lowest finest-level cost kept. The label ranges' xi alone
  // moves g by up to 40 %, beyond any local basin.
  bool global_start = true;
  int global_candidates = 6;                         // local solves from the best distinct scan minima
  double scan_g_range = 0.6, scan_g_step = 0.01;     // ln g around the start's g (0.6: -45 % .. +82 %)
  double scan_xi_max = 1.5, scan_xi_step = 0.05;     // xi in [0, scan_xi_max]
  double scan_rot_deg = 3.0, scan_rot_step_deg = 0.25;  // pitch and yaw (then roll) of the camera, around the start
  double max_trans_offset_m = 0.3;   // the local solve keeps t within this of the start (per axis); rotation within scan_rot_deg
  // Local solve.
  int max_iterations = 50;           // per pyramid level
  bool solve_intrinsics = true;      // false: f and xi held at the start
  bool solve_xi = true;              // false: xi held, g solved (f = g (1 + xi_start))
  // Observability (marginal 1-sigma limits) and honesty.
  double covariance_inflation = 3.0;
  // Frames of a window that see nearly the same view share their edge
  // points' placement errors (the rows' staircase on a silhouette moves with
  // the view, not with the frame), so they count as fewer than one frame
  // each in the covariance (RefineResult::effective_frames). A frame counts
  // fully once its edge points have moved by this angle [deg] relative to
  // the Lidar's beams since the most similar earlier frame: the HDL-64E's
  // row gap (~0.4 deg), the period of the staircase.
  double view_decorrelation_deg = 0.4;
  double max_sigma_rot_deg = 0.1, max_sigma_trans_m = 0.03, max_sigma_g_rel = 0.005, max_sigma_xi = 0.05;
  bool vertical_translation_test = true;  // t_x must also pass max_sigma_trans_m on the vertical edges alone (header)
  int min_edge_points = 100;         // over the window, seen in the image at the start
  double max_alignment_ratio = 0.80; // RefineResult::alignment_ratio above this: "unaligned", nothing updated
  // Intensity stage: where the edges do not align (status "unaligned"), a
  // coordinate descent of the normalised information distance between the
  // sweep's reflectance and the image grey (IntensityNid) over ln g, pitch,
  // yaw and roll, xi and t held at `hold`'s values, from `hold` and from
  // the start's rotation and g (the latter kept only when its NID is lower
  // by min_nid_gain than the former's); accepted when it lowers the NID by
  // at least min_nid_gain below both begins and the edge cost does not rise
  // (status "intensity"; no covariance). On real KITTI frames the edge cost's
  // minimum at KITTI's calibration is sharp but < 0.25 deg wide and rugged
  // beyond, so it scores no better than random placement and the edge solve
  // is rejected; the NID's basin is wide (monotone over +-2 deg and +-100 px
  // of f on most frames). Box and gain chosen on the 11 KITTI training
  // frames (2011_09_26) from a quarter of the label ranges: +-1.5 deg /
  // +-0.3 in ln g made rotation worse (0.23 -> 0.29 deg), +-0.5 / +-0.1
  // better (0.23 -> 0.20 deg, field 22.9 -> 18.7 px); a gain of 0.004
  // accepted 6 of 33 samples instead of 20, with less effect.
  bool intensity_stage = true;
  int max_intensity_points = 30000;  // per frame
  double min_nid_gain = 0.002;
  double nid_rot_deg = 0.5, nid_g_range = 0.1;  // descent box around its begin (rotation per axis [deg]; ln g)
  int threads = 1;
  std::string Check() const;  // empty when valid
};

constexpr int kRefineOrientationBins = 4;

// A Lidar edge point and, at the same range, the direction of the far
// return beside it (Lidar frame, m). across_rows: the jump lies between two
// laser rows (a horizontal edge), else between two returns of one row (a
// vertical edge).
struct LidarEdgePoint {
  Eigen::Vector3d point, across;
  bool across_rows = false;
  double far_range_m = 0;  // range of the far return
};

// One frame's alignment data, made once and reused by every solve.
struct RefineFrame {
  int width = 0, height = 0;
  std::vector<double> caps_px;
  // [level][bin]: the normalised distance maps truncated at the level's cap,
  // stored CV_16U in steps of RefineDistanceStep(caps_px[level]) (value [px]
  // = stored * step), and the residual of a point outside the image (the
  // map's RMS over all pixels).
  std::vector<std::array<cv::Mat, kRefineOrientationBins>> distance;
  std::vector<std::array<double, kRefineOrientationBins>> outside_px;
  std::vector<LidarEdgePoint> edge_points;
  int image_edge_pixels = 0;
  std::vector<Eigen::Vector2f> image_edge_samples;  // <= 4000 Canny pixels (a fixed stride), for the reverse score
  // Intensity cue (IntensityNid): the 8-bit grey image (before the blur)
  // and the forward sweep's points with their reflectance (x, y, z [m],
  // reflectance), <= RefineOptions::max_intensity_points (a fixed stride).
  cv::Mat grey;
  std::vector<Eigen::Vector4f> intensity_points;
  // Every return of the sweep in front of the Lidar (x > 0.5 m) [m], for
  // placing the window's other frames' edge points (PlaceEdgePointsWithWindow);
  // shared by the copies Refine makes.
  std::shared_ptr<const std::vector<Eigen::Vector3f>> returns;
  // The rig's pose at the frame (poses.txt's world_from_lidar), set by the
  // caller where known; it sizes the covariance (effective_frames) and takes
  // the other frames' returns into this one (PlaceEdgePointsWithWindow).
  std::optional<Rigid3d> world_from_lidar;
};

// The storage step [px] of a level's maps: a normalised map lies in
// [0, 5 cap] (its normalising factor is <= 5), and 16 bits span that range in
// steps of 5 cap / 65535 (0.0015 px at cap 20, 0.0003 px at cap 4: far below
// the sub-pixel edges' ~0.1 px). Half the memory of float maps: a frame's 12
// maps are written once and read at random by every solve, and their first
// touch was half the preparation's time (docs/refine.md, "Speed").
double RefineDistanceStep(double cap_px);

// image: 8-bit, 1 or 3 channels (BGR). Throws ConfigError for bad options and
// std::invalid_argument for an empty or non-8-bit image.
RefineFrame MakeRefineFrame(const cv::Mat& image, const LidarCloud& cloud_in_lidar, const RefineOptions& options);

// An across-row edge point's silhouette lies somewhere in the 0.4 deg gap
// between its near and its far beam; midway is its expected place when the
// frame is all there is. The options' place_frames nearest frames of the
// window, their returns taken into the frame by the poses, sample the gap at
// other elevations:
//  - a return nearer than the middle of the jump lies on the near object,
//    and every point of an object projects inside its silhouette from any
//    viewpoint, so the nearest such return to the far beam, at s_max (the
//    gap's fraction from the near beam), bounds the silhouette S from below;
//  - far-side returns bound nothing (from another viewpoint the background
//    shows past the near object), but they are samples too: returns fall in
//    the gap at a rate lambda = their count n, and none of the near ones fell
//    in (s_max, S), so S - s_max is exponential with rate lambda, truncated
//    to 1 - s_max.
// The point moves, at its near range, to s_max plus that distribution's mean
// (s_max = 0 where no near return fell in the gap); no return in the gap
// leaves it midway. Along-row points keep their place (their gap is one
// azimuth step, 0.2 deg, and re-placing them made translation worse:
// docs/refine.md). A no-op unless every frame has a pose and its returns.
// Frames before `first_placed` only lend their returns (earlier frames of the
// rig, kept for the placement of a shorter window's points).
void PlaceEdgePointsWithWindow(std::vector<RefineFrame>* frames, const RefineOptions& options, size_t first_placed = 0);

// The edge points of a sweep alone (see the header comment).
std::vector<LidarEdgePoint> LidarEdgePoints(const LidarCloud& cloud_in_lidar, const RefineOptions& options);

// Parameter groups of the solution.
enum RefineGroup { kRefineRotation = 0, kRefineTranslation = 1, kRefineG = 2, kRefineXi = 3, kRefineGroups = 4 };
const char* RefineGroupName(int group);  // "rotation", "translation", "g", "xi"

struct RefineResult {
  Calibration theta;        // the refined theta (`hold` values in unobservable groups)
  Calibration start;        // where the local solve began (after the global start, if any)
  std::string status;       // "converged", "partial" (some group held), "intensity" (the NID stage: rotation and g),
                            // "unobservable" or "unaligned" (nothing updated)
  double nid_start = 1, nid_final = 1;  // IntensityNid at the start and at the solution (when the stage ran)
  bool observable[kRefineGroups] = {false, false, false, false};
  // 1-sigma, from the (inflated) covariance; +inf where not computable.
  double sigma_rot_deg[3] = {0, 0, 0};  // camera-side rotation vector components
  double sigma_trans_m[3] = {0, 0, 0};
  double sigma_trans_vertical_m[3] = {0, 0, 0};  // the same from the vertical edges' points alone (t_x: the observability test)
  double sigma_g_px = 0, sigma_f_px = 0, sigma_xi = 0;
  Eigen::Matrix<double, 8, 8> covariance = Eigen::Matrix<double, 8, 8>::Zero();  // x = (omega, t, g, xi)
  int edge_points = 0;      // in the image at the solution, over the window
  int frames = 0;
  // How many independent views the window holds (EffectiveFrames); the
  // covariance is the one of J^T J scaled by frames / effective_frames.
  double effective_frames = 0;
  double cost_start_px = 0; // RMS residual at the finest cap (RefineCost's), at the caller's start
  double cost_final_px = 0; // the same at the solution
  // What a point at a random place scores at the finest cap (the maps' RMS
  // over all pixels, mean over frames and bins), and cost_final / that: an
  // aligned solution lies well below 1 (0.68-0.77 on the 18 held-out city
  // and residential windows whose solution was right; 0.84-0.97 on 11 of
  // the 12 wrong ones, whose sigmas were as small, 0.02 deg; one wrong
  // highway window at 0.76); above max_alignment_ratio nothing is updated
  // ("unaligned"): the covariance cannot see a wrong basin.
  double random_px = 0;
  double alignment_ratio = 0;
  int iterations = 0;
  double ms = 0;
};

// Refines one theta shared by all frames (same image size) from `start`.
// Groups the window does not observe are not updated: they take `hold`'s
// values (the believed theta, when the start is a net's guess; nullptr: the
// start's), and so does the whole theta when nothing is observable.
// The start's image size must be the frames'. `earlier`: frames of the same
// rig before the window, in order, that take part in the placement of the
// window's across-row points (PlaceEdgePointsWithWindow, local solve only)
// and in nothing else; a one-frame window in the loop is placed as well as
// a five-frame one. Throws std::invalid_argument for no frame or mismatched
// sizes, ConfigError for bad options or a start or hold theta of a camera
// model other than USM.
RefineResult Refine(const std::vector<RefineFrame>& frames, const Calibration& start, const RefineOptions& options,
                    const Calibration* hold = nullptr, const std::vector<RefineFrame>* earlier = nullptr);

// A result the window aligned: "converged" or "partial".
bool RefineAligned(const RefineResult& r);
// Of two solves of the same frames from different starts, `b` is the better
// one: it aligned and `a` did not, or both did and b's final cost is lower.
bool AlignsBetter(const RefineResult& b, const RefineResult& a);

// Refine from a net's prediction, `believed` held where unobserved. Where
// the solve from the prediction does not converge and the two translations
// differ by more than kRefineRetryTranslationM, the prediction with the
// believed translation (the net's weakest output: docs/refine.md, "Why the
// global start misses the first windows") is refined too, and kept where it
// aligns better (AlignsBetter). ms is the two solves' sum.
constexpr double kRefineRetryTranslationM = 0.02;
RefineResult RefineFromPrediction(const std::vector<RefineFrame>& frames, const Calibration& predicted,
                                  const RefineOptions& options, const Calibration& believed,
                                  const std::vector<RefineFrame>* earlier = nullptr);

// r.covariance carried into the tangent of core/theta_tangent.h at
// `reference` (df, dxi, w, v; px, -, rad, m), the tracker's measurement
// space: J C J^T with J the first-order Jacobian of
// ThetaTangent::Between(reference, theta(x)) in x = (omega, t, g, xi) at
// r.theta. With R_d = R R_ref^T and a = R_d t_ref: dw = domega,
// dv = dt + [a]x domega, df = (1 + xi) dg + g dxi. Held parameters (zero
// rows of r.covariance) stay zero.
Eigen::Matrix<double, 8, 8> TangentCovariance(const RefineResult& r, const Calibration& reference);

// The number of independent views among `frames`, in [1, frames.size()]:
// 1 + sum over k >= 1 of min(1, a_k / view_decorrelation_deg), a_k the mean
// angle [deg] by which frame k's edge points (Lidar frame, as seen from the
// Lidar) move when seen from the rig's pose at the most similar earlier
// frame (smallest a_k over j < k). A static rig repeating one view counts
// once; a car at 8 m/s in a street, whose edge points move by ~2 deg a
// frame, counts every frame. Without a pose on every frame: frames.size()
// (each frame independent).
double EffectiveFrames(const std::vector<RefineFrame>& frames, const RefineOptions& options);

// The reverse (image-to-sweep) half of a symmetric chamfer score: RMS over
// the frames' image edge samples of their distance [px] to the nearest
// projected Lidar edge point (all of the sweep's edge points, not only those
// the start sees), truncated at cap_px. It ranks the global start's
// solutions: the one-sided cost alone can be lowered by squeezing the whole
// sweep into the middle of the image (a far too small g), which leaves the
// image edges elsewhere unexplained.
double ReverseEdgeScore(const std::vector<RefineFrame>& frames, const Calibration& theta, double cap_px);

// Root mean square of the residual (the normalised distance of each point's
// bin, see the header) over the window's edge points projected with theta,
// on level `level` of the frames' caps; points outside the image score the
// outside value. +inf without edge points.
double RefineCost(const std::vector<RefineFrame>& frames, const Calibration& theta, int level);

// Normalised information distance between the reflectance of the frames'
// intensity points and the image grey (bilinear) where theta projects them,
// NID = (H(R, G) - I(R; G)) / H(R, G) in [0, 1], over one joint histogram
// of 16 x 16 bins whose edges are the 16-quantiles of each signal (robust to
// the sensors' scales). Lower is better aligned. 1 with fewer than 100
// points in the image. At most max_points of the window's points (a fixed
// stride through all frames; <= 0: all), so a window costs what a frame does.
double IntensityNid(const std::vector<RefineFrame>& frames, const Calibration& theta, int max_points = 30000);

}  // namespace calica
