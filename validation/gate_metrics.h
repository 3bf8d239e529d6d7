// The metrics of a scenario's "single_pass", "tracking" and "robustness"
// sections of report.json (DESIGN.md "report.json"): one row per key, with
// its unit, its meaning, its formula and, for the metrics the release gate
// judges, its default baseline tolerance. The table's order is the sections'
// key order in report.json.
//
// Adding a gate metric: one row in gate_metrics.cc (key, unit, tolerance,
// meaning, compute; compute reads ScoredFrames, extended in scoring.cc when
// the metric needs a per-frame fact it does not hold yet) and a test of its
// value on hand-made records (tests/validation/scoring_test.cc). Suites may
// then name it in thresholds and tolerances (validation/suite.h), the gate
// (validation/report.h) compares it against a baseline.
//
// Scored frames (ScoringOptions): after the warm-up, outside the fixed
// windows after shocks. Errors are core's ComputeErrors.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "core/calibration.h"
#include "validation/frame_record.h"
#include "validation/suite.h"

namespace calica {

// The tracker's flag thresholds (what "needs a flag" means for the truth).
struct FlagThresholds {
  double field_px = 5.0, rot_deg = 0.25, trans_m = 0.10;
  bool intrinsics = true;  // the intrinsics' field counts
  static FlagThresholds FromTracker(const TrackerOptions& options, bool model_predicts_intrinsics);
};

// |theta - nominal| in the flag's terms (tracker.h, "Miscalibration flag"):
// field RMS of the intrinsics [px], geodesic angle [deg], |t| [m].
struct FlagDeviation {
  double field_px = 0, rot_deg = 0, trans_m = 0;
};

// The checkerboard baseline's reprojection RMSEs (DESIGN.md "Reprojection
// error"), filled by the runner where the scene has a board.
struct ReprojectionScore {
  bool baseline_ran = false;                // >= 3 views: the baseline calibrated
  std::optional<double> baseline_px;        // eps0
  std::optional<double> predicted_px;       // eps_pred, each frame's single-pass intrinsics
  std::optional<double> tracked_px;         // with each frame's tracked intrinsics
};

// The per-frame facts of one scenario that every metric's formula reads,
// computed once (ScoreFrames in scoring.cc). Vectors are per record.
struct ScoredFrames {
  const std::vector<FrameRecord>* records = nullptr;
  bool tracked = true;  // sim: a tracker ran; kitti: independent samples
  std::vector<CalibrationErrors> belief;                     // believed() against the truth
  // sim: the truth of the last measured frame (FrameRecord::measured) up to
  // this one, held, against this frame's truth: what a perfect measurement at
  // the loop's cadence leaves while the truth drifts between measurements
  // (zero before the first measured frame and on measured frames).
  std::vector<CalibrationErrors> cadence_floor;
  std::vector<std::optional<CalibrationErrors>> single_pass;  // predicted() against the truth, where it counts
  std::vector<FlagDeviation> truth_deviation;                // truth against nominal
  std::vector<bool> scored;
  std::vector<int> shocks;  // sorted shock frames
  FlagThresholds flags;
  ScoringOptions options;
  ReprojectionScore reprojection;
  const std::vector<FrameRecord>& frames() const { return *records; }
  int size() const { return static_cast<int>(belief.size()); }
};

struct ReportMetric {
  std::string key;   // "section.name" in a scenario object
  std::string unit;  // "deg", "m", "px", "frames", "" (a ratio or a count)
  // Default absolute baseline tolerance; nullopt: reported, not gated.
  std::optional<double> default_tolerance;
  std::string meaning;
  // The value in report.json: a number, null (not measured), or nullopt
  // (the key is absent from this kind of scenario).
  std::function<std::optional<nlohmann::ordered_json>(const ScoredFrames&)> compute;
  bool gated() const { return default_tolerance.has_value(); }
  std::string section() const { return key.substr(0, key.find('.')); }
  std::string name() const { return key.substr(key.find('.') + 1); }
};

// Every key of the three sections, in report order.
const std::vector<ReportMetric>& ReportMetrics();
// The gated metrics (those with a tolerance), in report order.
const std::vector<const ReportMetric*>& GateMetrics();
const ReportMetric* FindGateMetric(const std::string& key);  // nullptr if unknown or not gated

// `section` of a scenario: every row of it, computed, in table order.
nlohmann::ordered_json SectionJson(const ScoredFrames& frames, const std::string& section);

// The value of "section.name" in a scenario object; nullopt when absent or null.
std::optional<double> MetricValue(const nlohmann::ordered_json& scenario, const std::string& key);

}  // namespace calica
