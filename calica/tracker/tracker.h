// The closed-loop temporal filter (torch-free).
//
// The tracker holds a believed theta_b. Per frame the caller builds the
// network input with belief(), runs Predictor::Predict and hands the
// Prediction to Update(), which
//   1. applies the depth gates (SIFT count, IoU): a failing frame is rejected
//      whole;
//   2. per parameter group (intrinsics f+xi, rotation, translation) applies
//      the predicted-uncertainty gate (the translation's also fails with the
//      rotation's: translation_needs_rotation), then an outlier test; the
//      groups that pass enter one Kalman update (a rejected group is not
//      measured; it moves only through its correlation in P with the
//      measured ones);
//   3. flags a miscalibration when the filtered correction relative to the
//      nominal (initial) theta exceeds thresholds, and says when it has too
//      little to go on ("starved").
//
// Filter (error state on the manifold, DESIGN.md's correction convention).
// The state is theta_b with covariance P over the 8-vector tangent
//   x = (df [px], dxi, w [rad, rotation vector], v [m])
// at theta_b: theta = ApplyCorrection(theta_b, {df, dxi, (Exp(w), v)}), i.e.
// cam_from_lidar = (Exp(w), v) * cam_from_lidar_b (camera side). P is the
// full 8x8: the groups become correlated through measurements that are
// (Prediction::has_covariance, the refinement's xi with t_z), so the belief
// in one group corrects another's measurement along their valley.
//   Process: random walk, P += diag(process_*^2) every frame (Update or Skip).
//   Measurement: z = the tangent of CorrectionBetween(theta_b, predicted)
//     (of the whole state), so a prediction made from another belief is
//     still used correctly. Noise R from the predicted sigmas (predictor.h) times
//     noise_scale, each floored at noise_floor_*: intrinsics a 2x2 with the
//     predicted f-xi correlation; rotation (sigma_rot_rad / sqrt 3)^2 I per
//     axis; translation sigma_trans_m^2 I. With Prediction::covariance,
//     R = D C D instead: C its correlations, D its per-axis sigmas times
//     noise_scale, each floored.
//   Outlier test, per group on its marginals: innovation y = z_g,
//     S = P_gg + R_gg, d2 = y^T S^-1 y against the
//     chi-square quantile (dof 2 or 3) of outlier_probability. A group with
//     outlier_reset_frames consecutive outliers that agree with each other
//     (the chi-square of their deviations from their weighted mean within
//     the same quantile, dof n (k - 1)) is taken to have really stepped (a
//     shock): the group's rows and columns of P are reset to diag(reset_*^2)
//     (no correlation) and the frame is used; where rotation and
//     translation are coupled (in P or R), a reset of one resets the other
//     too (a mount steps as a rigid body, and the stale certainty of one
//     would pull the other through the coupling). Outliers
//     that scatter are bad measurements (an overconfident estimator in a
//     scene it misreads): the oldest is dropped and the wait goes on. A
//     prediction with confirmed_step (prediction.h) resets a failing
//     rotation or translation group at once; the intrinsics keep their own
//     test.
//   Update: H selects the coordinates of the groups that passed,
//     K = P H^T (H P H^T + H R H^T)^-1, theta_b <- theta_b (+) K H z,
//     P <- (I - K H) P (Joseph form), and P is
//     kept at the new belief (the re-centring Jacobian is I to first order at
//     the small steps of one frame).
//
// Miscalibration flag. The filtered correction from nominal,
// CorrectionBetween(nominal, belief), is over threshold when its geodesic
// rotation > flag_rot_deg, |translation| > flag_trans_m, or the belief's
// intrinsics move the image by more than flag_field_px against nominal's
// (field RMS, core/calibration.h ImageSpaceErrors: every pixel of a grid
// unprojected with nominal's f and xi and projected with the belief's);
// `miscalibrated` when that held for flag_persistence_frames consecutive
// frames (the delay is part of the detection delay scored).
// Rotation / translation (0.25 deg, 0.10 m): the usual literature values.
// Intrinsics in image space, because f and xi trade off along the ridge of
// a held centre magnification g = f / (1 + xi), where every estimator's
// errors lie: on the simulated rig (f 1068 px, xi 0.48, 1242 x 375) df = -13
// px with dxi = -0.019 moves the pixels by 1.1 px RMS, df = 10 px alone by
// 3.6 px, dxi = 0.05 alone by 14.6 px. A threshold of 10 px on |df| flags
// the first as a miscalibration; on held-out static and highway sequences
// such pairs were its only false alarms (docs/refine.md). 5 px is what
// df = 10 px alone makes on a KITTI-like pinhole camera (f 721 px,
// 1242 x 375: 5.3 px).
//
// Too little to go on ("starved"): starved_frames consecutive frames in which
// no group was updated, or a state 1-sigma above starved_* (per axis for
// rotation and translation). Defaults = the flag thresholds: with a 1-sigma
// as large as the threshold, neither a flag nor its absence means anything.
//
// Units: options in px, -, degrees (named _deg, as in the YAML) and metres;
// the state in radians. Process noise is per frame (the drift profiles' rates
// are per sqrt(second): at 10 Hz divide by sqrt(10)).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "calica/tracker/prediction.h"
#include "core/calibration.h"

namespace calica {

struct TrackerOptions {
  // --- Depth gates. < 0: the model's gate (Prediction::passed_sift /
  // passed_iou, from the model's NetGateConfig); >= 0: this limit on
  // Prediction::sift_keypoints / iou instead.
  int sift_min_keypoints = -1;
  double iou_min = -1.0;

  // --- Predicted-uncertainty gate, per group: reject the group when the
  // predicted 1-sigma (before noise_scale and floors) exceeds. Intrinsics and
  // translation: about a third of the label ranges, a net that unsure has no
  // information. Rotation: above the largest sigma the shipped model predicts
  // on camera-friendly frames; on the six held-out city and residential
  // sequences of the model card (360 frames: zero deviation, a deviation in
  // the image, one in the believed theta) its sigma is 0.15-0.29 deg, while
  // on frames it cannot read (a painted wall filling the view, an empty
  // highway) it climbs to 0.5-1.5 deg (assets/models/MODEL_CARD.md). Chosen
  // at 0.45 for the model of 2026-12-14 (held-out 0.22-0.44 deg), kept.
  double max_sigma_f_px = 40.0;
  double max_sigma_xi = 0.15;
  double max_sigma_rot_deg = 0.45;  // RMS geodesic angle
  double max_sigma_trans_m = 0.08;  // per axis
  // Reject the translation too when the rotation fails its gate. Translation
  // is seen only through the parallax left after the rotation is accounted
  // for (a yaw of 0.2 deg and a lateral shift of 0.2 m move a point 57 m away
  // alike), so a frame on which the net cannot fix the rotation does not fix
  // the translation either, whatever sigma the translation head reports. On
  // the painted tunnel wall the translation head grows more confident as the
  // wall fills the view while the rotation head's sigma doubles.
  bool translation_needs_rotation = true;

  // --- Measurement noise: predicted sigma * noise_scale, floored. The floors
  // keep an over-confident net from freezing the filter; they lie well below
  // the paper's single-pass errors (0.19 deg, 0.075 m per axis), so an honest
  // net's sigmas pass through. noise_scale > 1 corrects a net whose sigmas
  // are too small (measured: RMS error / predicted sigma on labelled frames).
  double noise_scale = 1.0;
  double noise_floor_f_px = 2.0;
  double noise_floor_xi = 0.005;
  double noise_floor_rot_deg = 0.05;  // per axis
  double noise_floor_trans_m = 0.01;  // per axis

  // --- Random-walk process noise, 1-sigma per frame (per axis). The drift
  // profiles' default random walk at 10 Hz is 1.3 px, 0.0013, 0.025 deg,
  // 0.0019 m per frame (scenes/drift.h: 4 px, 0.004, 0.08 deg, 0.006 m per
  // sqrt(s)). The filter averages over about noise_sigma / process_sigma
  // frames and its steady-state error is about sqrt(noise_sigma *
  // process_sigma) per axis. f is set at ~40 % of the default walk (xi and
  // translation about matched), which keeps a steady calibration >= 4.5
  // sigma inside the flag thresholds at the paper's single-pass noise (0.19
  // deg, 0.075 m per axis) and f noise up to 10 px: no false alarms.
  // Rotation at ~16 % of the walk: the net's rotation errors are not white
  // but follow the scene, 0.2-0.4 deg for 30-40 frames at a stretch of
  // city-static (sigma 0.19 deg, 0.11 per axis); at 0.01 deg the filter
  // averages over ~11 frames, follows such a stretch and raised 3 false
  // alarms there; at 0.004 (~27 frames) none, tracked RMSE 0.153 deg instead
  // of 0.178, city-shock still back under 0.3 deg 3 frames after its shock
  // (the outlier reset, not the process noise, follows a shock). A suite
  // with a faster drift sets its own (default.yaml's residential-drift).
  double process_f_px = 0.5;
  double process_xi = 0.001;
  double process_rot_deg = 0.004;
  double process_trans_m = 0.002;

  // --- Initial state 1-sigma around the nominal theta. Small: the nominal is
  // trusted (a target-based calibration) and a real initial offset is caught
  // by the outlier reset below within outlier_reset_frames frames, while a
  // loose prior would let the first noisy frames push the belief towards the
  // flag thresholds.
  double initial_f_px = 2.0;
  double initial_xi = 0.01;
  double initial_rot_deg = 0.05;
  double initial_trans_m = 0.02;

  // --- Outlier test and shock recovery.
  bool outlier_test = true;            // false: every gated measurement is used (ablation)
  double outlier_probability = 0.999;  // chi-square quantile, (0, 1)
  int outlier_reset_frames = 3;        // >= 1
  double reset_f_px = 50.0;            // P after a reset (per axis)
  double reset_xi = 0.2;
  double reset_rot_deg = 1.0;
  double reset_trans_m = 0.1;

  // --- Miscalibration flag (see the header comment for the choice).
  double flag_field_px = 5.0;  // field RMS of the intrinsics against nominal's [px]
  double flag_rot_deg = 0.25;  // geodesic
  double flag_trans_m = 0.10;  // norm
  int flag_persistence_frames = 3;  // >= 1

  // --- Too little to go on.
  int starved_frames = 10;  // >= 1
  double starved_f_px = 10.0;
  double starved_xi = 0.05;
  double starved_rot_deg = 0.25;
  double starved_trans_m = 0.10;

  // false: f and xi are not filtered (belief keeps the nominal f, xi) and do
  // not count for the flag or starvation. Also off when the model does not
  // predict intrinsics (Prediction::predicts_intrinsics).
  bool track_intrinsics = true;

  // Empty when valid, else "tracker.NAME: reason" for the first bad option
  // of VisitTrackerOptions' list.
  std::string Check() const;
};

// What a real-valued option must satisfy (TrackerOptions::Check()).
// Rotations are in degrees; their upper bound of 45 catches radians-sized
// slips where the filter's small-angle view of the tangent would break anyway.
enum class TrackerOptionDomain {
  kPositive,        // finite, > 0 (sigmas, thresholds, scales)
  kNonNegative,     // finite, >= 0 (0: none; the floors and the process noise)
  kPositiveDeg,     // finite, in (0, 45]
  kNonNegativeDeg,  // finite, in [0, 45]
  kGateLimit,       // finite, <= 1; < 0: the model's gate
  kProbability,     // in (0, 1)
};
// "" when `value` lies in `domain`, else the reason ("must be > 0").
std::string TrackerOptionError(TrackerOptionDomain domain, double value);
// "" when the integer option `value` >= `min`, else the reason.
std::string TrackerCountError(int min, int value);

// The options' one field list, in declaration order, under the names of the
// suite's YAML keys and of Check()'s messages ("tracker.NAME"):
//   v.Real(name, member, TrackerOptionDomain)   a double,
//   v.Count(name, member, min)                  an int >= min,
//   v.Flag(name, member)                        a bool.
// Check() and the suite reader (validation/suite.cc) both walk it, so a new
// option is one line here. `Options` is TrackerOptions, const or not.
template <typename V, typename Options>
void VisitTrackerOptions(V& v, Options& o) {
  using D = TrackerOptionDomain;
  v.Count("sift_min_keypoints", o.sift_min_keypoints, -1);
  v.Real("iou_min", o.iou_min, D::kGateLimit);
  v.Real("max_sigma_f_px", o.max_sigma_f_px, D::kPositive);
  v.Real("max_sigma_xi", o.max_sigma_xi, D::kPositive);
  v.Real("max_sigma_rot_deg", o.max_sigma_rot_deg, D::kPositiveDeg);
  v.Real("max_sigma_trans_m", o.max_sigma_trans_m, D::kPositive);
  v.Flag("translation_needs_rotation", o.translation_needs_rotation);
  v.Real("noise_scale", o.noise_scale, D::kPositive);
  v.Real("noise_floor_f_px", o.noise_floor_f_px, D::kNonNegative);
  v.Real("noise_floor_xi", o.noise_floor_xi, D::kNonNegative);
  v.Real("noise_floor_rot_deg", o.noise_floor_rot_deg, D::kNonNegativeDeg);
  v.Real("noise_floor_trans_m", o.noise_floor_trans_m, D::kNonNegative);
  v.Real("process_f_px", o.process_f_px, D::kNonNegative);
  v.Real("process_xi", o.process_xi, D::kNonNegative);
  v.Real("process_rot_deg", o.process_rot_deg, D::kNonNegativeDeg);
  v.Real("process_trans_m", o.process_trans_m, D::kNonNegative);
  v.Real("initial_f_px", o.initial_f_px, D::kPositive);
  v.Real("initial_xi", o.initial_xi, D::kPositive);
  v.Real("initial_rot_deg", o.initial_rot_deg, D::kPositiveDeg);
  v.Real("initial_trans_m", o.initial_trans_m, D::kPositive);
  v.Flag("outlier_test", o.outlier_test);
  v.Real("outlier_probability", o.outlier_probability, D::kProbability);
  v.Count("outlier_reset_frames", o.outlier_reset_frames, 1);
  v.Real("reset_f_px", o.reset_f_px, D::kPositive);
  v.Real("reset_xi", o.reset_xi, D::kPositive);
  v.Real("reset_rot_deg", o.reset_rot_deg, D::kPositiveDeg);
  v.Real("reset_trans_m", o.reset_trans_m, D::kPositive);
  v.Real("flag_field_px", o.flag_field_px, D::kPositive);
  v.Real("flag_rot_deg", o.flag_rot_deg, D::kPositiveDeg);
  v.Real("flag_trans_m", o.flag_trans_m, D::kPositive);
  v.Count("flag_persistence_frames", o.flag_persistence_frames, 1);
  v.Count("starved_frames", o.starved_frames, 1);
  v.Real("starved_f_px", o.starved_f_px, D::kPositive);
  v.Real("starved_xi", o.starved_xi, D::kPositive);
  v.Real("starved_rot_deg", o.starved_rot_deg, D::kPositiveDeg);
  v.Real("starved_trans_m", o.starved_trans_m, D::kPositive);
  v.Flag("track_intrinsics", o.track_intrinsics);
}

// One parameter group's fate in one frame.
struct TrackerGroupStep {
  bool active = false;     // tracked and predicted by the model
  bool updated = false;    // the measurement entered the filter
  bool uncertain = false;  // rejected by the predicted-uncertainty gate
  bool outlier = false;    // failed the chi-square test
  bool reset = false;      // P reset: its outliers agreed, a confirmed step, or the coupled other extrinsic group reset
  double mahalanobis2 = 0.0;  // y^T S^-1 y (0 when not tested)
  double chi2_limit = 0.0;
};

struct TrackerStep {
  int frame = 0;              // index of this Update/Skip call, from 0
  bool accepted = false;      // gates passed and every active group updated
  std::string rejected_by;    // "" when accepted; else "; "-joined reasons:
                              // "no prediction" (Skip), "sift", "iou",
                              // "uncertainty: rotation", "outlier: translation", ...
  TrackerGroupStep intrinsics, rotation, translation;

  Calibration belief;         // filtered theta after this frame
  Correction from_nominal;    // CorrectionBetween(nominal, belief)
  double field_from_nominal_px = 0;                     // field RMS of the belief's intrinsics against nominal's [px]
  double rot_from_nominal_deg = 0;                      // geodesic
  double trans_from_nominal_m = 0;                      // norm
  // State 1-sigma after this frame (largest axis for rotation, translation).
  double sigma_f_px = 0, sigma_xi = 0, sigma_rot_deg = 0, sigma_trans_m = 0;

  bool over_threshold = false;  // this frame's filtered correction exceeds a flag threshold
  bool miscalibrated = false;   // over threshold for flag_persistence_frames frames running
  bool starved = false;         // too little to go on
  int frames_without_update = 0;
};

// One rejected measurement of a parameter group (the tracker's consistency
// test of outliers before a reset).
struct OutlierMeasurement {
  Eigen::VectorXd y;  // innovation (tangent of the group)
  Eigen::MatrixXd r;  // its measurement noise
};

class Tracker {
 public:
  // ConfigError: options.Check() fails, or the nominal theta is invalid
  // ("tracker nominal theta: ...").
  explicit Tracker(const Calibration& nominal, const TrackerOptions& options = {});

  // One frame. The prediction should have been made with belief() (closed
  // loop), but any believed theta of the same camera works (see "Measurement").
  TrackerStep Update(const Prediction& prediction);
  // A frame without a prediction: process noise only, counts as rejected.
  TrackerStep Skip(const std::string& reason = "no prediction");

  const Calibration& belief() const { return belief_; }
  const Calibration& nominal() const { return nominal_; }
  const TrackerOptions& options() const { return options_; }
  // Tangent covariance (df, dxi, w, v) at belief(), radians and metres.
  const Eigen::Matrix<double, 8, 8>& covariance() const { return p_; }
  int frames() const { return frame_; }

 private:
  void AddProcessNoise();
  bool GroupActive(int group) const;  // 0 intrinsics, 1 rotation, 2 translation
  void ResetGroup(int group);
  TrackerStep Finish(TrackerStep step, bool any_update);

  TrackerOptions options_;
  Calibration nominal_, belief_;
  Eigen::Matrix<double, 8, 8> p_;
  int frame_ = 0;
  std::vector<OutlierMeasurement> recent_outliers_[3];  // each group's outliers running (< outlier_reset_frames kept)
  int frames_without_update_ = 0;
  int over_threshold_run_ = 0;
  bool predicts_intrinsics_ = true, predicts_extrinsics_ = true;  // of the last prediction
};

}  // namespace calica
