// The simulation-in-the-loop validator: runs every scenario of a suite and
// returns report.json (DESIGN.md "report.json", gate not yet applied; see
// report.h) plus the overlay images of report.html.
//
// A sim scenario: the scene is generated from (description, seed), the true
// theta(t) from the drift profile; frame i is rendered (camera with theta(i),
// Lidar sweep) in memory, the predictor sees it through the tracker's current
// belief, and the tracker updates (closed loop, calica/tracker/tracker.h). Nothing is
// written to disk but the report. Checkerboard scenes also run the
// target-based baseline on the same frames (validation/board_baseline.h);
// scene kinds that need more than the sensors for their scoring get it from
// their probes (validation/scene_probes.h).
// A kitti scenario: the paper's protocol on real frames; per frame and
// deviation, the deviation is injected (Predictor::PredictSimulated), one
// pass from the recorded calibration, errors against the deviated truth.
//
// Predictors: the model or a stand-in (validation/stand_in_predictors.h).
//
// A frame's path: runner.cc renders it and fills one FrameRecord
// (validation/frame_record.h) from the prediction and the tracker's step;
// scoring.cc computes each record's errors once and scores the scenario's
// records (each metric's formula in validation/gate_metrics.cc);
// frame_record.cc writes each record and its errors as a per_frame entry;
// report.h gates the report; report_html.h draws the report with the same
// records and errors (SuiteRun::frames).
//
// Only built with CALICA_BUILD_NET (the tracker and predictor live in calica_net).
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "validation/report_html.h"
#include "validation/stand_in_predictors.h"
#include "validation/suite.h"

namespace calica {

struct RunnerOptions {
  std::string model_path;         // kNet only
  PredictorKind predictor = PredictorKind::kNet;
  std::string kitti_root;         // default KITTI root (before $KITTI_ROOT); "" = the shared samples
  std::vector<std::string> only;  // scenario names to run; empty = all
  int threads = 2;                // libtorch intra-op threads
  bool progress = true;           // progress lines / bar on stderr
  bool images = true;             // overlay images for report.html
  OracleNoise oracle;             // kOracle only
  // --shard K/N (validation/shard.h): of the chosen scenarios, run the i-th
  // only where i mod N = K; the report gains "shard": {index, count, selected}.
  int shard_index = 0, shard_count = 1;
  bool sharded() const { return shard_count > 1 || shard_index != 0; }
  std::string Check() const;      // empty when valid
};

struct SuiteRun {
  nlohmann::ordered_json report;      // every key but the gate's verdict ("gate": null)
  std::vector<ScenarioFrames> frames;  // per scenario: its records and their errors (report.html's plots)
  std::vector<ReportImage> images;
};

// Throws ConfigError (options, tracker options of the suite: "FILE:LINE:
// scenario NAME: tracker.X: reason"), InputError (model, KITTI files).
SuiteRun RunSuite(const Suite& suite, const RunnerOptions& options);

}  // namespace calica
