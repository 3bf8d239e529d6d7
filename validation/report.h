// report.json (DESIGN.md "report.json") and the release gate.
//
// The gate judges each scenario of a report by
//   - the suite's thresholds: metric value <= limit (every gated metric is
//     "lower is better"); a thresholded metric that was not measured (null)
//     fails;
//   - with --baseline OLD.json, every metric of GateMetrics()
//     (validation/gate_metrics.h) present in both
//     reports for the scenario of the same name: value <= old + allowed, with
//     allowed = max(tolerances.relative * |old|, absolute tolerance);
//   - errors the runner recorded for the scenario ("errors": [strings]).
// Each failure is one line naming scenario, metric, value and limit:
//   "city-shock: tracking.rot_rmse_deg = 0.412 > 0.3 (threshold)"
//   "city-shock: tracking.rot_rmse_deg = 0.412 > 0.331 (baseline 0.301 + tolerance 0.03)"
// Torch-free (tested in the sanitizer tree).
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include <vector>

#include "core/sha256.h"  // Sha256Hex: report "suite.sha256"
#include "validation/gate_metrics.h"  // GateMetrics, MetricValue
#include "validation/suite.h"

namespace calica {

struct GateResult {
  bool pass = true;
  std::vector<std::string> failures;
};

// Fills every scenario's "pass" and "failures" and the report's "gate"
// {pass, failures, baseline}. `baseline` (a report read by ReadReportJson)
// may be null. Scenarios of the report that the suite lacks are judged by
// the baseline only.
GateResult ApplyGate(nlohmann::ordered_json* report, const Suite& suite, const nlohmann::json* baseline,
                     const std::string& baseline_path = "");

// A report.json from disk: InputError naming the file for unreadable JSON or
// a missing "scenarios" list.
nlohmann::json ReadReportJson(const std::string& path);

// DIR/report.json, atomically; creates DIR. Returns the path.
std::string WriteReportJson(const std::string& dir, const nlohmann::ordered_json& report);

// The paper-style table of the KITTI scenarios of a report (mean per-axis
// rotation and translation errors, their components, f and xi) beside the
// paper's single-pass numbers; "" when the report has no KITTI scenario.
std::string PaperTable(const nlohmann::ordered_json& report);


}  // namespace calica
