// Scoring of a tracked sequence on hand-made records whose errors are known
// by construction (pure rotations about one axis, so geodesic errors are the
// angles written down), checked against counts and sums done by hand.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <string>
#include <vector>

#include "core/calib_json.h"
#include "core/units.h"
#include "validation/frame_record.h"
#include "validation/scoring.h"

namespace calica {
namespace {


// theta0 with cam_from_lidar rotated by `deg` about the camera z axis.
Calibration Rotated(const Calibration& nominal, double deg) {
  Correction c;
  c.delta = Rigid3d(QuaternionFromRotationVector(Eigen::Vector3d(0, 0, deg * kRadPerDeg)), Eigen::Vector3d::Zero());
  return ApplyCorrection(nominal, c);
}

// A sequence whose truth steps to `shock_deg` at frame `shock` and whose
// belief error follows `belief_err[i]` (degrees, same axis), prediction error
// `pred_err` on every frame.
std::vector<FrameRecord> Sequence(const std::vector<double>& truth_deg, const std::vector<double>& belief_err,
                                  double pred_err) {
  const Calibration nominal;
  std::vector<FrameRecord> out;
  for (size_t i = 0; i < truth_deg.size(); ++i) {
    FrameRecord r;
    r.frame = static_cast<int>(i);
    r.truth = Rotated(nominal, truth_deg[i]);
    r.step.belief = Rotated(nominal, truth_deg[i] + belief_err[i]);
    r.has_prediction = true;
    r.prediction.predicted = Rotated(nominal, truth_deg[i] + pred_err);
    r.step.accepted = r.step.rotation.updated = true;
    out.push_back(r);
  }
  return out;
}

ScoringOptions Options() {
  ScoringOptions o;
  o.warmup_frames = 2;
  o.shock_settle_frames = 4;
  o.settle_rot_deg = 0.3;
  o.settle_hold_frames = 3;
  o.starved_window = 3;
  return o;
}

TEST(Scoring, RmseSkipsWarmupAndTheShockWindow) {
  // 12 frames, shock at 5: scored = {2, 3, 4} and {9, 10, 11}.
  const std::vector<double> truth = {0, 0, 0, 0, 0, 1.5, 1.5, 1.5, 1.5, 1.5, 1.5, 1.5};
  const std::vector<double> err = {9, 9, 0.1, 0.2, 0.1, 1.5, 1.0, 0.5, 0.2, 0.1, 0.2, 0.1};
  const auto records = Sequence(truth, err, 0.4);
  const SequenceScore s = ScoreSequence(records, Calibration{}, {5}, FlagThresholds{}, Options());
  const double expect = std::sqrt((0.01 + 0.04 + 0.01 + 0.01 + 0.04 + 0.01) / 6);
  EXPECT_NEAR(s.tracking["rot_rmse_deg"].get<double>(), expect, 1e-9);
  EXPECT_EQ(s.tracking["frames_scored"].get<int>(), 6);
  EXPECT_NEAR(s.tracking["final_rot_err_deg"].get<double>(), 0.1, 1e-9);
  EXPECT_NEAR(s.tracking["trans_rmse_m"].get<double>(), 0.0, 1e-12);
  // Single pass: the mean over every gated frame (all 12), 0.4 deg each.
  EXPECT_NEAR(s.single_pass["rot_geodesic_deg"].get<double>(), 0.4, 1e-9);
  EXPECT_EQ(s.single_pass["frames_scored"].get<int>(), 12);
  EXPECT_TRUE(s.single_pass["reproj_rmse_px"].is_null());
  // Ratio on the same 6 frames.
  EXPECT_NEAR(s.tracking["rot_rmse_over_single_pass"].get<double>(), expect / 0.4, 1e-9);
  // Robustness: the largest scored error (0.2; the 9 deg warm-up frames do not count).
  EXPECT_NEAR(s.robustness["max_rot_err_deg"].get<double>(), 0.2, 1e-9);
}

TEST(Scoring, CadenceFloorHoldsTheTruthOfTheLastMeasuredFrame) {
  // The truth turns 0.1 deg, moves 1 cm along x and lengthens f by 2 px per
  // frame; frames 0, 3, 6, 9 are measured. The floor holds the truth of the
  // last measured frame: 0, 1, 2 frames' worth of drift, repeating. Scored
  // after the warm-up of 2: frames 2..11, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2 steps.
  std::vector<double> truth;
  for (int i = 0; i < 12; ++i) truth.push_back(0.1 * i);
  auto records = Sequence(truth, std::vector<double>(12, 0.05), 0.4);
  for (size_t i = 0; i < records.size(); ++i) {
    records[i].truth.cam_from_lidar.translation.x() += 0.01 * i;
    records[i].truth.f += 2.0 * i;
    records[i].step.belief = records[i].truth;
    records[i].measured = i % 3 == 0;
  }
  const SequenceScore s = ScoreSequence(records, Calibration{}, {}, FlagThresholds{}, Options());
  const double steps2 = (4 * 4 + 3 * 1) / 10.0;  // mean squared number of steps held
  EXPECT_NEAR(s.tracking["rot_rmse_floor_deg"].get<double>(), 0.1 * std::sqrt(steps2), 1e-9);
  // Translation and field, frame by frame from the held truths (the
  // translation error also turns the lever arm by the held rotation: within
  // 1e-5 m of 1 cm per step).
  double trans2 = 0, field2 = 0;
  for (int i = 2; i < 12; ++i) {
    const CalibrationErrors e = ComputeErrors(records[i - i % 3].truth, records[i].truth);
    trans2 += e.trans_norm_m * e.trans_norm_m / 10, field2 += e.field_rms_px * e.field_rms_px / 10;
  }
  EXPECT_NEAR(std::sqrt(trans2), 0.01 * std::sqrt(steps2), 1e-5);
  EXPECT_NEAR(s.tracking["trans_rmse_floor_m"].get<double>(), std::sqrt(trans2), 1e-12);
  EXPECT_GT(field2, 0.1);
  EXPECT_NEAR(s.tracking["field_rms_floor_px"].get<double>(), std::sqrt(field2), 1e-9);
  // The belief itself (on the truth here) is scored apart from it.
  EXPECT_NEAR(s.tracking["rot_rmse_deg"].get<double>(), 0.0, 1e-9);
  // Every frame measured: no floor. Before the first measured frame: none claimed.
  for (auto& r : records) r.measured = true;
  EXPECT_NEAR(ScoreSequence(records, Calibration{}, {}, FlagThresholds{}, Options()).tracking["rot_rmse_floor_deg"].get<double>(),
              0.0, 1e-9);
  for (auto& r : records) r.measured = false;
  EXPECT_NEAR(ScoreSequence(records, Calibration{}, {}, FlagThresholds{}, Options()).tracking["trans_rmse_floor_m"].get<double>(),
              0.0, 1e-12);
}

TEST(Scoring, SettleFramesCountFromTheShockUntilErrorsStayUnder) {
  const std::vector<double> truth(14, 1.5);
  // Under 0.3 at 8, back over at 9, then under from 10 on for 3+ frames:
  // settle = 10 - 5 = 5.
  std::vector<double> err = {0, 0, 0, 0, 0, 1.5, 0.9, 0.5, 0.2, 0.35, 0.2, 0.1, 0.1, 0.1};
  SequenceScore s = ScoreSequence(Sequence(truth, err, 0.4), Calibration{}, {5}, FlagThresholds{}, Options());
  EXPECT_EQ(s.tracking["settle_frames"].get<int>(), 5);
  EXPECT_TRUE(s.tracking["settled"].get<bool>());
  // Never settles: censored at the end, 14 - 5 = 9 frames, settled = false.
  err.assign(14, 0.5);
  s = ScoreSequence(Sequence(truth, err, 0.4), Calibration{}, {5}, FlagThresholds{}, Options());
  EXPECT_EQ(s.tracking["settle_frames"].get<int>(), 9);
  EXPECT_FALSE(s.tracking["settled"].get<bool>());
  // No shock: not measured.
  s = ScoreSequence(Sequence(truth, err, 0.4), Calibration{}, {}, FlagThresholds{}, Options());
  EXPECT_TRUE(s.tracking["settle_frames"].is_null());
}

TEST(Scoring, DetectionDelayAndFalseAlarms) {
  // Truth crosses the 0.25 deg flag threshold at frame 4 (0.3 deg); the flag
  // rises at 7: delay 3. An earlier flag at frame 1 (truth 0.05 deg < half
  // the threshold) is a false alarm; one at frame 3 (truth 0.2 deg, above
  // half) is not.
  const std::vector<double> truth = {0, 0.05, 0.1, 0.2, 0.3, 0.3, 0.3, 0.3, 0.3, 0.3};
  auto records = Sequence(truth, std::vector<double>(10, 0.0), 0.0);
  for (int i : {1, 3, 7, 8, 9}) records[static_cast<size_t>(i)].step.miscalibrated = true;
  const SequenceScore s = ScoreSequence(records, Calibration{}, {}, FlagThresholds{}, Options());
  EXPECT_EQ(s.tracking["detect_delay_frames"].get<int>(), 3);
  EXPECT_EQ(s.tracking["missed_detections"].get<int>(), 0);
  EXPECT_EQ(s.tracking["false_alarms"].get<int>(), 1);
  // Flag never raised after the crossing: censored delay 10 - 4, one miss.
  for (auto& r : records) r.step.miscalibrated = false;
  const SequenceScore m = ScoreSequence(records, Calibration{}, {}, FlagThresholds{}, Options());
  EXPECT_EQ(m.tracking["detect_delay_frames"].get<int>(), 6);
  EXPECT_EQ(m.tracking["missed_detections"].get<int>(), 1);
  EXPECT_EQ(m.tracking["false_alarms"].get<int>(), 0);
}

TEST(Scoring, StarvationMustBeReported) {
  auto records = Sequence(std::vector<double>(10, 0.0), std::vector<double>(10, 0.0), 0.0);
  // Frames 3..8 without any update: runs of >= 3 end at 5, 6, 7, 8.
  for (int i = 3; i <= 8; ++i) records[static_cast<size_t>(i)].step.rotation.updated = records[static_cast<size_t>(i)].step.accepted = false;
  records[6].step.starved = records[7].step.starved = true;
  const SequenceScore s = ScoreSequence(records, Calibration{}, {}, FlagThresholds{}, Options());
  EXPECT_EQ(s.robustness["unreported_starved_frames"].get<int>(), 2);  // 5 and 8
  EXPECT_EQ(s.robustness["starved_frames"].get<int>(), 2);
  EXPECT_NEAR(s.robustness["rejected_fraction"].get<double>(), 6.0 / 8.0, 1e-12);  // of the 8 scored frames
}

TEST(Scoring, WallInViewBoundsTheErrorsThere) {
  const std::vector<double> err = {0, 0, 0.1, 0.1, 0.4, 0.2, 0.05, 0.05};
  auto records = Sequence(std::vector<double>(8, 0.0), err, 0.0);
  const double fraction[] = {0, 0, 0.1, 0.3, 0.5, 0.6, 0.1, 0.1};
  for (size_t i = 0; i < 8; ++i) records[i].wall_fraction = fraction[i];
  records[4].step.accepted = false;
  const SequenceScore s = ScoreSequence(records, Calibration{}, {}, FlagThresholds{}, Options());
  EXPECT_EQ(s.robustness["wall_frames"].get<int>(), 3);  // 3, 4, 5 (>= 0.2)
  EXPECT_NEAR(s.robustness["max_rot_err_in_view_deg"].get<double>(), 0.4, 1e-9);
  EXPECT_NEAR(s.robustness["in_view_rejected_fraction"].get<double>(), 1.0 / 3.0, 1e-12);
  // Not measured at all: no wall keys.
  const SequenceScore n = ScoreSequence(Sequence(std::vector<double>(8, 0.0), err, 0.0), Calibration{}, {},
                                        FlagThresholds{}, Options());
  EXPECT_FALSE(n.robustness.contains("wall_frames"));
}

TEST(Scoring, GatedFramesLeaveTheSinglePassMean) {
  auto records = Sequence(std::vector<double>(4, 0.0), std::vector<double>(4, 0.0), 0.4);
  records[1].prediction.predicted = Rotated(Calibration{}, 5.0);
  records[1].prediction.passed_iou = false;
  const SequenceScore s = ScoreSequence(records, Calibration{}, {}, FlagThresholds{}, Options());
  EXPECT_NEAR(s.single_pass["rot_geodesic_deg"].get<double>(), 0.4, 1e-9);
  EXPECT_EQ(s.single_pass["frames_scored"].get<int>(), 3);
  // The per-frame errors (per_frame entries, the page's plots) keep every
  // prediction, the gated one too: one per record, core's ComputeErrors.
  ASSERT_EQ(s.frames.size(), records.size());
  ASSERT_TRUE(s.frames[1].predicted.has_value());
  EXPECT_NEAR(s.frames[1].predicted->rot_geodesic_deg, 5.0, 1e-9);
  EXPECT_NEAR(s.frames[0].predicted->rot_geodesic_deg, 0.4, 1e-9);
  EXPECT_FALSE(s.frames[0].net.has_value());
}

TEST(Scoring, ShockFramesResolveTheDefault) {
  DriftSpec d = LoadDriftSpec("shock+thermal");
  EXPECT_EQ(ShockFrames(d, 100), std::vector<int>({50}));
  d.components[0].frame = 7;
  EXPECT_EQ(ShockFrames(d, 100), std::vector<int>({7}));
}

TEST(Scoring, PerFrameJsonHasTheContractKeys) {
  const auto records = Sequence({0.0}, {0.2}, 0.4);
  const auto j = PerFrameJson(records[0], FrameErrorsOf(records[0]), Calibration{});
  for (const char* k : {"frame", "true", "believed", "predicted", "accepted", "confidence"}) EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_NEAR(j["errors"]["believed"]["rot_deg"].get<double>(), 0.2, 1e-9);
  // Deviation from nominal in degrees about camera z.
  EXPECT_NEAR(j["deviation"]["predicted"]["rot_deg"][2].get<double>(), 0.4, 1e-9);
}

// A KITTI scenario: every sample counts (gates reported, not applied), the
// ratios compare with the believed theta's errors, nothing is tracked, and
// the paper table's per-axis means are core's CalibrationErrorSums.
TEST(Scoring, KittiCountsEverySampleAgainstNoCorrection) {
  const Calibration nominal;
  std::vector<FrameRecord> records;
  const double believed_deg[] = {1.0, 2.0, 1.0};
  const double predicted_deg[] = {0.1, 0.3, 0.2};
  for (int i = 0; i < 3; ++i) {
    FrameRecord r;
    r.frame = i;
    r.truth = nominal;
    r.step.belief = Rotated(nominal, believed_deg[i]);
    r.has_prediction = true;
    r.prediction.predicted = Rotated(nominal, predicted_deg[i]);
    r.prediction.passed_sift = i != 1;  // sample 1 fails its gate and still counts
    records.push_back(r);
  }
  const KittiScore k = ScoreKitti(records);
  EXPECT_EQ(k.single_pass["frames_scored"].get<int>(), 3);
  EXPECT_NEAR(k.single_pass["rot_geodesic_deg"].get<double>(), 0.2, 1e-9);
  // Rotation about camera z alone: the per-axis mean is a third of the angle.
  EXPECT_NEAR(k.single_pass["rot_axis_mean_deg"].get<double>(), 0.2 / 3, 1e-9);
  EXPECT_NEAR(k.single_pass["rot_over_no_correction"].get<double>(), 0.2 / (4.0 / 3), 1e-9);
  EXPECT_TRUE(k.single_pass["trans_over_no_correction"].is_null());  // no translation error to improve on
  EXPECT_TRUE(k.single_pass["reproj_rmse_px"].is_null());
  EXPECT_NEAR(k.no_correction["rot_geodesic_deg"].get<double>(), 4.0 / 3, 1e-9);
  EXPECT_TRUE(k.net.is_null());
  for (const char* key : {"rot_rmse_deg", "final_rot_err_deg", "settle_frames", "detect_delay_frames", "false_alarms"})
    EXPECT_TRUE(k.tracking[key].is_null()) << key;
  EXPECT_FALSE(k.tracking.contains("settled"));
  EXPECT_FALSE(k.tracking.contains("frames_scored"));
  EXPECT_EQ(k.paper_table["samples"].get<int>(), 3);
  EXPECT_EQ(k.paper_table["gates_passed"].get<int>(), 2);
  EXPECT_NEAR(k.paper_table["yaw_deg"].get<double>(), 0.2, 1e-9);
  EXPECT_NEAR(k.paper_table["roll_deg"].get<double>(), 0.0, 1e-12);
  EXPECT_NEAR(k.paper_table["rot_axis_mean_deg"].get<double>(), k.single_pass["rot_axis_mean_deg"].get<double>(), 0);
  // The per_frame entry writes the same record.
  ASSERT_EQ(k.frames.size(), records.size());
  const auto j = KittiPerFrameJson(records[1], k.frames[1]);
  EXPECT_EQ(j["accepted"].get<bool>(), false);
  EXPECT_NEAR(j["errors"]["rot_geodesic_deg"].get<double>(), 0.3, 1e-9);
  EXPECT_NEAR(j["no_correction_errors"]["rot_geodesic_deg"].get<double>(), 2.0, 1e-9);
}

// The metric table: unique keys in the three sections, units from a fixed
// set, every gated metric has a tolerance >= 0, and each section's keys come
// out of ScoreSequence in table order.
TEST(Scoring, MetricTableDrivesTheSections) {
  std::set<std::string> keys;
  const std::set<std::string> units = {"deg", "m", "px", "frames", ""};
  for (const ReportMetric& m : ReportMetrics()) {
    EXPECT_TRUE(keys.insert(m.key).second) << m.key;
    EXPECT_TRUE(m.section() == "single_pass" || m.section() == "tracking" || m.section() == "robustness") << m.key;
    EXPECT_TRUE(units.count(m.unit)) << m.key;
    EXPECT_FALSE(m.meaning.empty()) << m.key;
    if (m.gated()) {
      EXPECT_GE(*m.default_tolerance, 0.0) << m.key;
    }
  }
  auto records = Sequence(std::vector<double>(12, 0.0), std::vector<double>(12, 0.1), 0.2);
  for (auto& r : records) r.wall_fraction = 0.5;
  ReprojectionScore board;
  board.baseline_ran = true;
  board.tracked_px = 1.5;
  const SequenceScore s = ScoreSequence(records, Calibration{}, {5}, FlagThresholds{}, Options(), board);
  std::vector<std::string> emitted, expected;
  for (const auto* section : {&s.single_pass, &s.tracking, &s.robustness}) {
    const std::string name = section == &s.single_pass ? "single_pass" : section == &s.tracking ? "tracking" : "robustness";
    for (auto it = section->begin(); it != section->end(); ++it) emitted.push_back(name + "." + it.key());
  }
  for (const ReportMetric& m : ReportMetrics())
    if (std::find(emitted.begin(), emitted.end(), m.key) != emitted.end()) expected.push_back(m.key);
  EXPECT_EQ(emitted, expected);
  // A sim sequence with a wall and a board writes every key but the KITTI ratios.
  EXPECT_EQ(emitted.size() + 2, ReportMetrics().size());
  EXPECT_NEAR(s.tracking["reproj_rmse_px"].get<double>(), 1.5, 0);
  EXPECT_TRUE(s.single_pass["reproj_rmse_px"].is_null());
}

}  // namespace
}  // namespace calica
