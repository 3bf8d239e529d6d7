// Scoring one tracked sequence: the metrics of DESIGN.md's report.json
// ("single_pass", "tracking") and the robustness verdicts of issue 6, from
// per-frame records. Torch-free (the runner fills the records), so the
// definitions are tested on hand-made sequences.
//
// Errors are core's ComputeErrors (E = cam_from_lidar_pred * (cam_from_lidar*)^-1):
//   single_pass.*   mean over the frames whose prediction passed the depth
//                   gates (the paper drops the others) of the error of the
//                   raw per-frame prediction against the truth of that frame;
//   tracking.*_rmse RMS over the scored frames (ScoringOptions: after the
//                   warm-up, outside the fixed windows after shocks) of the
//                   error of the tracker's belief after that frame;
//   *_over_single_pass  tracking RMSE / mean single-pass error, both over the
//                   scored frames whose prediction passed the gates;
//   settle_frames   the largest over the shocks of: frames from the shock
//                   until the tracked errors stay under the settle limits for
//                   settle_hold_frames frames (censored at the sequence end:
//                   then "settled": false); null without a shock;
//   detect_delay_frames  frames from the first frame whose TRUE deviation
//                   from nominal exceeds a flag threshold of the tracker to
//                   the first frame, from then on, with the flag raised
//                   (censored at the end: missed_detections = 1); null when
//                   the truth never exceeds;
//   false_alarms    rising edges of the flag at frames whose true deviation
//                   is below false_alarm_fraction of every flag threshold.
// Robustness (all over the scored frames):
//   max_rot_err_deg / max_trans_err_m   the tracked error is bounded;
//   starved_frames                      frames the tracker called starved;
//   unreported_starved_frames           frames ending starved_window frames
//                   in a row without any filter update where the tracker does
//                   not say starved (it must say when it has too little to go on);
//   wall_frames, max_*_in_view          tunnel-wall: frames with the painted
//                   wall in view and the largest tracked errors among them;
//   in_view_rejected_fraction           how many of those the tracker refused.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calica/tracker.h"
#include "core/calibration.h"
#include "validation/suite.h"

namespace calica {

struct FrameRecord {
  int frame = 0;
  Calibration truth;      // true theta of the frame (rendered with it)
  Calibration believed;   // the tracker's belief AFTER this frame's update
  Calibration input_belief;  // the belief the prediction was made with
  bool has_prediction = false;
  Calibration predicted;  // the raw single-pass prediction (valid if has_prediction)
  bool gates_passed = false;  // depth gates (SIFT, IoU)
  double sigma_f_px = 0, sigma_xi = 0, sigma_rot_deg = 0, sigma_trans_m = 0;  // predicted 1-sigma
  int sift_keypoints = 0;
  double iou = 0;
  // Tracker outcome (TrackerStep).
  bool accepted = false;
  bool any_update = false;   // some parameter group entered the filter
  std::string rejected_by;
  bool over_threshold = false, miscalibrated = false, starved = false;
  double wall_fraction = -1;  // share of valid pixels on the painted wall; < 0: not measured
  double sim_ms = 0, prep_ms = 0, net_ms = 0;
};

// The tracker's flag thresholds (what "needs a flag" means for the truth).
struct FlagThresholds {
  double f_px = 10, xi = 0.05, rot_deg = 0.25, trans_m = 0.10;
  bool intrinsics = true;  // f, xi count
  static FlagThresholds FromTracker(const TrackerOptions& options, bool model_predicts_intrinsics);
};

// The shock frames of a drift spec for a sequence of `frames` (-1 resolved to frames / 2).
std::vector<int> ShockFrames(const DriftSpec& drift, int frames);

struct SequenceScore {
  nlohmann::ordered_json single_pass;  // DESIGN.md keys (+ frames_scored)
  nlohmann::ordered_json tracking;     // DESIGN.md keys (+ ratios, missed_detections, settled, frames_scored)
  nlohmann::ordered_json robustness;
};

SequenceScore ScoreSequence(const std::vector<FrameRecord>& records, const Calibration& nominal,
                            const std::vector<int>& shock_frames, const FlagThresholds& flags,
                            const ScoringOptions& options);

// The deviation of `theta` from `nominal` in drift units (plots):
// {"f_px", "xi", "rot_deg": [3] (rotation vector, camera frame), "trans_m": [3]}.
nlohmann::ordered_json DeviationJson(const Calibration& theta, const Calibration& nominal);

// One per_frame entry: {frame, true, believed, predicted (theta JSON), accepted,
// confidence{sigma_*}, gates{sift_keypoints, iou, passed}, rejected_by,
// miscalibrated, starved, deviation{true, believed, predicted}, errors{believed,
// predicted}{rot_deg, trans_m, f_px, xi}, wall_fraction (tunnel-wall only)}.
nlohmann::ordered_json PerFrameJson(const FrameRecord& record, const Calibration& nominal);

}  // namespace calica
