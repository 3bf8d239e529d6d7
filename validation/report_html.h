// report.html: one self-contained page for people: the gate verdict and its
// failures, a table of the scenarios, and per scenario its metrics, overlay
// images and plots.
//
// What it reads: the verdict, the scenario table and the metrics tables come
// from report.json (DESIGN.md "report.json"; scoring's sections and the
// gate's failures, as written); the plots come from the runner's FrameRecords
// and scoring's FrameErrors (validation/frame_record.h), the same values
// report.json's per_frame entries are written from. Nothing is re-parsed or
// computed a second time.
//
// Self-contained: the plotting library (uPlot, assets/js/uplot/, embedded
// into the binary at build time), the page's script and style are inlined;
// images are base64 data URIs; the report itself is embedded verbatim as
// JSON in <script type="application/json" id="report-data">, and the plot
// data (below) in <script ... id="plot-data">. The page needs no network and
// no other file.
//
// Plots per scenario (each only when its data exist; x = the record's frame):
//   parameters:    f [px], xi (USM), and the deviation of each theta from the
//                  scenario's reference as the theta tangent
//                  (core/theta_tangent.h; per_frame "deviation"): roll /
//                  pitch / yaw [deg] (rotation vector about the camera x, y,
//                  z axes, = roll, pitch, yaw to second order) and t_x / t_y /
//                  t_z [m]; series true, believed (tracked; kitti: no
//                  correction), predicted (single pass, drawn as points);
//   errors:        rotation geodesic error [deg] and translation error norm
//                  [m] against the truth, believed and predicted;
//   distributions: histograms of the single-pass (predicted vs true)
//                  rotation, translation, f and xi errors over every frame
//                  with a prediction;
//   tracker:       (tracked scenarios) accepted (0/1) and the miscalibration
//                  flag (0/1, TrackerStep::miscalibrated); the predictor's
//                  1-sigma (Prediction::sigma_*).
//
// The page sets <div id="report-status" data-state="ready" data-plots="N">
// and appends " [ready]" to the title once every plot is built; script
// errors are caught (window.onerror and per plot) into <pre id="report-errors">
// and set data-state="error". Plot placeholders are <div class="plot"
// data-scenario="i" data-plot="j">; uPlot adds a <div class="uplot"> to each.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "core/calibration.h"
#include "validation/frame_record.h"

namespace calica {

// One scenario as the page plots it: the runner's records and scoring's
// per-frame errors (one per record, validation/scoring.h), in frame order.
struct ScenarioFrames {
  std::string name;       // scenarios[].name of report.json
  bool tracked = true;    // sim: a tracker ran (tracker plots); kitti: independent samples
  Calibration reference;  // of the deviation plots: sim the nominal theta0, kitti the first believed theta
  std::vector<FrameRecord> records;
  std::vector<FrameErrors> errors;
};

struct ReportImage {
  std::string scenario;              // scenarios[].name it belongs to; unknown names go to "Other images"
  std::string caption;               // e.g. "frame 99, nominal theta0"
  std::vector<unsigned char> jpeg;   // JPEG file bytes (EncodeJpeg in validation/overlay.h)
};

// The whole page. `report` need not be complete: a missing key leaves a gap
// ("-", no table), never an error. `frames` are matched to report scenarios
// by name; a scenario without them has no plots. A JPEG that does not start
// with the JPEG signature, or frames whose errors do not match their records
// one to one, are bugs (CALICA_CHECK).
std::string RenderReportHtml(const nlohmann::ordered_json& report, const std::vector<ScenarioFrames>& frames,
                             const std::vector<ReportImage>& images);

// RenderReportHtml written atomically to `path`; InputError if unwritable.
void WriteReportHtml(const std::string& path, const nlohmann::ordered_json& report,
                     const std::vector<ScenarioFrames>& frames, const std::vector<ReportImage>& images);

// The page from plot data already built (BuildReportPlots's output; entry i
// belongs to report scenario i): RenderReportHtml(report, frames, images) is
// RenderReportHtmlWithPlots(report, BuildReportPlots(report, frames), images).
// The merge of sharded runs (validation/shard.h) draws with the shards' plots.
std::string RenderReportHtmlWithPlots(const nlohmann::ordered_json& report, const nlohmann::ordered_json& plot_data,
                                      const std::vector<ReportImage>& images);
void WriteReportHtmlWithPlots(const std::string& path, const nlohmann::ordered_json& report,
                              const nlohmann::ordered_json& plot_data, const std::vector<ReportImage>& images);

// ---------------------------------------------------------------------------
// Building blocks (public for tests).

// The plot data the page draws, one entry per scenario of `report` (in its
// order), each from the `frames` of the same name:
//   {"scenarios": [{"name": s, "plots": [{"id", "group", "title", "x_label",
//     "y_label", "x": [..], "series": [{"label", "style", "color", "values": [..]}]}]}]}
// and an optional "y_range": [lo, hi]; style is "line", "points", "step" or
// "bars"; a missing value is null.
// A series without any value, and a plot without any series, is left out.
nlohmann::ordered_json BuildReportPlots(const nlohmann::ordered_json& report, const std::vector<ScenarioFrames>& frames);

// Equal-width histogram of the finite `values` over [0, max] (max = the
// largest value, or 1 when all are 0): bin centres and counts.
struct Histogram {
  std::vector<double> centres;
  std::vector<int> counts;
};
Histogram MakeHistogram(const std::vector<double>& values, int bins);

// JSON text made safe inside a <script> element: '<', '>' and '&' become
// \u003c, \u003e, \u0026. JSON has those characters only inside strings, where
// the escapes mean the same, so JSON.parse returns the same value, and no
// "</script" or "<!--" can appear in the element.
std::string EscapeJsonForScript(std::string_view json_text);

// Text for HTML element content or a quoted attribute (& < > " ').
std::string EscapeHtml(std::string_view text);

// RFC 4648 base64 (standard alphabet, '=' padding).
std::string Base64Encode(const std::vector<unsigned char>& bytes);

}  // namespace calica
