// One frame of a validation scenario, as the runner saw it: the one record
// that scoring (validation/scoring.h), report.json's per_frame and the
// report page read. A frame's path: runner.cc fills a FrameRecord per frame
// (sim: rendered, predicted, tracked; kitti: one per injected deviation);
// scoring.cc computes each record's FrameErrors once and scores the
// scenario; PerFrameJson below writes record and errors as one per_frame
// entry (DESIGN.md "report.json"); report_html.cc plots the same records and
// errors.
//
// The record holds the predictor's Prediction and the tracker's TrackerStep
// as they came (calica/net/predictor.h, calica/tracker/tracker.h; both torch-free), not
// a copy of their fields.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "calica/tracker/tracker.h"
#include "core/calibration.h"

namespace calica {

// A refinement's outcome on a KITTI sample (calica/refine/refine.h).
struct RefineOutcome {
  std::string status;
  double alignment_ratio = 0, nid_start = 0, nid_final = 0, ms = 0;
};

struct FrameRecord {
  int frame = 0;                 // sim: frame index; kitti: sample index in the scenario
  Calibration truth;             // the true theta of the frame (rendered with it)

  // What the tracker was given (sim: the net's or a stand-in's prediction,
  // or the refinement that replaced it; kitti: the final theta in
  // prediction.predicted). prediction.believed is the belief it was made with.
  bool has_prediction = false;
  Prediction prediction;
  // sim: the tracker's outcome; kitti: untracked (step.belief = the believed theta).
  TrackerStep step;
  // sim: the tracker was given a measurement (Update), not only process noise
  // (Skip: with refinement in the loop, the frames between refinements).
  bool measured = true;

  // Scene probes (validation/scene_probes.h); < 0: not measured.
  double wall_fraction = -1;  // share of valid pixels on the painted wall (tunnel-wall)
  double sim_ms = 0;

  // kitti only: the frame ("FOLDER/ID"), the deviation's index, and, where
  // the scenario refines, the net's theta and the refinement's outcome.
  std::string kitti_frame;
  int deviation = -1;
  std::optional<Calibration> net;
  RefineOutcome refine;

  // The belief after this frame (sim), the believed theta (kitti).
  const Calibration& believed() const { return step.belief; }
  // The belief the prediction was made with.
  const Calibration& input_belief() const { return prediction.believed; }
  const Calibration& predicted() const { return prediction.predicted; }
  bool gates_passed() const { return prediction.passed_gates(); }
  bool accepted() const { return step.accepted; }
  // Some parameter group entered the filter.
  bool any_update() const { return step.intrinsics.updated || step.rotation.updated || step.translation.updated; }
};

// A frame's errors against its truth (core's ComputeErrors), computed once
// per frame (FrameErrorsOf, called by scoring.cc) and read by the metrics,
// the per_frame entries and the page's plots.
struct FrameErrors {
  CalibrationErrors believed;                  // believed(): sim the tracked belief, kitti no correction
  std::optional<CalibrationErrors> predicted;  // predicted(), on every frame with a prediction
  std::optional<CalibrationErrors> net;        // kitti with refinement: the net's theta
};
FrameErrors FrameErrorsOf(const FrameRecord& record);

// The deviation of `theta` from `nominal` in drift units (plots): the theta
// tangent (core/theta_tangent.h) with the rotation in degrees,
// {"f_px", "xi", "rot_deg": [3] (rotation vector, camera frame), "trans_m": [3]}.
nlohmann::ordered_json DeviationJson(const Calibration& theta, const Calibration& nominal);

// One per_frame entry of a sim scenario: {frame, true, believed, predicted
// (theta JSON), accepted, confidence{sigma_*}, gates{sift_keypoints, iou,
// passed}, rejected_by, miscalibrated, starved, deviation{true, believed,
// predicted}, errors{believed, predicted}{rot_deg, trans_m, f_px, xi},
// wall_fraction (when measured)}.
nlohmann::ordered_json PerFrameJson(const FrameRecord& record, const FrameErrors& errors, const Calibration& nominal);

// One per_frame entry of a kitti scenario: {frame ("FOLDER/ID"), deviation,
// true, believed, [net, net_errors, refine{status, alignment_ratio,
// nid_start, nid_final, ms}], predicted, accepted, gates, errors,
// no_correction_errors} (errors: core's CalibrationErrorsToJson).
nlohmann::ordered_json KittiPerFrameJson(const FrameRecord& record, const FrameErrors& errors);

}  // namespace calica
