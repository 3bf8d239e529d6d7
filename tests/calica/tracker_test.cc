// The temporal tracker (calica/tracker/tracker.h) against synthetic predictions with
// a known truth: no network. A synthetic prediction is the true theta plus
// Gaussian noise of known per-axis sigma in the correction convention, and
// reports that sigma honestly (the predictor's physical sigmas). "Realistic"
// noise is the paper's single-pass level: 0.154 deg / 0.06 m mean absolute
// per-axis error, i.e. sigma = mean * sqrt(pi / 2) = 0.19 deg / 0.075 m; the
// paper gives no focal figure, so f takes a pessimistic 10 px and xi 0.03.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <vector>

#include "calica/tracker/tracker.h"
#include "core/error.h"
#include "core/random.h"
#include "core/theta_tangent.h"
#include "core/units.h"

namespace calica {
namespace {

struct Noise {
  double f_px = 10.0, xi = 0.03, rot_deg = 0.19, trans_m = 0.075;  // per axis
};

// A KITTI-like USM camera (xi > 0 keeps the noisy xi away from the xi >= 0
// clamp, whose asymmetry is not what these tests are about).
Calibration Nominal() {
  Calibration t;
  t.xi = 0.3;
  t.f = 721.5 * 1.3;
  Eigen::Matrix<double, 3, 4> m;
  m << 0, -1, 0, -0.004,  //
      0, 0, -1, -0.076,   //
      1, 0, 0, -0.272;
  t.cam_from_lidar = Rigid3d::FromMatrix(m);
  return t;
}

Correction Offset(double df, double dxi, const Eigen::Vector3d& rot_deg, const Eigen::Vector3d& t_m) {
  Correction c;
  c.df = df;
  c.dxi = dxi;
  c.delta = Rigid3d(QuaternionFromRotationVector(rot_deg * kRadPerDeg), t_m);
  return c;
}

class Synth {
 public:
  explicit Synth(uint64_t seed, Noise noise = {}) : rng_(seed, 0, 0, "tracker_test"), noise_(noise) {}

  // What a calibrated net would answer for a frame whose true theta is
  // `truth`, seen through `believed`.
  Prediction Predict(const Calibration& truth, const Calibration& believed) {
    const Eigen::Vector3d r(rng_.Normal(), rng_.Normal(), rng_.Normal());
    const Eigen::Vector3d t(rng_.Normal(), rng_.Normal(), rng_.Normal());
    const Correction n =
        Offset(noise_.f_px * rng_.Normal(), noise_.xi * rng_.Normal(), noise_.rot_deg * r, noise_.trans_m * t);
    Prediction p;
    p.believed = believed;
    p.predicted = ApplyCorrection(truth, n);
    p.correction = CorrectionBetween(believed, p.predicted);
    p.sigma_f_px = noise_.f_px;
    p.sigma_xi = noise_.xi;
    p.sigma_rot_rad = std::sqrt(3.0) * noise_.rot_deg * kRadPerDeg;  // RMS geodesic of an isotropic per-axis error
    p.sigma_trans_m = noise_.trans_m;
    p.sift_keypoints = 800;
    p.iou = 0.8;
    return p;
  }

 private:
  RandomStream rng_;
  Noise noise_;
};

double Rms(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x * x;
  return std::sqrt(s / v.size());
}

// A constant offset within the thresholds: after the filter has settled, the
// tracked error is well below the per-frame (single-pass) error. Steady-state
// theory (tracker.h): error / noise ~ sqrt(process / noise) = 0.23 (rotation),
// 0.16 (translation), 0.22 (f), 0.18 (xi) at the defaults; the bound of 0.5
// is the "at most half the single-pass" and leaves room for the
// sampling scatter of 200 correlated frames (~ +-15 % on an RMS).
TEST(Tracker, ReducesNoiseOnConstantOffset) {
  const Calibration nominal = Nominal();
  const Calibration truth = ApplyCorrection(nominal, Offset(6.0, 0.02, {0.12, -0.1, 0.05}, {0.03, -0.02, 0.01}));
  Tracker tracker(nominal);
  Synth synth(1);
  std::vector<double> single[4], tracked[4];
  for (int i = 0; i < 300; ++i) {
    const Prediction p = synth.Predict(truth, tracker.belief());
    const TrackerStep s = tracker.Update(p);
    if (i < 100) continue;  // settling (about noise / process frames, <= 40)
    const CalibrationErrors es = ComputeErrors(p.predicted, truth), et = ComputeErrors(s.belief, truth);
    single[0].push_back(es.rot_geodesic_deg), tracked[0].push_back(et.rot_geodesic_deg);
    single[1].push_back(es.trans_norm_m), tracked[1].push_back(et.trans_norm_m);
    single[2].push_back(es.f_err_px), tracked[2].push_back(et.f_err_px);
    single[3].push_back(es.xi_err), tracked[3].push_back(et.xi_err);
  }
  const char* names[4] = {"rotation", "translation", "f", "xi"};
  for (int k = 0; k < 4; ++k) {
    std::printf("%-11s single-pass RMS %.4g, tracked RMS %.4g (ratio %.2f)\n", names[k], Rms(single[k]), Rms(tracked[k]),
                Rms(tracked[k]) / Rms(single[k]));
    EXPECT_LT(Rms(tracked[k]), 0.5 * Rms(single[k])) << names[k];
  }
}

// The predictions need not come from the tracker's belief: the measurement is
// taken relative to the current belief whatever believed theta built it.
// Open loop (every prediction made from the nominal) must converge to the
// same truth. Bounds: 4.5 x the steady-state per-axis error (0.044 deg,
// 0.0122 m, 2.24 px; see above), which an isotropic 3-D Gaussian exceeds in
// radius with probability ~1.5e-4 (chi-square 3 dof > 20.25).
TEST(Tracker, UsesPredictionsFromAnotherBelief) {
  const Calibration nominal = Nominal();
  const Calibration truth = ApplyCorrection(nominal, Offset(-5.0, 0.01, {-0.1, 0.1, 0.1}, {0.02, 0.03, -0.02}));
  Tracker tracker(nominal);
  Synth synth(2);
  TrackerStep s;
  for (int i = 0; i < 200; ++i) s = tracker.Update(synth.Predict(truth, nominal));
  const CalibrationErrors e = ComputeErrors(s.belief, truth);
  EXPECT_LT(e.rot_geodesic_deg, 4.5 * 0.044);
  EXPECT_LT(e.trans_norm_m, 4.5 * 0.0122);
  EXPECT_LT(e.f_err_px, 4.5 * 2.24);
}

// A 1.5 deg shock (the drift profiles' default shock: also 20 px, 0.08 m):
// the issue asks for a rotation error back under 0.3 deg within 20 frames.
// Also: the miscalibration flag rises within 10 frames (two rejected outlier
// frames, the reset, and flag_persistence_frames = 3), never before the shock.
TEST(Tracker, RecoversFromShock) {
  const Calibration nominal = Nominal();
  const Correction shock = Offset(20.0, 0.0, Eigen::Vector3d(1, 2, -1).normalized() * 1.5, Eigen::Vector3d(0.06, 0, 0.05).normalized() * 0.08);
  const Calibration after = ApplyCorrection(nominal, shock);
  constexpr int kShock = 100;
  for (uint64_t seed : {3, 4, 5}) {
    Tracker tracker(nominal);
    Synth synth(seed);
    int first_flag = -1, resets = 0;
    for (int i = 0; i < kShock + 60; ++i) {
      const Calibration& truth = i < kShock ? nominal : after;
      const TrackerStep s = tracker.Update(synth.Predict(truth, tracker.belief()));
      resets += s.rotation.reset;
      if (s.miscalibrated && first_flag < 0) first_flag = i;
      if (i >= kShock + 20) {
        EXPECT_LT(ComputeErrors(s.belief, truth).rot_geodesic_deg, 0.3) << "seed " << seed << " frame " << i;
      }
    }
    EXPECT_GE(first_flag, kShock) << "seed " << seed;
    EXPECT_LE(first_flag, kShock + 10) << "seed " << seed;
    EXPECT_EQ(resets, 1) << "seed " << seed;
  }
}

// No drift, realistic noise: zero false alarms over 200 frames (the release
// criterion), repeated over 5 seeds, and no spurious resets (3 consecutive
// 0.1 % outliers: ~1e-9 per frame) or starvation.
TEST(Tracker, NoFalseAlarmsWithoutDrift) {
  const Calibration nominal = Nominal();
  for (uint64_t seed = 10; seed < 15; ++seed) {
    Tracker tracker(nominal);
    Synth synth(seed);
    int alarms = 0, resets = 0, starved = 0;
    double worst_rot = 0, worst_field = 0;
    for (int i = 0; i < 200; ++i) {
      const TrackerStep s = tracker.Update(synth.Predict(nominal, tracker.belief()));
      alarms += s.miscalibrated;
      resets += s.intrinsics.reset + s.rotation.reset + s.translation.reset;
      starved += s.starved;
      worst_rot = std::max(worst_rot, s.rot_from_nominal_deg);
      worst_field = std::max(worst_field, s.field_from_nominal_px);
    }
    std::printf("seed %d: worst rotation from nominal %.3f deg, worst field %.2f px\n", static_cast<int>(seed), worst_rot,
                worst_field);
    EXPECT_EQ(alarms, 0) << "seed " << seed;
    EXPECT_EQ(resets, 0) << "seed " << seed;
    EXPECT_EQ(starved, 0) << "seed " << seed;
  }
}

// A random-walk drift measured only every 5th frame (the loop's refinement
// cadence) leaves an error no estimator fed by those measurements can
// remove: the walk's steps since the last measurement. With the walk of
// `calica validate`'s residential-drift (0.025 deg, 0.002 m, 1.3 px, 0.0013
// per axis and frame; the filter's process noise matching) and near-exact
// measurements, the floor is sqrt(3 q^2 (5 - 1) / 2) = 0.061 deg RMS
// geodesic in expectation (the path's own floor scatters by ~ +-10 % over
// 200 scored frames, hence 20 % on 0.061). The tracker must reach the floor
// of its path within 15 % (its lag after a measurement and the 0.005 deg
// measurement noise add < 5 % in theory). It is not below the floor in
// expectation; on one path the measurement noise (0.009 deg geodesic,
// independent of the walk) may lower the sample RMS a little, hence 0.97.
TEST(Tracker, FollowsARandomWalkToTheCadenceFloor) {
  const Calibration nominal = Nominal();
  TrackerOptions o;
  o.process_f_px = 1.3, o.process_xi = 0.0013, o.process_rot_deg = 0.025, o.process_trans_m = 0.002;
  o.noise_floor_f_px = 0, o.noise_floor_xi = 0, o.noise_floor_rot_deg = 0, o.noise_floor_trans_m = 0;
  Noise exact;
  exact.f_px = 0.5, exact.xi = 0.0005, exact.rot_deg = 0.005, exact.trans_m = 0.0005;
  constexpr int kEvery = 5, kFrames = 250, kWarmup = 50;
  for (uint64_t seed : {21, 22, 23}) {
    Tracker tracker(nominal, o);
    Synth synth(seed, exact);
    RandomStream walk(seed, 0, 0, "random walk");
    Calibration truth = nominal, last_measured = nominal;
    std::vector<double> tracked, floor;
    for (int i = 0; i < kFrames; ++i) {
      double n[8];  // drawn in order (argument evaluation order is unspecified)
      for (double& v : n) v = walk.Normal();
      const Eigen::Vector3d r(n[0], n[1], n[2]), t(n[3], n[4], n[5]);
      truth = ApplyCorrection(truth, Offset(o.process_f_px * n[6], o.process_xi * n[7], o.process_rot_deg * r, o.process_trans_m * t));
      const bool measured = i % kEvery == 0;
      const TrackerStep s = measured ? tracker.Update(synth.Predict(truth, tracker.belief())) : tracker.Skip("between");
      if (measured) last_measured = truth;
      if (i < kWarmup) continue;
      tracked.push_back(ComputeErrors(s.belief, truth).rot_geodesic_deg);
      floor.push_back(ComputeErrors(last_measured, truth).rot_geodesic_deg);
    }
    std::printf("seed %d: tracked rotation RMS %.4f deg, cadence floor %.4f deg (ratio %.2f)\n", static_cast<int>(seed),
                Rms(tracked), Rms(floor), Rms(tracked) / Rms(floor));
    EXPECT_GE(Rms(tracked), 0.97 * Rms(floor)) << "seed " << seed;
    EXPECT_LE(Rms(tracked), 1.15 * Rms(floor)) << "seed " << seed;
    EXPECT_NEAR(Rms(floor), 0.061, 0.2 * 0.061) << "seed " << seed;
  }
}

// The intrinsics' flag is in image space (tracker.h, "Miscalibration flag"):
// a lens that settles 0.03 off in xi with f along the ridge of a held
// centre magnification (df = g dxi = -21.6 px, twice the |df| threshold of
// before) moves the pixels by < 2 px and is not a miscalibration; df =
// +20 px alone moves them by > 5 px and is. Near-noiseless measurements
// (f 2 px, xi 0.003, per frame) so that the belief sits on the truth.
TEST(Tracker, FlagsTheIntrinsicsByWhereThePixelsLand) {
  const Calibration nominal = Nominal();
  const double g = nominal.f / (1 + nominal.xi);
  const Calibration ridge = ApplyCorrection(nominal, Offset(-0.03 * g, -0.03, {0, 0, 0}, {0, 0, 0}));
  const Calibration off = ApplyCorrection(nominal, Offset(20.0, 0.0, {0, 0, 0}, {0, 0, 0}));
  const double ridge_px = ComputeErrors(ridge, nominal).field_rms_px, off_px = ComputeErrors(off, nominal).field_rms_px;
  std::printf("field against nominal: ridge %.2f px (df %.1f px), f alone %.2f px\n", ridge_px, -0.03 * g, off_px);
  ASSERT_LT(ridge_px, 2.0);
  ASSERT_GT(off_px, 6.0);
  Noise quiet;
  quiet.f_px = 2.0, quiet.xi = 0.003, quiet.rot_deg = 0.05, quiet.trans_m = 0.01;
  for (const auto& [truth, flagged] : {std::pair{ridge, false}, std::pair{off, true}}) {
    Tracker tracker(nominal);
    Synth synth(7, quiet);
    TrackerStep s;
    for (int i = 0; i < 100; ++i) s = tracker.Update(synth.Predict(truth, tracker.belief()));
    EXPECT_LT(ComputeErrors(s.belief, truth).f_err_px, 3.0);
    EXPECT_EQ(s.miscalibrated, flagged) << "field from nominal " << s.field_from_nominal_px << " px";
  }
}

// Isolated gross outliers (every 10th frame 3 deg and 0.5 m off) are
// rejected by the chi-square test and leave the belief's rotation untouched;
// the same stream with the test off is dragged past the flag threshold, so
// the test is what protects it.
TEST(Tracker, RejectsOutliers) {
  const Calibration nominal = Nominal();
  const Correction gross = Offset(0, 0, {3.0, 0, 0}, {0.5, 0, 0});
  TrackerOptions off;
  off.outlier_test = false;
  for (const bool test_on : {true, false}) {
    Tracker tracker(nominal, test_on ? TrackerOptions{} : off);
    Synth synth(20);
    double worst_rot = 0;
    int rejected = 0, good_rejected = 0;
    for (int i = 0; i < 100; ++i) {
      Prediction p = synth.Predict(nominal, tracker.belief());
      const bool bad = i % 10 == 5;
      if (bad) {
        p.predicted = ApplyCorrection(p.predicted, gross);
        p.correction = CorrectionBetween(p.believed, p.predicted);
      }
      const Eigen::Quaterniond before = tracker.belief().cam_from_lidar.rotation;
      const TrackerStep s = tracker.Update(p);
      worst_rot = std::max(worst_rot, s.rot_from_nominal_deg);
      if (test_on && bad) {
        EXPECT_TRUE(s.rotation.outlier && s.translation.outlier) << i;
        EXPECT_FALSE(s.rotation.updated || s.translation.updated || s.accepted) << i;
        EXPECT_NE(s.rejected_by.find("outlier: rotation"), std::string::npos) << s.rejected_by;
        EXPECT_TRUE(s.intrinsics.updated) << "the unaffected group still updates";
        // Only the intrinsics moved the belief: its rotation is unchanged up
        // to the re-normalisation of the quaternion product (1e-15 rad).
        EXPECT_LT(RotationAngle(before.conjugate() * s.belief.cam_from_lidar.rotation), 1e-12) << i;
        ++rejected;
      }
      if (test_on && !bad && !s.accepted) ++good_rejected;
    }
    if (test_on) {
      EXPECT_EQ(rejected, 10);
      // Honest noise fails the 0.999 test in 0.1 % of 270 group tests:
      // Poisson(0.27), P(> 3) ~ 2e-4.
      EXPECT_LE(good_rejected, 3);
      EXPECT_LT(worst_rot, 0.25);
    } else {
      EXPECT_GT(worst_rot, 0.25);
    }
  }
}

// A reset needs outliers that agree. Overconfident measurements (sigma
// 0.03 deg per axis, as a biased refinement reports) scattered 0.6-1 deg
// around the truth in alternating directions are outliers every frame, but
// no three of them agree within their noise (their spread is ~20 sigma), so
// the belief is never reset onto one of them; the same measurements all at
// one 1.5 deg step agree and reset the group at the third. A step confirmed
// by the caller (Prediction::confirmed_step) resets at the first.
TEST(Tracker, ResetsOnlyOnOutliersThatAgree) {
  const Calibration nominal = Nominal();
  const Noise tight{2.0, 0.005, 0.03, 0.01};
  const Eigen::Vector3d axes[3] = {{1, 0, 0}, {0, -1, 0}, {0, 0.6, -0.8}};
  {
    Tracker tracker(nominal);
    Synth synth(40, tight);
    int resets = 0, outliers = 0;
    for (int i = 0; i < 60; ++i) {
      Prediction p = synth.Predict(nominal, tracker.belief());
      const double deg = (i % 2 ? -1.0 : 1.0) * (0.6 + 0.2 * (i % 3));
      p.predicted = ApplyCorrection(p.predicted, Offset(0, 0, axes[i % 3] * deg, {0, 0, 0}));
      p.correction = CorrectionBetween(p.believed, p.predicted);
      const TrackerStep s = tracker.Update(p);
      resets += s.rotation.reset;
      outliers += s.rotation.outlier;
    }
    EXPECT_EQ(resets, 0);
    EXPECT_EQ(outliers, 60);
    EXPECT_LT(ComputeErrors(tracker.belief(), nominal).rot_geodesic_deg, 0.05);
  }
  const Calibration after = ApplyCorrection(nominal, Offset(0, 0, Eigen::Vector3d(1, 2, -1).normalized() * 1.5, {0, 0, 0}));
  for (const bool confirmed : {false, true}) {
    Tracker tracker(nominal);
    Synth synth(41, tight);
    int first_reset = -1;
    for (int i = 0; i < 10 && first_reset < 0; ++i) {
      Prediction p = synth.Predict(after, tracker.belief());
      p.confirmed_step = confirmed;
      if (tracker.Update(p).rotation.reset) first_reset = i;
    }
    EXPECT_EQ(first_reset, confirmed ? 0 : 2) << (confirmed ? "confirmed" : "agreeing outliers");
    EXPECT_LT(ComputeErrors(tracker.belief(), after).rot_geodesic_deg, 0.1);
  }
}

// A confirmed step (Prediction::confirmed_step: a rotation jump seen by two
// estimators) resets the mount's groups that fail their outlier test at once;
// where the measurement couples rotation and translation (a full
// covariance), a reset of rotation also resets translation (a mount steps as
// a rigid body), and uncoupled translation keeps its certainty. An
// intrinsics measurement that fails its outlier test on that frame is still
// rejected: a rotation jump is no evidence that the lens changed.
TEST(Tracker, AConfirmedStepResetsTheMountNotTheLens) {
  const Calibration nominal = Nominal();
  const Noise tight{2.0, 0.005, 0.03, 0.01};
  const Calibration after = ApplyCorrection(nominal, Offset(60.0, 0.08, Eigen::Vector3d(1, 2, -1).normalized() * 1.5, {0, 0, 0}));
  for (const bool coupled : {false, true}) {
    Tracker tracker(nominal);
    Synth synth(42, tight);
    Prediction p = synth.Predict(after, tracker.belief());
    p.confirmed_step = true;
    if (coupled) {
      const double sr = tight.rot_deg * kRadPerDeg, st = tight.trans_m;
      p.has_covariance = true;
      p.covariance.diagonal() << 4.0, 2.5e-5, sr * sr, sr * sr, sr * sr, st * st, st * st, st * st;
      p.covariance(3, 5) = p.covariance(5, 3) = -0.8 * sr * st;  // rotation about y with t_x
    }
    const TrackerStep s = tracker.Update(p);
    EXPECT_TRUE(s.rotation.reset && s.rotation.updated) << coupled;
    EXPECT_EQ(s.translation.reset, coupled);
    EXPECT_TRUE(s.translation.updated) << coupled;
    EXPECT_TRUE(s.intrinsics.outlier && !s.intrinsics.reset && !s.intrinsics.updated) << coupled;
    EXPECT_EQ(tracker.belief().f, nominal.f) << coupled;
    EXPECT_LT(ComputeErrors(tracker.belief(), after).rot_geodesic_deg, 0.1) << coupled;
  }
}

// Gates: the model's SIFT / IoU verdicts, explicit limits instead of them,
// and the per-group predicted-uncertainty gate. A gated frame leaves the
// belief exactly as it was and only adds process noise to P.
TEST(Tracker, GatesReject) {
  const Calibration nominal = Nominal();
  const Calibration truth = ApplyCorrection(nominal, Offset(0, 0, {0.1, 0, 0}, {0, 0, 0}));
  Synth synth(30);
  {
    Tracker tracker(nominal);
    Prediction p = synth.Predict(truth, nominal);
    p.passed_sift = false;
    const Eigen::Matrix<double, 8, 8> p0 = tracker.covariance();
    const TrackerStep s = tracker.Update(p);
    EXPECT_FALSE(s.accepted);
    EXPECT_EQ(s.rejected_by, "sift");
    EXPECT_FALSE(s.rotation.updated || s.translation.updated || s.intrinsics.updated);
    EXPECT_EQ(s.belief.cam_from_lidar.rotation.coeffs(), nominal.cam_from_lidar.rotation.coeffs());
    const double q = tracker.options().process_rot_deg * kRadPerDeg;
    EXPECT_NEAR(tracker.covariance()(2, 2), p0(2, 2) + q * q, 1e-18);
    p.passed_sift = true;
    p.passed_iou = false;
    EXPECT_EQ(tracker.Update(p).rejected_by, "iou");
    p.passed_iou = true;
    EXPECT_TRUE(tracker.Update(p).accepted);
  }
  {
    TrackerOptions o;
    o.sift_min_keypoints = 1000;  // above the synthetic 800, though the model's gate passed
    o.iou_min = 0.9;              // above 0.8
    Tracker tracker(nominal, o);
    EXPECT_EQ(tracker.Update(synth.Predict(truth, nominal)).rejected_by, "sift; iou");
  }
  {
    // An unsure rotation takes the translation with it (translation_needs_rotation).
    Tracker tracker(nominal);
    Prediction p = synth.Predict(truth, nominal);
    p.sigma_rot_rad = 2 * tracker.options().max_sigma_rot_deg * kRadPerDeg;
    ASSERT_LE(p.sigma_trans_m, tracker.options().max_sigma_trans_m);
    const TrackerStep s = tracker.Update(p);
    EXPECT_TRUE(s.rotation.uncertain && s.translation.uncertain);
    EXPECT_FALSE(s.rotation.updated || s.translation.updated || s.accepted);
    EXPECT_TRUE(s.intrinsics.updated);
    EXPECT_EQ(s.rejected_by, "uncertainty: rotation; uncertainty: translation");
    EXPECT_EQ(s.belief.cam_from_lidar.translation, nominal.cam_from_lidar.translation);
  }
  {
    // Each group on its own gate.
    TrackerOptions o;
    o.translation_needs_rotation = false;
    Tracker tracker(nominal, o);
    Prediction p = synth.Predict(truth, nominal);
    p.sigma_rot_rad = 2 * o.max_sigma_rot_deg * kRadPerDeg;
    const TrackerStep s = tracker.Update(p);
    EXPECT_TRUE(s.rotation.uncertain);
    EXPECT_FALSE(s.rotation.updated || s.accepted);
    EXPECT_TRUE(s.translation.updated && s.intrinsics.updated);
    EXPECT_EQ(s.rejected_by, "uncertainty: rotation");
  }
  {
    // A sure rotation leaves the translation to its own gate.
    Tracker tracker(nominal);
    Prediction p = synth.Predict(truth, nominal);
    p.sigma_trans_m = 2 * tracker.options().max_sigma_trans_m;
    const TrackerStep s = tracker.Update(p);
    EXPECT_TRUE(s.translation.uncertain);
    EXPECT_TRUE(s.rotation.updated && s.intrinsics.updated);
    EXPECT_EQ(s.rejected_by, "uncertainty: translation");
  }
}

// Too little to go on: starved_frames frames running without an update; and,
// with that count out of reach, the state sigma growing past its limit under
// the random walk alone: sqrt(initial^2 + n process^2) > starved from the
// n-th frame on, n = floor((starved^2 - initial^2) / process^2) + 1 (the
// formula, not the tracker's arithmetic; process_rot_deg = 0.011 keeps n away
// from an exact tie).
TEST(Tracker, SaysWhenStarved) {
  const Calibration nominal = Nominal();
  Synth synth(40);
  {
    Tracker tracker(nominal);
    for (int i = 0; i < 12; ++i) {
      Prediction p = synth.Predict(nominal, tracker.belief());
      p.passed_sift = false;
      const TrackerStep s = tracker.Update(p);
      EXPECT_EQ(s.frames_without_update, i + 1);
      EXPECT_EQ(s.starved, i + 1 >= tracker.options().starved_frames) << i;
    }
    const TrackerStep s = tracker.Update(synth.Predict(nominal, tracker.belief()));
    EXPECT_TRUE(s.accepted);
    EXPECT_FALSE(s.starved);
  }
  {
    TrackerOptions o;
    o.starved_frames = 100000;
    o.track_intrinsics = false;  // only the rotation and translation limits
    o.process_rot_deg = 0.011;
    Tracker tracker(nominal, o);
    const auto first = [](double limit, double initial, double process) {
      return std::floor((limit * limit - initial * initial) / (process * process)) + 1;
    };
    const double rot_n = first(o.starved_rot_deg, o.initial_rot_deg, o.process_rot_deg);   // 496
    const double trans_n = first(o.starved_trans_m, o.initial_trans_m, o.process_trans_m);  // 2401
    const int n = static_cast<int>(std::min(rot_n, trans_n));
    for (int i = 1; i <= n + 1; ++i) {
      const TrackerStep s = tracker.Skip();
      EXPECT_EQ(s.rejected_by, "no prediction");
      EXPECT_EQ(s.starved, i >= n) << i << " of " << n;
    }
  }
}

// An update that steps below xi = 0 (from a pinhole belief) is projected
// onto xi = 0 at the update's centre magnification f / (1 + xi). With a large
// prior and an almost exact measurement the update lands on the prediction
// (gain 1 - 1e-6), so the expected belief is the prediction's magnification,
// here the nominal f: a tolerance of 0.01 px. Keeping f instead would leave
// the belief 5 % (36 px) short.
TEST(Tracker, ProjectsNegativeXiAtTheCentreMagnification) {
  Calibration pinhole = Nominal();
  pinhole.xi = 0;
  pinhole.f = 721.5;
  TrackerOptions o;
  o.initial_f_px = 100;
  o.initial_xi = 1.0;
  o.noise_floor_f_px = 0;
  o.noise_floor_xi = 0;
  Tracker tracker(pinhole, o);
  Prediction p;
  p.believed = pinhole;
  p.correction = Offset(-0.05 * pinhole.f, -0.05, {0, 0, 0}, {0, 0, 0});  // f / (1 + xi) unchanged
  p.predicted = ApplyCorrection(pinhole, p.correction);
  p.sigma_f_px = 0.1;
  p.sigma_xi = 1e-4;
  p.sigma_rot_rad = 0.05 * kRadPerDeg;
  p.sigma_trans_m = 0.01;
  p.sift_keypoints = 800;
  p.iou = 0.8;
  const TrackerStep s = tracker.Update(p);
  ASSERT_TRUE(s.accepted) << s.rejected_by;
  EXPECT_EQ(tracker.belief().xi, 0.0);
  EXPECT_NEAR(tracker.belief().f, pinhole.f, 0.01);
}

// A measurement with a full covariance whose xi and t_z are correlated (the
// refinement's valley): the joint update equals the Gaussian product of
// prior and measurement in information form, (P^-1 + R^-1)^-1 (R^-1 z) with
// the prior at 0 (the tracker uses K = P S^-1 and the Joseph form: an
// independent route to the same numbers, so 1e-9 is rounding). With xi
// known to +-0.001 and xi, t_z correlated at 0.95 in the measurement, its
// t_z is pulled back along the valley: 0.04 m measured, 0.04 - 0.95 * 2 *
// 0.02 = 0.002 m expected to first order; without the covariance the
// translation takes the measured 0.04 m at its own sigma.
TEST(Tracker, JointUpdateUsesTheMeasurementsCorrelations) {
  const Calibration nominal = Nominal();
  TrackerOptions o;
  o.initial_f_px = 0.5, o.initial_xi = 0.001, o.initial_rot_deg = 0.05, o.initial_trans_m = 1.0;
  o.process_f_px = 0, o.process_xi = 0, o.process_rot_deg = 0, o.process_trans_m = 0;
  o.noise_floor_f_px = 0, o.noise_floor_xi = 0, o.noise_floor_rot_deg = 0, o.noise_floor_trans_m = 0;
  o.outlier_test = false;
  o.max_sigma_trans_m = 1.0;
  const double s_xi = 0.02, s_tz = 0.04, rho = 0.95;
  Eigen::Matrix<double, 8, 8> r = Eigen::Matrix<double, 8, 8>::Zero();
  r.diagonal() << 1.0, s_xi * s_xi, 1e-6, 1e-6, 1e-6, 1e-4, 1e-4, s_tz * s_tz;
  r(1, 7) = r(7, 1) = rho * s_xi * s_tz;
  Prediction p;
  p.believed = nominal;
  p.predicted = ApplyCorrection(nominal, Offset(0.0, 0.02, {0, 0, 0}, {0, 0, 0.04}));
  p.correction = CorrectionBetween(nominal, p.predicted);
  p.sigma_f_px = 1.0, p.sigma_xi = s_xi, p.sigma_rot_rad = std::sqrt(3e-6), p.sigma_trans_m = s_tz;
  p.sift_keypoints = 800, p.iou = 0.8;

  Tracker uncorrelated(nominal, o);
  ASSERT_TRUE(uncorrelated.Update(p).accepted);
  p.has_covariance = true;
  p.covariance = r;
  Tracker joint(nominal, o);
  ASSERT_TRUE(joint.Update(p).accepted);

  Eigen::Matrix<double, 8, 1> p0;
  p0 << 0.5, 0.001, 0.05 * kRadPerDeg, 0.05 * kRadPerDeg, 0.05 * kRadPerDeg, 1.0, 1.0, 1.0;
  const Eigen::Matrix<double, 8, 8> info = Eigen::Matrix<double, 8, 8>(p0.cwiseAbs2().cwiseInverse().asDiagonal()) + r.inverse();
  const Eigen::Matrix<double, 8, 8> posterior = info.inverse();
  const Eigen::Matrix<double, 8, 1> expected =
      posterior * r.inverse() * ThetaTangent::Between(nominal, p.predicted).ToVector();
  const Eigen::Matrix<double, 8, 1> got = ThetaTangent::Between(nominal, joint.belief()).ToVector();
  for (int i = 0; i < 8; ++i) EXPECT_NEAR(got[i], expected[i], 1e-9) << i;
  EXPECT_NEAR((joint.covariance() - posterior).cwiseAbs().maxCoeff(), 0.0, 1e-12);
  EXPECT_NEAR(got[7], 0.04 - rho * s_tz / s_xi * 0.02, 0.002);
  EXPECT_NEAR(ThetaTangent::Between(nominal, uncorrelated.belief()).ToVector()[7], 0.04, 0.002);
}

// Options::Check names the option; the constructor throws ConfigError.
TEST(Tracker, OptionsCheck) {
  EXPECT_EQ(TrackerOptions{}.Check(), "");
  struct Bad {
    void (*set)(TrackerOptions&);
    const char* name;
  };
  const Bad bad[] = {
      {[](TrackerOptions& o) { o.process_rot_deg = -0.1; }, "tracker.process_rot_deg"},
      {[](TrackerOptions& o) { o.flag_trans_m = 0; }, "tracker.flag_trans_m"},
      {[](TrackerOptions& o) { o.noise_scale = std::nan(""); }, "tracker.noise_scale"},
      {[](TrackerOptions& o) { o.flag_rot_deg = 60; }, "tracker.flag_rot_deg"},
      {[](TrackerOptions& o) { o.outlier_probability = 1.0; }, "tracker.outlier_probability"},
      {[](TrackerOptions& o) { o.outlier_reset_frames = 0; }, "tracker.outlier_reset_frames"},
      {[](TrackerOptions& o) { o.flag_persistence_frames = 0; }, "tracker.flag_persistence_frames"},
      {[](TrackerOptions& o) { o.starved_frames = 0; }, "tracker.starved_frames"},
      {[](TrackerOptions& o) { o.iou_min = 1.5; }, "tracker.iou_min"},
      {[](TrackerOptions& o) { o.initial_xi = 0; }, "tracker.initial_xi"},
  };
  for (const Bad& b : bad) {
    TrackerOptions o;
    b.set(o);
    EXPECT_EQ(o.Check().rfind(b.name, 0), 0u) << o.Check();
    try {
      Tracker t(Nominal(), o);
      ADD_FAILURE() << b.name << " accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(b.name), std::string::npos) << e.what();
    }
  }
  Calibration broken = Nominal();
  broken.f = -1;
  EXPECT_THROW(Tracker t(broken), ConfigError);
}

// Check() walks the one field list (VisitTrackerOptions): pushing any listed
// real or count out of its domain through the list makes Check() name exactly
// that option, and every name is listed once.
TEST(Tracker, OptionsFieldListDrivesCheck) {
  struct Breaker {
    int target = 0, at = 0;
    std::string name;
    std::vector<std::string> names;
    bool Hit(const char* n) {
      names.push_back(n);
      const bool hit = at++ == target;
      if (hit) name = n;
      return hit;
    }
    void Real(const char* n, double& value, TrackerOptionDomain) {
      if (Hit(n)) value = std::nan("");  // outside every domain
    }
    void Count(const char* n, int& value, int min) {
      if (Hit(n)) value = min - 1;
    }
    void Flag(const char* n, bool&) { names.push_back(n), ++at; }
  };
  Breaker count;
  TrackerOptions all;
  count.target = -1;
  VisitTrackerOptions(count, all);
  const std::set<std::string> unique(count.names.begin(), count.names.end());
  EXPECT_EQ(unique.size(), count.names.size());
  EXPECT_EQ(unique.count("flag_rot_deg"), 1u);
  int broken = 0;
  for (int k = 0; k < count.at; ++k) {
    TrackerOptions o;
    Breaker b;
    b.target = k;
    VisitTrackerOptions(b, o);
    if (b.name.empty()) continue;  // a flag: every bool is valid
    ++broken;
    EXPECT_EQ(o.Check().rfind("tracker." + b.name + ": ", 0), 0u) << b.name << ": " << o.Check();
  }
  EXPECT_GE(broken, 30);
  // The degree bound: 45 passes, just above it fails.
  TrackerOptions o;
  o.flag_rot_deg = 45;
  EXPECT_EQ(o.Check(), "");
  o.flag_rot_deg = std::nextafter(45.0, 46.0);
  EXPECT_EQ(o.Check(), "tracker.flag_rot_deg: must be <= 45 (degrees)");
}

}  // namespace
}  // namespace calica
