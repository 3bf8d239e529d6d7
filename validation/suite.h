// Validation suites: the YAML files `calica validate --suite` runs
// (assets/suites/*.yaml) and what each scenario is judged by.
//
//   name: default
//   seed: 1                          # seed of scenarios that do not set one
//   defaults:                        # applied to every scenario, each key overridable there
//     frames: 100
//     camera_scale: 1.0              # scale of the scene camera (size, f, cx, cy)
//     lidar: ""                      # Lidar table override ("" = the scene's)
//     scoring: {warmup_frames: 10, ...}          (ScoringOptions below)
//     tracker: {process_rot_deg: 0.02, ...}      (calica/tracker/tracker.h TrackerOptions, same names)
//     thresholds: {tracking: {rot_rmse_deg: 0.3}, single_pass: {...}, robustness: {...}}
//   tolerances:                      # for --baseline OLD.json
//     relative: 0.1                  # worse by more than max(relative * |old|, absolute) fails
//     absolute: {tracking: {rot_rmse_deg: 0.02}}   (else the metric's default, gate_metrics.h)
//   scenarios:
//     - name: city-shock             # unique; [A-Za-z0-9_.-]
//       scene: city                  # shipped name or YAML file (relative to the suite)
//       seed: 7
//       frames: 160
//       drift: "thermal+shock"       # a profile name / sum / .yaml file, or inline:
//       drift: {components: [{profile: shock, frame: 60, rot_deg: 1.5}]}
//       thresholds: {tracking: {settle_frames: 20, false_alarms: ~}}   # ~ drops a default
//     - name: kitti-eval             # the paper's protocol on real frames
//       kind: kitti
//       data: ""                     # KITTI root; "" = --kitti-root, $KITTI_ROOT, ../shared/data/kitti
//       kitti_frames: [object/training/000000, raw/2011_09_26/2011_09_26_drive_UNKNOWN_sync/0000000001]
//       deviations: 10               # per frame, drawn within the model's label ranges, or a list:
//       deviations: [{f_px: 40, xi: 0.2, rot_deg: [0.5, -1, 0.2], trans_m: [0.1, 0, -0.05]}]
//
// Every metric a threshold or tolerance names must be one of GateMetrics()
// (validation/gate_metrics.h). Unknown keys, wrong types, out-of-range values and duplicate
// names raise InputError "FILE:LINE: key 'scenarios[2].frames': reason";
// the tracker options of each scenario must pass TrackerOptions::Check().
// Parsing needs no network (calica_tracker is torch-free).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "calica/tracker/tracker.h"
#include "scenes/description.h"
#include "scenes/drift.h"

namespace calica {

// How the tracking errors and events of a sequence are scored (runner.h,
// scoring.h). Frames count from 0; "the flag" is TrackerStep::miscalibrated.
struct ScoringOptions {
  // Tracking RMSEs skip the first warmup_frames frames and, after every
  // shock of the drift, the frames [shock, shock + shock_settle_frames): a
  // fixed window, so a slow tracker cannot hide its slowness in it.
  int warmup_frames = 10;
  int shock_settle_frames = 20;
  // settle_frames: frames after a shock until the tracked rotation error is
  // under settle_rot_deg (and the translation error under settle_trans_m,
  // when > 0) for settle_hold_frames frames in a row.
  double settle_rot_deg = 0.3;
  double settle_trans_m = 0.0;
  int settle_hold_frames = 5;
  // The true deviation from nominal "needs a flag" when it exceeds one of the
  // tracker's flag thresholds; a rising edge of the flag while the true
  // deviation is below false_alarm_fraction of every threshold is a false alarm.
  double false_alarm_fraction = 0.5;
  // A frame is information-poor when the gates rejected it and the
  // starved_window - 1 frames before it; the tracker must say "starved" there.
  int starved_window = 10;
  // tunnel-wall: the painted wall is "in view" in frames where at least this
  // fraction of the valid image pixels see it.
  double wall_min_fraction = 0.2;
};

// One injected deviation of a KITTI scenario (correction convention of
// core/calibration.h: rot_deg = roll, pitch, yaw of delta).
struct InjectedDeviation {
  double f_px = 0, xi = 0;
  std::array<double, 3> rot_deg = {0, 0, 0};
  std::array<double, 3> trans_m = {0, 0, 0};
  Correction ToCorrection() const;
};

enum class ScenarioKind { kSim, kKitti };
const char* ScenarioKindName(ScenarioKind kind);  // "sim", "kitti"

// Geometric refinement in the loop (calica/refine/refine.h): every `every` frames
// the last `window` frames are refined from the tracker's belief, and that
// solution, with its covariance, is the tracker's measurement. The net's
// prediction is the measurement on the other frames only while the last
// refinement was not used (none yet, or "unaligned" / "unobservable": the
// net re-acquires); it is also a second start when it is > 0.3 deg from the
// belief, and a jump that both the net and the refinement see resets the
// tracker at once (Prediction::confirmed_step). Suite key `refine`.
// The loop keeps RefineOptions::place_frames frames before a shorter window
// to place its across-row points (Refine's `earlier`). Windows that overlap
// (every < window) count each frame once: their covariance is multiplied by
// window / every, and the tracker's outlier reset waits for that many times
// outlier_reset_frames windows (docs/refine.md, "Refining every frame").
struct RefineLoop {
  bool enabled = false;
  int window = 5;
  int every = 5;
};

struct Scenario {
  std::string name;
  ScenarioKind kind = ScenarioKind::kSim;
  int line = 0;  // where it starts in the suite file (messages)

  // kSim: scene x seed x frames x drift.
  std::string scene;               // as written (report)
  SceneDescription description;    // loaded, with camera_scale and lidar applied
  uint64_t seed = 1;
  int frames = 100;
  std::string drift_name = "none"; // as written or "inline" (report)
  DriftSpec drift;
  double camera_scale = 1.0;
  std::string lidar;               // "" = the scene's

  // kKitti: frames and injected deviations.
  std::string data;                          // root as written ("" = default root)
  std::vector<std::string> kitti_frames;     // "object/training/000000", ...
  int deviations_per_frame = 10;             // drawn when `deviations` is empty
  std::vector<InjectedDeviation> deviations; // explicit list (then used for every frame)
  // "paper": the image re-distorted to the deviated truth, the net given the
  // frame's KITTI calibration (the paper's protocol); "loop": the image as
  // recorded, truth = the KITTI calibration, believed = it plus the
  // deviation (what a tracker and a car see). Only "loop" can refine
  // (`refine.enabled`: the frame alone, from the net's theta, with the
  // global start; groups it cannot see keep the believed values).
  std::string protocol = "paper";
  double deviation_scale = 1.0;              // drawn deviations within this fraction of the label ranges; 0: none (1 sample per frame)

  ScoringOptions scoring;
  TrackerOptions tracker;
  RefineLoop refine;
  std::map<std::string, double> thresholds;  // "tracking.rot_rmse_deg" -> upper limit
};

struct BaselineTolerances {
  double relative = 0.1;
  std::map<std::string, double> absolute;  // metric -> absolute slack (else the metric's default)
  // The allowed increase over `old` for `metric`.
  double Allowed(const std::string& metric, double old) const;
};

struct Suite {
  std::string path;       // file it was read from
  std::string text;       // its bytes (report: sha256)
  std::string name;
  uint64_t seed = 1;
  std::vector<Scenario> scenarios;
  BaselineTolerances tolerances;
};

// `base_dir` resolves relative scene, drift and data paths (the suite's
// folder for LoadSuite).
Suite ParseSuite(const std::string& yaml_text, const std::string& source, const std::string& base_dir);
Suite LoadSuite(const std::string& path);  // InputError if unreadable

// Default KITTI root: $KITTI_ROOT, else `fallback` (the shared samples).
std::string DefaultKittiRoot(const std::string& fallback);

}  // namespace calica
