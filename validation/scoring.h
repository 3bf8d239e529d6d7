// Scoring a scenario from its per-frame records (validation/frame_record.h):
// the sections "single_pass", "tracking" and "robustness" of DESIGN.md's
// report.json, each key's formula in its row of validation/gate_metrics.cc,
// and a KITTI scenario's paper table. Torch-free (the runner fills the
// records), so the definitions are tested on hand-made sequences.
//
// Errors are core's ComputeErrors (E = cam_from_lidar_pred * (cam_from_lidar*)^-1),
// computed once per record (FrameErrorsOf) and returned beside the sections:
//   single_pass.*   mean over the frames whose prediction passed the depth
//                   gates (the paper drops the others; a KITTI scenario
//                   counts every injected sample, as the paper evaluates
//                   them) of the error of the raw per-frame prediction
//                   against the truth of that frame;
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
#include <vector>

#include "core/calibration.h"
#include "validation/frame_record.h"
#include "validation/gate_metrics.h"
#include "validation/suite.h"

namespace calica {

// The shock frames of a drift spec for a sequence of `frames` (-1 resolved to frames / 2).
std::vector<int> ShockFrames(const DriftSpec& drift, int frames);

struct SequenceScore {
  nlohmann::ordered_json single_pass;  // DESIGN.md keys (+ frames_scored)
  nlohmann::ordered_json tracking;     // DESIGN.md keys (+ ratios, missed_detections, settled, frames_scored)
  nlohmann::ordered_json robustness;
  std::vector<FrameErrors> frames;     // per record (per_frame entries, the page's plots)
};

// A tracked sim sequence. `reprojection`: the checkerboard baseline's
// numbers where the scene has a board.
SequenceScore ScoreSequence(const std::vector<FrameRecord>& records, const Calibration& nominal,
                            const std::vector<int>& shock_frames, const FlagThresholds& flags,
                            const ScoringOptions& options, const ReprojectionScore& reprojection = {});

// A KITTI scenario: independent samples, each record's believed() the
// believed theta, predicted() the final one (refined where the scenario
// refines, `net` the net's).
struct KittiScore {
  nlohmann::ordered_json single_pass;    // means over every sample (+ ratios to no correction)
  nlohmann::ordered_json tracking;       // DESIGN.md keys, null: nothing is tracked
  nlohmann::ordered_json no_correction;  // mean errors of the believed theta (the start to beat)
  nlohmann::ordered_json net;            // mean errors of the net's theta; null without refinement
  nlohmann::ordered_json paper_table;    // the paper's single-pass table: per-axis means beside its numbers
  std::vector<FrameErrors> frames;       // per record
};
KittiScore ScoreKitti(const std::vector<FrameRecord>& records);

}  // namespace calica
