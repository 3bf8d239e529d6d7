// The simulation-in-the-loop validator: runs every scenario of a suite and
// returns report.json (DESIGN.md "report.json", gate not yet applied; see
// report.h) plus the overlay images of report.html.
//
// A sim scenario: the scene is generated from (description, seed), the true
// theta(t) from the drift profile; frame i is rendered (camera with theta(i),
// Lidar sweep) in memory, the predictor sees it through the tracker's current
// belief, and the tracker updates (closed loop, calica/tracker.h). Nothing is
// written to disk but the report. Checkerboard scenes also run the
// target-based baseline (validation/checkerboard.h) on the same frames:
// eps0 = reproj_rmse_baseline_px; reproj_rmse_px re-uses its detections and
// board poses with each frame's predicted intrinsics (tracking.reproj_rmse_px:
// with the tracked ones).
// A kitti scenario: the paper's protocol on real frames; per frame and
// deviation, the deviation is injected (Predictor::PredictSimulated), one
// pass from the recorded calibration, errors against the deviated truth.
//
// Predictors: the model (kNet), or two debugging stand-ins that need no
// model: kNone predicts "no correction" (a broken model: the belief never
// moves), kOracle predicts the exact correction plus Gaussian noise of the
// given 1-sigma per axis from RandomStream(seed, frame, 0, "oracle").
//
// Only built with CALICA_BUILD_NET (the tracker and predictor live in calica_net).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "validation/report_html.h"
#include "validation/suite.h"

namespace calica {

enum class PredictorKind { kNet, kNone, kOracle };
// "net", "none", "oracle"; ConfigError naming --predictor otherwise.
PredictorKind PredictorKindFromName(const std::string& name);
const char* PredictorKindName(PredictorKind kind);

struct RunnerOptions {
  std::string model_path;         // kNet only
  PredictorKind predictor = PredictorKind::kNet;
  std::string kitti_root;         // default KITTI root (before $KITTI_ROOT); "" = the shared samples
  std::vector<std::string> only;  // scenario names to run; empty = all
  int threads = 2;                // libtorch intra-op threads
  bool progress = true;           // progress lines / bar on stderr
  bool images = true;             // overlay images for report.html
  // kOracle noise, 1-sigma per axis (about the paper's single-pass errors).
  double oracle_f_px = 4.0, oracle_xi = 0.01, oracle_rot_deg = 0.15, oracle_trans_m = 0.05;
  std::string Check() const;      // empty when valid
};

struct SuiteRun {
  nlohmann::ordered_json report;  // every key but the gate's verdict ("gate": null)
  std::vector<ReportImage> images;
};

// Throws ConfigError (options, tracker options of the suite: "FILE:LINE:
// scenario NAME: tracker.X: reason"), InputError (model, KITTI files).
SuiteRun RunSuite(const Suite& suite, const RunnerOptions& options);

}  // namespace calica
